"""Locate the bundled `configs/` and `maps/` folders.

In a wheel they are package data (`soadwa_cli/configs`, `soadwa_cli/maps`); in a source
checkout or an editable install they sit beside the package at the repository root.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parents[1]  # the soadwa_cli package


def bundled_dir(name: str) -> Path:
    """Path of the bundled folder `name` ("configs" or "maps")."""
    for candidate in (_PACKAGE_DIR / name, _PACKAGE_DIR.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"bundled folder {name!r} not found next to {_PACKAGE_DIR}")


def resolve_path(value: str | Path, kind: str, suffixes: tuple[str, ...]) -> Path:
    """Resolve a user path, falling back to a bundled file of that name.

    `kind` is "configs" or "maps"; `suffixes` are tried when `value` has no suffix.
    Returns the first existing candidate, or the path as given (so the caller reports it).
    """
    path = Path(value)
    if path.exists():
        return path
    if kind == "maps":  # the BARN worlds barn_0 .. barn_299 live in one archive (grids/formats/barn.py)
        from soadwa_cli.grids.formats.barn import bundled_barn_path

        barn = bundled_barn_path(value)
        if barn is not None:
            return barn
    names = [path.name] if path.suffix else [path.name + s for s in suffixes]
    try:
        base = bundled_dir(kind)
    except FileNotFoundError:
        return path
    for name in names:
        candidate = base / name
        if candidate.exists():
            return candidate
    # a bundled file in a subfolder, such as maps/movingai/arena.map ("movingai/arena")
    if not path.is_absolute() and len(path.parts) > 1 and ".." not in path.parts:
        for name in names:
            candidate = base / path.parent / name
            if candidate.exists():
                return candidate
    return path
