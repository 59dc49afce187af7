"""BARN's files in a results folder: ``barn_summary.csv``, ``barn_pairs.csv``, the figure and
``barn.md`` (:func:`write_barn_outputs`), written for a run with BARN rows and rewritten by
``soadwa stats``. The tables are :mod:`soadwa_cli.analysis.barn_tables` (its docstring names every
formula), the figure :mod:`soadwa_cli.analysis.barn_figure`, the section
:mod:`soadwa_cli.analysis.barn_report`.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from soadwa_cli.analysis.barn_figure import FIGURE_NAME, barn_figure
from soadwa_cli.analysis.barn_report import barn_markdown
from soadwa_cli.analysis.barn_tables import barn_failed_worlds, barn_pairs, barn_summary

__all__ = ["FIGURE_NAME", "write_barn_outputs"]


def write_barn_outputs(trials: pd.DataFrame, folder: str | Path, reference: str | None = None,
                       alpha: float = 0.05, figure: bool = True) -> str:
    """Write ``barn_summary.csv``, ``barn_pairs.csv``, the figure and ``barn.md`` into `folder`;
    returns the Markdown section (for the run's own report)."""
    from soadwa_cli.fileio import atomic_write_csv, atomic_write_text

    folder = Path(folder)
    summary = barn_summary(trials)
    algorithms = set(summary["algorithm"])
    pairs = barn_pairs(trials, reference=reference if reference in algorithms else None, alpha=alpha)
    atomic_write_csv(folder / "barn_summary.csv", summary)
    atomic_write_csv(folder / "barn_pairs.csv", pairs)
    if figure:
        _write_figure(folder / FIGURE_NAME, trials)
    failed = barn_failed_worlds(trials)
    links = world_figures(folder, trials, failed)
    text = barn_markdown(summary, pairs, figure=FIGURE_NAME if figure else None, alpha=alpha, failed=failed,
                         links=links)
    atomic_write_text(folder / "barn.md", text)
    return text


def world_figures(folder: Path, trials: pd.DataFrame, failed: pd.DataFrame) -> dict[str, str]:
    """Per scenario of `failed`, one trajectory figure of its world that ``soadwa plot`` drew into
    ``folder/figures`` (``traj_<scenario>_trial<k>.png``; a failed run's first, else the world's
    first), as a path relative to `folder`; scenarios without one are left out."""
    from soadwa_cli.analysis.plot_style import _unique_stems

    figures = folder / "figures"
    if failed.empty or not figures.is_dir():
        return {}
    stems = _unique_stems(list(dict.fromkeys(trials["scenario"].astype(str))))  # as soadwa plot names them
    out = {}
    for scen in dict.fromkeys(failed["scenario"]):
        t = trials[trials["scenario"].astype(str) == scen]
        lost = t[~t["barn_success"].astype(str).str.lower().isin(("true", "1", "1.0"))]["trial"]
        order = list(dict.fromkeys([*lost, *t["trial"]]))
        for k in order:
            path = figures / f"traj_{stems[scen]}_trial{int(k)}.png"
            if path.is_file():
                out[scen] = path.relative_to(folder).as_posix()
                break
    return out


def _write_figure(path: Path, trials: pd.DataFrame) -> None:
    """Draw to a temporary name in the same folder, then rename (no half-written PNG)."""
    import os
    import tempfile

    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".png", dir=path.parent)
    os.close(fd)
    try:
        barn_figure(tmp, trials)
        from soadwa_cli.fileio import current_umask

        os.chmod(tmp, 0o666 & ~current_umask())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
