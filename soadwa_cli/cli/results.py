"""The commands that read a finished results folder: stats (the tests of a run, or the comparison
of runs or of a sweep's points) and plot (its figures)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from soadwa_cli.cli.console import make_console, print_json
from soadwa_cli.cli.library import load_api
from soadwa_cli.errors import InputError


def stats(results: list[Path] = typer.Argument(..., help="A results folder or a trials.csv; or two or more of them "
                                                         "(compare runs); or one sweep folder (compare its points)."),
          reference: Optional[str] = typer.Option(None, help="One run: the reference algorithm, one of the table's "
                                                               "(default: soa_dwa, else improved_astar, else the "
                                                               "config's). Several runs: the reference run's label "
                                                               "(default: the first)."),
          alpha: float = typer.Option(0.05, help="Significance level for the 'significant' columns (0 < alpha < 1)."),
          out: Optional[Path] = typer.Option(None, help="Several runs: write stats_runs.csv and "
                                                        "stats_runs_success.csv into this folder."),
          as_json: bool = typer.Option(False, "--json", help="Print the tables as JSON on stdout.")):
    """ANOVA, Kruskal-Wallis, pairwise tests and success-rate tests; or the same algorithm across runs."""
    import pandas as pd

    from soadwa_cli.analysis.compare import compare_rich_tables, records
    from soadwa_cli.analysis.stats_terminal import stats_rich_table
    from soadwa_cli.analysis.sweeps import read_sweep

    if len(results) == 1 and not (results[0].is_dir() and read_sweep(results[0]) is not None):
        if out is not None:
            raise InputError("--out: only when comparing runs (two or more results folders)")
        anova_path, pairwise_path, ref = load_api().stats_files(results[0], reference, alpha)
        success_path = anova_path.parent / "stats_success.csv"
        barn = load_api().barn_files(results[0], reference, alpha)  # [] unless a BARN run
        missions = load_api().mission_files(results[0], reference, alpha)  # [] unless drawn missions
        crowd = load_api().crowd_files(results[0])  # [] unless a run of the crowd experiment's kind
        anova, pairwise, success = (pd.read_csv(p) for p in (anova_path, pairwise_path, success_path))
        if as_json:
            print_json({"status": "ok", "anova_file": str(anova_path), "pairwise_file": str(pairwise_path),
                        "success_file": str(success_path), "reference": ref, "alpha": alpha,
                        "anova": anova.astype(object).where(anova.notna(), None).to_dict(orient="records"),
                        "pairwise": pairwise.astype(object).where(pairwise.notna(), None).to_dict(orient="records"),
                        "success": records(success), "barn_files": [str(p) for p in barn],
                        "mission_files": [str(p) for p in missions], "crowd_files": [str(p) for p in crowd]})
        else:
            make_console(False).print(stats_rich_table(anova, pairwise))
        make_console(True).print(f"wrote {anova_path}, {pairwise_path} and {success_path}", markup=False,
                                 highlight=False)
        if barn or missions or crowd:
            make_console(True).print("wrote " + ", ".join(str(p) for p in barn + missions + crowd), markup=False,
                                     highlight=False)
        return
    if out is not None and len(results) == 1:
        raise InputError("--out: a sweep's comparison is written into the sweep folder")
    result = load_api().compare_runs(results, reference=reference, alpha=alpha, out=out)
    if as_json:
        print_json({"status": "ok", "mode": result["mode"], "runs": result["runs"], "reference": result["reference"],
                    "alpha": alpha, "files": result["files"], "pairwise": records(result["pairwise"]),
                    "success": records(result["success"])})
    else:
        console = make_console(False)
        for table in compare_rich_tables(result):
            console.print(table)
    if result["files"]:
        make_console(True).print("wrote " + " and ".join(result["files"].values()), markup=False, highlight=False)


def plot(results: Path = typer.Argument(..., help="A results folder (with trials.csv) written by run or ablate."),
         out: Optional[Path] = typer.Option(None, help="Folder for the PNGs (default: RESULTS/figures)."),
         trials: int = typer.Option(1, help="Trajectory figures for the first N kept trials of each scenario.")):
    """Draw trajectory figures and per-scenario box plots (PNG) from a results folder."""
    from soadwa_cli.analysis.plots import plot_results

    paths = plot_results(results, out_dir=out, trials=trials)
    where = out if out is not None else results / "figures"
    make_console(False).print(f"{len(paths)} figure(s) written to {where}", markup=False, highlight=False,
                              soft_wrap=True)
