"""Locate the bundled `configs/` and `maps/` folders.

In a wheel they are package data (`soadwa_cli/configs`, `soadwa_cli/maps`); in a source
checkout or an editable install they sit beside the package at the repository root.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent  # the soadwa_cli package


def bundled_dir(name: str) -> Path:
    """Path of the bundled folder `name` ("configs" or "maps")."""
    for candidate in (_PACKAGE_DIR / name, _PACKAGE_DIR.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"bundled folder {name!r} not found next to {_PACKAGE_DIR}")
