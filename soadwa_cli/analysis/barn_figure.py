"""BARN's figure: the per-world score against the world's difficulty.

:func:`barn_figure`: per-world mean score (2 OT clip) against L, one marker set per
algorithm and a binned mean line. Bins fixed in advance: equal-count bins of the worlds' L,
``min(8, max(1, n_worlds // 5))`` of them, the line through (median L, mean score) per bin.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from soadwa_cli.analysis.barn_tables import _conditions, barn_rows

__all__ = ["FIGURE_NAME", "barn_figure", "thin"]

FIGURE_NAME = "barn_score_vs_difficulty.png"
MAX_POINTS = 300  # markers per algorithm and panel in the figure
_MARKERS = ("o", "^", "s", "D", "v", "P")  # a shape per algorithm: colours alone are close (soa_dwa, soa_dwa_plus)


def _bins(lengths: np.ndarray) -> list[np.ndarray]:
    """Equal-count bins of the sorted world lengths: min(8, max(1, n // 5)) index groups."""
    order = np.argsort(lengths, kind="mergesort")
    n_bins = min(8, max(1, lengths.size // 5))
    return [b for b in np.array_split(order, n_bins) if b.size]


def thin(frame: pd.DataFrame, limit: int = MAX_POINTS) -> pd.DataFrame:
    """At most `limit` rows of `frame`, evenly spaced in its order (first and last kept)."""
    if len(frame) <= limit:
        return frame
    return frame.iloc[np.unique(np.linspace(0, len(frame) - 1, limit).round().astype(int))]


def barn_figure(path: str | Path, trials: pd.DataFrame) -> Path:
    """Per-world mean score (``barn_score``, 2 OT clip) against L, one panel per condition, one
    marker set per algorithm (at most :data:`MAX_POINTS`, evenly thinned by world order) and its
    binned mean line (over all worlds). Written to `path` (PNG)."""
    from soadwa_cli.analysis.plot_style import _FONT, _pyplot, _style, save_figure

    frame = barn_rows(trials)
    conditions = _conditions(frame)
    plt = _pyplot()
    n = max(1, len(conditions))
    with plt.rc_context(_FONT):
        fig, axes = plt.subplots(1, n, figsize=(6.4 * n, 4.4), squeeze=False, sharey=True)
        try:
            if not conditions:
                axes[0, 0].axis("off")
                axes[0, 0].text(0.5, 0.5, "no BARN trials", ha="center", va="center")
            for ax, (condition, cg) in zip(axes.ravel(), conditions):
                algorithms = list(pd.unique(cg["algorithm"]))
                thinned = False
                for i, alg in enumerate(algorithms):
                    worlds = (cg[cg["algorithm"] == alg].groupby("barn_world", sort=True)
                              .agg(L=("barn_path_length_m", "first"), score=("barn_score", "mean")))
                    worlds = worlds.dropna()
                    if worlds.empty:
                        continue
                    color, style = _style(alg, i)
                    shown = thin(worlds)
                    thinned = thinned or len(shown) < len(worlds)
                    marker = _MARKERS[i % len(_MARKERS)]
                    ax.plot(shown["L"], shown["score"], marker, ms=4, color=color, alpha=0.5, mec="none",
                            label=f"{alg} ({len(worlds)} worlds)")
                    lengths = worlds["L"].to_numpy(float)
                    scores = worlds["score"].to_numpy(float)
                    groups = _bins(lengths)
                    ax.plot([np.median(lengths[b]) for b in groups], [scores[b].mean() for b in groups],
                            style, color=color, lw=2.0, marker=marker, ms=5, mec="black", mew=0.5)
                ax.set_xlabel("world's A* path length L (m)")
                ax.set_title(str(condition) + ("\n(markers thinned to 300 per algorithm)" if thinned else ""))
                ax.grid(True, alpha=0.35)
                ax.legend(loc="best", framealpha=0.9)
            axes[0, 0].set_ylabel("per-world mean score, 2 OT clip")
            axes[0, 0].set_ylim(bottom=-0.01)
            fig.suptitle("BARN: score against world difficulty (lines: binned means)")
            path = save_figure(fig, path)
        finally:
            plt.close(fig)
    return path
