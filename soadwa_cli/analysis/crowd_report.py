"""The report's section of the crowd experiment: which pedestrian models ran, and per map its
success, collisions and social metrics against density (the table of
:mod:`soadwa_cli.analysis.crowd_tables`), with the density figures."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from soadwa_cli.analysis.crowd_tables import CROWD_METRICS, MODEL_LABELS, crowd_density_table, design_of
from soadwa_cli.analysis.report_format import _missing
from soadwa_cli.analysis.reproduction import CROWD_EXPERIMENT, QUICK_REASON
from soadwa_cli.analysis.summary import format_rate


def _mean_std(row, metric: str) -> str:
    mean, std = row[f"{metric}_mean"], row[f"{metric}_std"]
    if _missing(mean):
        return "n/a"
    return f"{mean:.2f}" + ("" if _missing(std) else f" ± {std:.2f}")


def crowd_section(trials: pd.DataFrame | None, config: dict, figures: list[Path], out_dir: Path,
                  tables: tuple[pd.DataFrame, pd.DataFrame] | None = None) -> list[str]:
    """The report's section of the crowd experiment: not an article table; which models ran and
    which were left out (with the install line); per map, success, collisions and robot-at-fault
    collisions (k/n, Wilson 95 %) and the social metrics (mean ± std over successful trials)
    against density, per model and visibility and algorithm; the density figures. `tables` is
    :func:`crowd_tables` of these trials and config, if already made."""
    names = [f"`{a}`" for a in (config.get("algorithms") or ["dwa", "soa_dwa", "soa_dwa_plus"])]
    algorithms = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
    lines = ["This is **not an article table**: the article has no crowd experiment. It runs the article's two "
             "dynamic scenarios (s1, s2) with 2, 4, 8 and 16 pedestrians (the scenario's own synced walkers "
             "first, topped up with random walkers drawn per trial) under each pedestrian model, with the robot "
             f"seen and unseen by the pedestrians, for {algorithms} (design: docs/guide.md, "
             "\"Crowd experiment\").", ""]
    design, table = tables if tables is not None else crowd_tables(trials, config)
    if trials is None or design.empty:
        return lines + ["No crowd trials in this reproduction.", ""]
    lines += crowd_tables_markdown(table, design, config, figures, out_dir)
    if any(Path(f).name.startswith(("box_", "traj_")) for f in figures):
        lines += [f"Trajectory and box-plot figures of every scenario are in `{CROWD_EXPERIMENT}/figures/`.", ""]
    else:  # the reproduction leaves them to soadwa plot (reproduction.PLOT_LATER)
        n = len(design)
        lines += [f"The reproduction draws no figure per scenario here ({n} scenarios: a trajectory figure and a "
                  f"box plot each would take a quarter of its time); `soadwa plot {out_dir.as_posix()}/"
                  f"{CROWD_EXPERIMENT}` draws them into `{CROWD_EXPERIMENT}/figures/`.", ""]
    return lines


def crowd_tables(trials: pd.DataFrame | None, config: dict) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """The crowd design of these trials (or of the config's scenarios) and its density table (None
    without a design)."""
    design = design_of(trials, config.get("scenarios", []))
    return design, (crowd_density_table(trials, design) if trials is not None and not design.empty else None)


def crowd_tables_markdown(table: pd.DataFrame, design: pd.DataFrame, config: dict, figures: list[Path],
                          out_dir: Path) -> list[str]:
    """The Markdown of a density `table` (:func:`~soadwa_cli.analysis.crowd_tables.crowd_density_table`
    of `design`), shared by the reproduction's report and a run's summary.md
    (:mod:`soadwa_cli.analysis.crowd_outputs`): which models ran and which were left out (with the
    install line); per map (a ``### Map`` heading), success, collisions and robot-at-fault collisions
    (k/n, Wilson 95 %) and the social metrics (mean ± std over successful trials) against density,
    per model and visibility and algorithm; the density figures among `figures` (linked relative to
    `out_dir`)."""
    lines = []
    ran = set(design["model"])
    models = [m for m in MODEL_LABELS if m in ran] + sorted(ran - set(MODEL_LABELS))
    lines.append(f"Pedestrian models run: {', '.join(models)}; trials per scenario: {config.get('trials', 'n/a')}.")
    skipped = config.get("skipped_scenarios") or []
    missing = [r for r in skipped if r.get("reason") == "missing package"]
    for model in dict.fromkeys(r["model"] for r in missing):
        recs = [r for r in missing if r["model"] == model]
        lines.append(f"Model {model} did **not** run: {recs[0]['package']} is not installed "
                     f"(`{recs[0]['install']}`); its {len(recs)} scenarios were left out (`unavailable_models: skip`).")
    quick = [r for r in skipped if r.get("reason") == QUICK_REASON]
    if quick:
        lines.append(f"With --quick, {len(quick)} scenarios were left out; those shown ran with the full run's seeds.")
    lines += ["", "Success, collisions (any) and collisions with the robot at fault (moving at contact) are "
              "successes or collisions / trials with the Wilson 95 % interval; \"with a pedestrian\" counts the "
              "collisions with a pedestrian (the others were with a static obstacle). The social metrics are mean ± std "
              "over the successful trials (min time to collision over those in which a contact was ever "
              "predicted); `summary.csv` has every metric.", ""]
    heads = " | ".join(label for _, label in CROWD_METRICS)
    for mp, g in table.groupby("map", sort=False):
        lines += [f"### Map {mp}", "",
                  f"| model, visibility | pedestrians | algorithm | success | collisions | with a pedestrian | "
                  f"robot at fault | {heads} |", "|---|---|---|---|---|---|---|" + "---|" * len(CROWD_METRICS)]
        for r in g.to_dict("records"):
            social = " | ".join(_mean_std(r, metric) for metric, _ in CROWD_METRICS)
            lines.append(f"| {r['variant']} | {r['density']} | {r['algorithm']} | {format_rate(r['successes'], r['n'])} "
                         f"| {format_rate(r['collisions'], r['n'])} | {r['pedestrian_collisions']} | "
                         f"{format_rate(r['robot_at_fault'], r['n'])} | "
                         f"{social} |")
        lines.append("")
    chosen = [f for f in figures if f.name.startswith("crowd_density")]
    if chosen:
        lines += ["Success and collision rate against density (Wilson 95 % intervals as error bars):", ""]
        lines += [f"![{f.stem}]({f.relative_to(out_dir).as_posix()})" for f in chosen]
        lines.append("")
    return lines
