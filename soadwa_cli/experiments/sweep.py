"""Parameter sweeps: ``--grid KEY=V1,V2,...`` axes, their Cartesian product, point names and seeds.

* **Syntax.** KEY is a dotted config key as in ``--set`` (:mod:`soadwa_cli.experiments.overrides`:
  ``dwa.weights.heading``, ``scenarios[0].start``). The values are split on the commas that are
  not inside brackets, braces or quotes, and each is read as YAML like a ``--set`` value:
  ``--grid 'scenarios[0].start=[0,0],[1,1]'`` has two values, ``[0, 0]`` and ``[1, 1]``;
  ``--grid 'name="a,b",c'`` has ``a,b`` and ``c``. Each point is the config with ``--set KEY=V``
  for every axis, validated like any config before anything runs.
* **Points** are the Cartesian product of the axes in the order given (the last axis varies
  fastest). A point's folder name is deterministic and safe: ``p<index>_<label>=<value>_...``
  where the label is the key's last part (the whole key, flattened, when two axes share it) and
  the value keeps letters, digits and ``. _ + - , =`` only; the index makes it unique, and it is
  cut to :data:`MAX_POINT_NAME` bytes.
* **Seeds.** By default every point uses the config's base seed (common random numbers): trial i
  of scenario s meets the same world at every point, so differences between points are paired.
  With ``vary_seeds``, point j uses its own base seed, ``SeedSequence([base_seed, j])``'s first
  63 bits, so the points are independent samples.
"""

from __future__ import annotations

import itertools
import json
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from soadwa_cli.errors import InputError, short
from soadwa_cli.experiments.overrides import format_key, parse_key

MAX_POINTS = 10_000
MAX_POINT_NAME = 100
_OPEN, _CLOSE = "[{(", "]})"


@dataclass(frozen=True)
class GridAxis:
    """One ``--grid KEY=V1,V2,...``: the key (normalised), its path, the values and their texts."""

    key: str
    path: tuple
    values: tuple
    texts: tuple[str, ...]


@dataclass(frozen=True)
class SweepPoint:
    index: int
    name: str  # the point's folder name
    values: tuple[tuple[str, Any], ...]  # (key, value) per axis
    sets: tuple[str, ...]  # the KEY=VALUE changes that make this point

    def describe(self) -> str:
        return ", ".join(f"{k}={_text(v)}" for k, v in self.values)


def split_top_level(text: str) -> list[str]:
    """Split `text` on the commas outside brackets, braces, parentheses and quotes."""
    parts, depth, quote, start = [], 0, None, 0
    for i, ch in enumerate(text):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch in _OPEN:
            depth += 1
        elif ch in _CLOSE:
            depth = max(0, depth - 1)
        elif ch == "," and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    parts.append(text[start:])
    return [p.strip() for p in parts]


def parse_grid(text: str) -> GridAxis:
    """``"KEY=V1,V2"`` -> a GridAxis (InputError naming ``--grid`` on bad input)."""
    from soadwa_cli.yaml_loader import load_yaml_text

    if "=" not in text:
        raise InputError(f"--grid: expected KEY=V1,V2,..., got {short(text)}")
    key, raw = text.split("=", 1)
    path = parse_key(key.strip(), "--grid")
    key = format_key(path)
    texts = split_top_level(raw)
    if any(not t for t in texts):
        raise InputError(f"--grid {key}: an empty value (two commas in a row, or one at an end)")
    values, seen = [], set()
    for t in texts:
        try:
            value = load_yaml_text(t, f"--grid {key}")
        except InputError as exc:
            raise InputError(f"--grid {key}: the value {short(t)} is not valid YAML ({exc})") from None
        ident = json.dumps(value, sort_keys=True, default=str)
        if ident in seen:
            raise InputError(f"--grid {key}: the value {short(t)} is given twice")
        seen.add(ident)
        values.append(value)
    return GridAxis(key, tuple(path), tuple(values), tuple(texts))


