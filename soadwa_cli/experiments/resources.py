"""Resolve a user's config or map name: a path, else a bundled file of that name (the bundled
folders: :mod:`soadwa_cli.bundled`; the BARN worlds: :mod:`soadwa_cli.grids.formats.barn`)."""

from __future__ import annotations

from pathlib import Path

from soadwa_cli.bundled import bundled_dir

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
