"""BARN's report section (``barn.md``, appended to a run's ``summary.md``): our algorithms beside
the published Gazebo DWA baseline, every score with its clip variant; the simulators' differences;
our aggregation; the paired tests; the figure. The numbers are :mod:`soadwa_cli.analysis.barn_tables`'.
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd

from soadwa_cli.analysis.barn_figure import FIGURE_NAME
from soadwa_cli.analysis.barn_tables import ALL_CONDITION, CLIP_TEXT, published_baselines

__all__ = ["SIMULATOR_DIFFERENCES", "barn_markdown", "clip_lines", "coverage_lines", "failed_lines"]


def _f(value, digits: int = 4) -> str:
    return "–" if value is None or not np.isfinite(value) else f"{value:.{digits}f}"


def _p(value) -> str:
    if value is None or not np.isfinite(value):
        return "–"
    return f"{value:.1e}" if value < 1e-3 else f"{value:.3f}"


def _rate_ci(rate, low, high) -> str:
    return "–" if not np.isfinite(rate) else f"{rate:.3f} [{low:.3f}, {high:.3f}]"


SIMULATOR_DIFFERENCES = (
    "These are not the same experiment. BARN's baseline is ROS move_base's DWA driving a simulated "
    "Clearpath Jackal in Gazebo: rigid-body physics with wheel slip and contact, the Jackal's rectangular "
    "footprint, a simulated 2D laser and move_base's costmaps, and a collision is Gazebo's contact. soadwa "
    "drives a kinematic unicycle (no dynamics beyond the velocity and acceleration limits, no slip), a disc "
    "robot, on the world's 0.15 m occupancy grid, with our own sensing of the map and our own collision test "
    "(disc against occupied cells). The numbers are set side by side as a cross-check of scale (is DWA in "
    "soadwa roughly as hard pressed as in Gazebo), not as a claim that any algorithm here beats or matches "
    "the published baseline."
)


def _worlds(text) -> int | None:
    """The number of worlds of a published row ("50 test worlds (0 6 ... 294)" -> 50)."""
    match = re.match(r"\s*(\d+)", str(text))
    return int(match.group(1)) if match else None


def coverage_lines(summary: pd.DataFrame, published: pd.DataFrame) -> list[str]:
    """How many worlds and runs our rows cover, per condition, against the published baseline's;
    a warning when ours are fewer worlds."""
    theirs = [(w, int(r)) for w, r in zip(map(_worlds, published["worlds"]), published["runs_per_world"])
              if w is not None]
    lines = []
    for condition, g in summary.groupby("condition", sort=False):
        lo, hi = int(g["runs_per_world_min"].min()), int(g["runs_per_world_max"].max())
        worlds, trials = int(g["n_worlds"].max()), int(g["n_trials"].max())
        runs = f"{lo}" if lo == hi else f"{lo} to {hi}"
        text = (f"**Coverage** ({condition}): {worlds} world{'s' if worlds != 1 else ''} × {runs} "
                f"run{'s' if hi != 1 else ''} each ({trials} trial{'s' if trials != 1 else ''} per algorithm)")
        if theirs:
            most = max(w for w, _ in theirs)
            text += "; the published Gazebo baseline: " + " and ".join(sorted({f"{w} worlds × {r} runs"
                                                                               for w, r in theirs}))
            if worlds < most:
                text += (f". **Not comparable in size**: {worlds} of BARN's worlds against {most}; a mean over "
                         f"{'one world' if worlds == 1 else f'{worlds} worlds'} does not estimate the benchmark's "
                         "mean, so these rows only show the scale of one run")
        lines.append(text + ".")
    return lines + [""]


def clip_lines(summary: pd.DataFrame) -> list[str]:
    """Why the "2 OT clip" and "no clip" columns coincide, or where the clip acted (from the
    summary's n_below_2ot, n_above_8ot, time_ot_min and time_ot_max)."""
    below, above = int(summary["n_below_2ot"].sum()), int(summary["n_above_8ot"].sum())
    t_min, t_max = summary["time_ot_min"].min(), summary["time_ot_max"].max()
    if not np.isfinite(t_min):
        return ["The \"2 OT clip\" and \"no clip\" scores coincide in every row: no run succeeded, so every "
                "score is 0."]
    span = ("T / OT of the successful runs " +
            (f"{t_min:.2f}" if f"{t_min:.2f}" == f"{t_max:.2f}" else f"from {t_min:.2f} to {t_max:.2f}"))
    if below == 0 and above == 0:
        return [f"The \"2 OT clip\" and \"no clip\" scores coincide in every row: no successful run took less "
                f"than 2 OT or more than 8 OT ({span}), so the clip never acted and OT / clip(T, 2 OT, 8 OT) = "
                "OT / T."]
    return [f"The clip acted in {below + above} successful run(s): {below} faster than 2 OT (the \"2 OT clip\" "
            f"score caps them at 0.5) and {above} slower than 8 OT ({span}); elsewhere the two columns agree."]


def failed_lines(failed: pd.DataFrame | None, links: dict[str, str], h: str) -> list[str]:
    """The table of the worlds in which some run failed, with a link to one figure of the world
    when `links` (scenario -> figure path) has one."""
    if failed is None:
        return []
    lines = [f"{h}# Worlds that failed", ""]
    if failed.empty:
        return lines + ["No run failed.", ""]
    lines += ["| condition | algorithm | world | runs failed | outcomes | figure |", "|---|---|---|---|---|---|"]
    for r in failed.itertuples(index=False):
        link = links.get(r.scenario)
        fig = f"[{r.scenario}]({link})" if link else "none"
        lines.append(f"| {r.condition} | {r.algorithm} | {r.barn_world} | {r.runs_failed} of {r.runs} | "
                     f"{r.outcomes} | {fig} |")
    return lines + ["", "A figure is linked when `soadwa plot` has drawn one of the world (its trajectories); "
                    "`soadwa stats` rewrites this file with the links.", ""]


def barn_markdown(summary: pd.DataFrame, pairs: pd.DataFrame, published: pd.DataFrame | None = None,
                  figure: str | None = FIGURE_NAME, alpha: float = 0.05, level: int = 2,
                  failed: pd.DataFrame | None = None, links: dict[str, str] | None = None) -> str:
    """The report section: how many worlds and runs it covers against the published baseline; our
    algorithms beside the published Gazebo DWA baseline(s), every score with its clip variant, and
    why the clip columns agree or where they differ; the simulator differences; our aggregation;
    the worlds that failed (`failed`: :func:`~soadwa_cli.analysis.barn_tables.barn_failed_worlds`,
    `links` a figure per scenario); the paired tests; the figure."""
    published = published_baselines() if published is None else published
    h = "#" * level
    lines = [f"{h} BARN", ""]
    if summary.empty:
        return "\n".join(lines + ["(no BARN trials)", ""])
    lines += coverage_lines(summary, published)
    lines += [
        "Scores: 1[success] OT / clip(T, lo, 8 OT), OT = L / 2, L the world's A* path length. "
        "**2 OT clip** = clip(T, 2 OT, 8 OT) (the challenge's run.py since 2024-02-04; our `barn_score`), "
        "**4 OT clip** = clip(T, 4 OT, 8 OT) (its 2022-2023 version; `barn_score_4ot`), "
        "**no clip** = OT / T (its first version, 2022-03). Rates and scores in this table use BARN's "
        "aggregation (the mean over a world's runs, then over worlds); the time is BARN's (the mean over "
        "worlds of the mean time of their successful runs, except where the source says otherwise).", "",
        f"{h}# Beside the published Gazebo DWA baseline", "",
        "| source | algorithm | worlds × runs | success | collision | timeout | score, 2 OT clip | "
        "score, 4 OT clip | score, no clip | time (s) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in summary.itertuples(index=False):
        per_world = (f"{r.runs_per_world_min}" if r.runs_per_world_min == r.runs_per_world_max
                     else f"{r.runs_per_world_min}-{r.runs_per_world_max}")
        runs = f"{r.n_worlds} × {per_world} ({r.n_trials} trials)"
        source = "soadwa" if r.condition == ALL_CONDITION else f"soadwa ({r.condition})"
        lines.append(f"| {source} | {r.algorithm} | {runs} | {_f(r.success_rate_barn, 3)} | "
                     f"{_f(r.collision_rate_barn, 3)} | {_f(r.timeout_rate_barn, 3)} | {_f(r.score_barn)} | "
                     f"{_f(r.score_4ot_barn)} | {_f(r.score_noclip_barn)} | {_f(r.time_success_barn_s, 2)} |")
    for r in published.itertuples(index=False):
        cells = {v: "–" for v in ("2ot", "4ot", "none")}
        cells[r.clip_variant] = f"{r.score:.4f}"
        time = f"{r.time_s:.2f}" + ("" if r.time_aggregation.endswith("successful runs") else " (all runs)")
        lines.append(f"| Gazebo, [README {r.source_date}]({r.source_url}) | {r.algorithm} | {r.worlds} × "
                     f"{r.runs_per_world} | {r.success:.3f} | {r.collision:.3f} | {r.timeout:.3f} | "
                     f"{cells['2ot']} | {cells['4ot']} | {cells['none']} | {time} |")
    lines.append("")
    for r in published.itertuples(index=False):
        lines.append(f"- Gazebo, README {r.source_date} (commit {r.source_commit[:7]}): score {r.score:.4f} "
                     f"with {CLIP_TEXT[r.clip_variant]} ({r.clip_formula}); time: {r.time_aggregation}.")
    lines += [""] + clip_lines(summary)
    notes = [f"- {r.algorithm} ({r.condition}): {r.note}" for r in summary.itertuples(index=False) if r.note]
    if notes:
        lines += ["", "Notes on our rows:", ""] + notes
    lines += ["", SIMULATOR_DIFFERENCES, "",
              f"{h}# Our aggregation", "",
              "Rates over all trials with Wilson 95 % intervals (trials taken as independent); scores as "
              "mean ± std over trials (ddof = 1) and, in brackets, the std over worlds of the per-world means; "
              "BARN's score (per world, then over worlds) with its 95 % t-interval over worlds; "
              "time: mean ± std of BARN's clock over successful trials.", "",
              "| condition | algorithm | worlds | trials | success | collision | timeout | "
              "score, 2 OT clip | BARN score, 2 OT clip [95 %] | score, 4 OT clip | BARN score, 4 OT clip [95 %] "
              "| time (s) |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in summary.itertuples(index=False):
        lines.append(
            f"| {r.condition} | {r.algorithm} | {r.n_worlds} | {r.n_trials} | "
            f"{_rate_ci(r.success_rate, r.success_low, r.success_high)} | "
            f"{_rate_ci(r.collision_rate, r.collision_low, r.collision_high)} | "
            f"{_rate_ci(r.timeout_rate, r.timeout_low, r.timeout_high)} | "
            f"{_f(r.score_mean)} ± {_f(r.score_std)} [{_f(r.score_world_std)}] | "
            f"{_f(r.score_barn)} [{_f(r.score_barn_low)}, {_f(r.score_barn_high)}] | "
            f"{_f(r.score_4ot_mean)} ± {_f(r.score_4ot_std)} [{_f(r.score_4ot_world_std)}] | "
            f"{_f(r.score_4ot_barn)} [{_f(r.score_4ot_barn_low)}, {_f(r.score_4ot_barn_high)}] | "
            f"{_f(r.time_success_mean_s, 2)} ± {_f(r.time_success_std_s, 2)} |")
    lines += [""] + failed_lines(failed, links or {}, h)
    lines += [f"{h}# Paired tests", ""]
    if pairs.empty:
        lines += ["No pairs (one algorithm only, or the reference is missing).", ""]
    else:
        lines += [
            "Reference against each other algorithm on the same worlds, runs and seeds; differences are "
            "reference − other. Scores: paired t and Wilcoxon signed-rank, d_z; success: McNemar's exact "
            "test on the discordant pairs (b: only the reference succeeds, c: only the other). Holm-adjusted "
            f"per test over this table; `*`: significant at alpha = {alpha} (Wilcoxon for scores, McNemar "
            "for success, Holm-adjusted, chosen in advance).", "",
            "Rows by world test the per-world means (one pair per world, the benchmark's sampling unit); "
            "rows by trial take the runs of a world as independent and so overstate the evidence when "
            "worlds differ.", "",
            "| condition | reference | other | metric | by | pairs | mean ref | mean other | t p (Holm) | "
            "Wilcoxon p (Holm) | d_z | b / c | McNemar p (Holm) | note |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        names = {"barn_score": "score, 2 OT clip", "barn_score_4ot": "score, 4 OT clip", "barn_success": "success"}
        for r in pairs.itertuples(index=False):
            star = " *" if r.significant else ""
            if r.metric == "barn_success":
                tests = f"– | – | – | {r.n_ref_only} / {r.n_other_only} | {_p(r.p_mcnemar)} ({_p(r.p_mcnemar_holm)}){star}"
            else:
                tests = (f"{_p(r.p_paired)} ({_p(r.p_paired_holm)}) | {_p(r.p_wilcoxon)} ({_p(r.p_wilcoxon_holm)})"
                         f"{star} | {_f(r.d_z, 2)} | – | –")
            lines.append(f"| {r.condition} | {r.reference} | {r.algorithm} | {names.get(r.metric, r.metric)} | "
                         f"{r.unit} | {r.n_pairs} | {_f(r.mean_ref, 3)} | {_f(r.mean_other, 3)} | {tests} | {r.note or ''} |")
        lines.append("")
    if figure:
        lines += [f"{h}# Score against world difficulty", "",
                  f"![per-world mean score (2 OT clip) against the A* path length L]({figure})", "",
                  "Each marker is one world's mean score over its runs; the lines are binned means "
                  "(equal-count bins of L).", ""]
    return "\n".join(lines)
