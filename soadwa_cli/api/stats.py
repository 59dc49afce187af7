"""Statistics of finished runs: the tests of one results folder (``soadwa stats RESULTS``), BARN's
tables of a BARN run, the density tables of a crowd run, and the comparison of several runs or of a sweep's points."""

from __future__ import annotations

from pathlib import Path

from soadwa_cli.api.inputs import check_number
from soadwa_cli.errors import InputError, short

# The rest of the library is imported by the functions that need it, so that the light commands
# (configs, algorithms, maps info) load neither pandas, scipy, matplotlib nor numba.


def configured_reference(results: str | Path) -> str | None:
    """The reference algorithm named in a results folder's manifest, if any."""
    import json

    folder = Path(results)
    folder = folder.parent if folder.suffix == ".csv" else folder
    manifest = folder / "manifest.json"
    if not manifest.is_file():
        return None
    try:
        return json.loads(manifest.read_text()).get("config", {}).get("reference_algorithm")
    except (OSError, ValueError):
        return None


def stats_files(results: str | Path, reference: str | None = None, alpha: float = 0.05) -> tuple[Path, Path, str | None]:
    """Write the statistics of a results folder (or trials.csv): stats_anova.csv, stats_pairwise.csv
    and stats_success.csv (success rates: chi-square and Fisher); returns the first two paths and
    the reference used. A given reference must be an algorithm of the table."""
    import pandas as pd

    from soadwa_cli.analysis.stats import write_stats

    check_number(alpha, "--alpha", 0.0, 1.0, low_open=True)
    if alpha >= 1.0:
        raise InputError(f"--alpha: must be below 1, got {alpha}")
    folder = Path(results)
    table = folder if folder.suffix == ".csv" else folder / "trials.csv"
    algorithms: list[str] = []
    if table.is_file():
        try:
            algorithms = [str(a) for a in pd.unique(pd.read_csv(table, usecols=["algorithm"])["algorithm"])]
        except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, OSError):
            algorithms = []  # write_stats reports the unreadable table
    if reference is not None and algorithms and reference not in algorithms:
        raise InputError(f"--reference: {short(reference)} is not an algorithm of {table} "
                         f"(algorithms: {', '.join(algorithms)})")
    if reference is None:
        configured = configured_reference(results)
        reference = configured if configured in algorithms else None
    anova_path, pairwise_path = write_stats(results, reference=reference, alpha=alpha)
    from soadwa_cli.analysis.compare import write_success_stats

    write_success_stats(results, reference=reference, alpha=alpha)  # stats_success.csv beside them
    return anova_path, pairwise_path, reference


def barn_files(results: str | Path, reference: str | None = None, alpha: float = 0.05) -> list[Path]:
    """For a BARN run (trials.csv has ``barn_world``): (re)write barn_summary.csv, barn_pairs.csv,
    barn.md and the figure next to trials.csv with this reference and alpha; their paths (none for
    another run). Called after :func:`stats_files`, which checked the table and the reference."""
    import pandas as pd

    from soadwa_cli.analysis.barn import FIGURE_NAME, write_barn_outputs
    from soadwa_cli.analysis.barn_tables import is_barn

    folder = Path(results)
    table = folder if folder.suffix == ".csv" else folder / "trials.csv"
    trials = pd.read_csv(table)
    if not is_barn(trials):
        return []
    if reference is None:
        reference = configured_reference(results)
    try:
        write_barn_outputs(trials, table.parent, reference=reference, alpha=alpha)
    except InputError as exc:
        raise InputError(str(exc), source=str(table)) from None
    return [table.parent / name for name in ("barn_summary.csv", "barn_pairs.csv", "barn.md", FIGURE_NAME)]


def mission_files(results: str | Path, reference: str | None = None, alpha: float = 0.05) -> list[Path]:
    """For a run with drawn missions (trials.csv has ``mission_distance_m``): (re)write
    missions_summary.csv and missions_pairs.csv next to trials.csv with this reference and alpha;
    their paths (none for another run). Called after :func:`stats_files`, which checked the table."""
    import pandas as pd

    from soadwa_cli.analysis.mission_tables import has_missions, write_mission_outputs

    folder = Path(results)
    table = folder if folder.suffix == ".csv" else folder / "trials.csv"
    trials = pd.read_csv(table)
    if not has_missions(trials):
        return []
    write_mission_outputs(trials, table.parent, reference=reference or configured_reference(results), alpha=alpha)
    return [table.parent / name for name in ("missions_summary.csv", "missions_pairs.csv")]


def crowd_files(results: str | Path) -> list[Path]:
    """For a run of the crowd experiment's kind (some map and pedestrian model at two densities or
    more; see :mod:`soadwa_cli.analysis.crowd_outputs`): (re)write crowd_density.csv and
    figures/crowd_density_<map>.png next to trials.csv; their paths (none for another run).
    Called after :func:`stats_files`, which checked the table."""
    import json

    import pandas as pd

    from soadwa_cli.analysis.crowd_outputs import FIGURE_PREFIX, TABLE_NAME, write_crowd_outputs

    folder = Path(results)
    table = folder if folder.suffix == ".csv" else folder / "trials.csv"
    try:
        config = json.loads((table.parent / "manifest.json").read_text()).get("config", {})
    except (OSError, ValueError, AttributeError):
        config = {}
    if not write_crowd_outputs(pd.read_csv(table), table.parent, config if isinstance(config, dict) else {}):
        return []
    return [table.parent / TABLE_NAME, *sorted((table.parent / "figures").glob(f"{FIGURE_PREFIX}*.png"))]


def compare_runs(results: list[str | Path], reference: str | None = None, alpha: float = 0.05,
                 out: str | Path | None = None) -> dict:
    """Compare the same algorithms across two or more results folders, or across the points of one
    sweep folder (``soadwa stats A B ...``); see :func:`soadwa_cli.analysis.compare.compare_runs`."""
    from soadwa_cli.analysis.compare import compare_runs as compare

    check_number(alpha, "--alpha", 0.0, 1.0, low_open=True)
    if alpha >= 1.0:
        raise InputError(f"--alpha: must be below 1, got {alpha}")
    return compare(results, reference=reference, alpha=alpha, out=out)
