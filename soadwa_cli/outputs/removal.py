"""Removing and moving only what soadwa wrote: the owned files of a replaced folder, a staging
folder with soadwa's owner record, and the carrying over of other files into a new folder."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from soadwa_cli.outputs.contents import owned_files, walk_files
from soadwa_cli.outputs.names import MANIFEST
from soadwa_cli.outputs.owners import read_owner


def remove_owned(folder: Path, owned: set[str] | None = None) -> list[str]:
    """Delete the files soadwa wrote under `folder` (manifests last), then the folders that this
    left empty. Returns what remains (what soadwa did not write); `folder` goes only if empty."""
    owned = owned_files(folder) if owned is None else owned
    emptied = set()
    for rel in sorted(owned, key=lambda p: (Path(p).name == MANIFEST, -p.count("/"), p)):
        _unlink(folder / rel)
        emptied.update(Path(rel).parents)
    for rel in sorted(emptied, key=lambda p: -len(p.parts)):
        if rel != Path("."):
            try:
                (folder / rel).rmdir()
            except OSError:
                pass
    try:
        folder.rmdir()
    except OSError:
        pass
    return walk_files(folder, skip_internal=False, empty_dirs=True) if folder.exists() else []


def _unlink(path: Path) -> None:
    try:
        if path.is_symlink() or not path.is_dir():
            path.unlink()
    except FileNotFoundError:
        pass


def remove_stage(stage: Path) -> None:
    """Delete a staging folder; only one with soadwa's owner record (all of it is soadwa's)."""
    if stage.is_dir() and not stage.is_symlink() and read_owner(stage) is not None:
        shutil.rmtree(stage, ignore_errors=True)


def carry_over(src: Path, dst: Path, files: list[str]) -> list[str]:
    """Move `files` (relative paths) from folder `src` to the same places under `dst`; returns
    those that could not be moved (their place is taken)."""
    left = []
    for rel in files:
        a, b = src / rel, dst / rel
        if b.exists() or b.is_symlink():
            left.append(rel)
            continue
        try:
            b.parent.mkdir(parents=True, exist_ok=True)
            os.rename(a, b)
        except OSError:
            left.append(rel)
            continue
        for parent in Path(rel.rstrip("/")).parents:  # folders the move emptied exist in `dst` now
            if parent == Path("."):
                break
            try:
                (src / parent).rmdir()
            except OSError:
                break
    return left