def parse_grids(texts: Sequence[str], sets: Sequence[str] = ()) -> list[GridAxis]:
    """Every ``--grid`` (at least one); a key swept twice, or also given by ``--set``, is refused."""
    if not texts:
        raise InputError("--grid: give at least one KEY=V1,V2,... to sweep")
    axes = [parse_grid(t) for t in texts]
    keys = [a.key for a in axes]
    for key in keys:
        if keys.count(key) > 1:
            raise InputError(f"--grid {key}: the key is swept twice; give all its values in one --grid")
    from soadwa_cli.experiments.overrides import parse_set

    for text in sets:
        set_key = format_key(parse_set(text)[0])
        for key in keys:
            if set_key == key or set_key.startswith(key + ".") or key.startswith(set_key + ".") \
                    or set_key.startswith(key + "[") or key.startswith(set_key + "["):
                raise InputError(f"--set {set_key}: overlaps the swept key --grid {key}; give it in one place")
    count = int(np.prod([len(a.values) for a in axes], dtype=float))
    if count > MAX_POINTS:
        raise InputError(f"--grid: {count} points, more than the {MAX_POINTS} a sweep may have")
    return axes


def _text(value: Any) -> str:
    """A value as YAML would write it inline (for names, labels and --set texts)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float, str)):
        return str(value)
    return json.dumps(value, separators=(",", ":"), sort_keys=True, default=str)


def _safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._+,=-]+", "", text.replace("/", "-").replace(" ", "")) or "x"


def axis_labels(axes: Sequence[GridAxis]) -> list[str]:
    """Short labels for the axes: the key's last part, or the whole key when two axes share it."""
    last = [next((p for p in reversed(a.path) if isinstance(p, str)), a.key) for a in axes]
    return [_safe(a.key.replace("[", "").replace("]", "")) if last.count(lab) > 1 else _safe(lab)
            for a, lab in zip(axes, last)]


def sweep_points(axes: Sequence[GridAxis]) -> list[SweepPoint]:
    """The Cartesian product of the axes, with their names and --set texts."""
    labels = axis_labels(axes)
    combos = list(itertools.product(*[range(len(a.values)) for a in axes]))
    width = max(2, len(str(len(combos) - 1)))
    points = []
    for index, combo in enumerate(combos):
        values = tuple((a.key, a.values[j]) for a, j in zip(axes, combo))
        sets = tuple(f"{a.key}={a.texts[j]}" for a, j in zip(axes, combo))
        body = "_".join(f"{lab}={_safe(_text(a.values[j]))}" for lab, a, j in zip(labels, axes, combo))
        name = f"p{index:0{width}d}_{body}".encode("utf-8")[:MAX_POINT_NAME].decode("utf-8", "ignore")
        points.append(SweepPoint(index, name, values, sets))
    return points


def point_seed(base_seed: int, index: int) -> int:
    """The base seed of point `index` when the seeds vary across points."""
    return int(np.random.SeedSequence([int(base_seed), int(index)]).generate_state(1, np.uint64)[0] >> np.uint64(1))


def load_points(config: str | Path, axes: Sequence[GridAxis], sets: Sequence[str] = (), trials: int | None = None,
                seed: int | None = None, vary_seeds: bool = False) -> list[tuple[SweepPoint, Any]]:
    """Every point with its validated config (InputError naming the point on bad input)."""
    from soadwa_cli.experiments.config import load_config

    if vary_seeds and any(a.key == "base_seed" for a in axes):
        raise InputError("--vary-seeds: the grid sweeps base_seed already; give one or the other")
    out = []
    for point in sweep_points(axes):
        try:
            cfg = load_config(config, overrides=[*sets, *point.sets]).with_overrides(trials=trials, base_seed=seed)
        except InputError as exc:
            raise InputError(f"--grid point {point.name} ({point.describe()}): {exc}") from None
        if vary_seeds:
            cfg = replace(cfg, base_seed=point_seed(cfg.base_seed, point.index))
        out.append((point, cfg))
    return out
