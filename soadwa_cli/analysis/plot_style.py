"""What every figure shares: the algorithms' colours, line styles and markers, the metric labels, the
fonts, a headless pyplot (Agg backend), saving a figure, and file-name stems for scenario names."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

ALG_STYLE = {
    "astar": ("tab:gray", "-"), "astar_pruned": ("tab:olive", "--"), "improved_astar": ("tab:blue", "-"),
    "dwa": ("tab:orange", "-"), "dwa_baseline": ("tab:brown", "-"), "dwa_path_terms": ("tab:pink", "-"),
    "dwa_dynamic_term": ("tab:cyan", "-"), "soa_dwa": ("tab:red", "-"),
    "fusion_keynode": ("tab:purple", "-"), "fusion_bspline": ("tab:green", "-"),
    "astar_pruned_plus": ("darkolivegreen", ":"), "improved_astar_plus": ("navy", "--"),
    "soa_dwa_plus": ("darkred", "--"),
    # the field's planners (nav2's, issue 24)
    "navfn": ("slateblue", "-"), "theta_star": ("goldenrod", "--"), "dwb": ("darkorange", "-."),
    "mppi": ("magenta", "-"), "rpp": ("teal", "-"),
}
# one marker per algorithm, so that two algorithms of close colours (soa_dwa and soa_dwa_plus) are told
# apart by marker as well: on driven trajectories, key points, box-plot points and the crowd figure
ALG_MARKER = {
    "astar": ".", "astar_pruned": "s", "improved_astar": "o", "dwa": "v", "dwa_baseline": "<",
    "dwa_path_terms": ">", "dwa_dynamic_term": "h", "soa_dwa": "o", "fusion_keynode": "s",
    "fusion_bspline": "^", "astar_pruned_plus": "P", "improved_astar_plus": "D", "soa_dwa_plus": "D",
    "navfn": "d", "theta_star": "8", "dwb": "X", "mppi": "*", "rpp": "H",
}
_FALLBACK_MARKERS = ("p", "*", "X", "d", "8", "H")
# the line of the global path that guides a closed-loop algorithm: dotted for the article's method,
# dash-dotted for soadwa's (*_plus)
GUIDE_STYLE = {"article": ":", "soadwa": "-."}
_FALLBACK_COLORS = ("black", "tab:purple", "tab:brown", "tab:olive", "tab:cyan", "tab:pink")
METRIC_LABELS = {
    "path_length_m": "path length (m)", "total_turning_angle_deg": "total turning angle (deg)",
    "turning_points": "turning points", "nonsmooth_turning_points": "non-smooth turning points",
    "planning_time_s": "planning time (s)", "travel_time_s": "travel time (s)",
    "path_points": "path points", "min_clearance_m": "min clearance (m)",
}
DPI = 110
# zlib level of the PNG files: 1 instead of Pillow's 6 encodes a box figure in 29 ms instead of
# 42 ms (measured in turn, 30 encodes each) for a file 7 % larger
PNG_COMPRESS_LEVEL = 1


def write_png(fig, path, dpi: int = DPI, **savefig_kwargs) -> Path:
    """``fig.savefig(path)`` as a PNG at `dpi`, at :data:`PNG_COMPRESS_LEVEL`."""
    fig.savefig(path, dpi=dpi, format="png", pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL}, **savefig_kwargs)
    return Path(path)


def save_figure(fig, path, tight: bool = True) -> Path:
    """Lay `fig` out (matplotlib's tight layout, unless `tight` is False: the caller placed its
    axes, see :func:`margins_in_inches`) and write it to `path` (its folder made first)."""
    if tight:
        fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_png(fig, path)


def margins_in_inches(fig, left: float, right: float, bottom: float, top: float, wspace: float = 0.0,
                      hspace: float = 0.0, ncols: int = 1, nrows: int = 1) -> None:
    """Place a grid of subplots by fixed margins and gaps in inches (left, right, bottom, top;
    `wspace` and `hspace` between the columns and rows of an `nrows` x `ncols` grid): one layout
    pass less than :meth:`~matplotlib.figure.Figure.tight_layout`, which measures every text (a
    quarter to a third of a box figure's drawing time)."""
    width, height = fig.get_size_inches()
    cell_w = (width - left - right - wspace * (ncols - 1)) / ncols
    cell_h = (height - bottom - top - hspace * (nrows - 1)) / nrows
    fig.subplots_adjust(left=left / width, right=1 - right / width, bottom=bottom / height, top=1 - top / height,
                        wspace=wspace / cell_w if ncols > 1 else 0.2, hspace=hspace / cell_h if nrows > 1 else 0.2)


_FONT = {"font.size": 10, "axes.titlesize": 11, "axes.labelsize": 10, "xtick.labelsize": 9,
         "ytick.labelsize": 9, "legend.fontsize": 8.5, "figure.titlesize": 12}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _style(alg: str, index: int = 0) -> tuple[str, str]:
    return ALG_STYLE.get(alg, (_FALLBACK_COLORS[index % len(_FALLBACK_COLORS)], "-"))


def _marker(alg: str, index: int = 0) -> str:
    return ALG_MARKER.get(alg, _FALLBACK_MARKERS[index % len(_FALLBACK_MARKERS)])


def _guide_style(alg: str) -> str:
    return GUIDE_STYLE["soadwa" if str(alg).endswith("_plus") else "article"]


def safe_name(text: str) -> str:
    """A file-name stem for any scenario name: letters, digits, '.', '_' and '-' only."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "-", str(text)).strip(".-")[:80]
    return stem or "scenario"


def _unique_stems(names) -> dict[str, str]:
    """Scenario name -> file stem; two names that clean up to one stem get a short hash each."""
    stems: dict[str, str] = {}
    used: set[str] = set()
    for name in names:
        stem = safe_name(name)
        if stem in used:
            stem = f"{stem}-{hashlib.sha1(str(name).encode()).hexdigest()[:6]}"
        used.add(stem)
        stems[name] = stem
    return stems

