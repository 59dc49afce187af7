"""BARN's report section (``barn.md``, appended to a run's ``summary.md``): our algorithms beside
the published Gazebo DWA baseline, every score with its clip variant; the simulators' differences;
our aggregation; the paired tests; the figure. The numbers are :mod:`soadwa_cli.analysis.barn_tables`'.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from soadwa_cli.analysis.barn_figure import FIGURE_NAME
from soadwa_cli.analysis.barn_tables import ALL_CONDITION, CLIP_TEXT, published_baselines

__all__ = ["SIMULATOR_DIFFERENCES", "barn_markdown"]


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


def barn_markdown(summary: pd.DataFrame, pairs: pd.DataFrame, published: pd.DataFrame | None = None,
                  figure: str | None = FIGURE_NAME, alpha: float = 0.05, level: int = 2) -> str:
    """The report section: our algorithms beside the published Gazebo DWA baseline(s), every score
    with its clip variant; the simulator differences; our aggregation; the paired tests; the figure."""
    published = published_baselines() if published is None else published
    h = "#" * level
    lines = [f"{h} BARN", ""]
    if summary.empty:
        return "\n".join(lines + ["(no BARN trials)", ""])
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
        runs = f"{r.n_worlds} worlds, {r.n_trials} trials"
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
    lines += ["", f"{h}# Paired tests", ""]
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
