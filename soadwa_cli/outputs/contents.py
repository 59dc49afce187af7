"""What a folder holds: soadwa's manifest, the files soadwa wrote (and those it did not), the
folder's state, whether it may receive results (:func:`check_target`), and the work kept in a
staging folder (the rules: :mod:`soadwa_cli.outputs`)."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from soadwa_cli.errors import InputError, short
from soadwa_cli.outputs.names import INTERNAL, LATER_DIRS, LATER_FILES, MANIFEST


def read_manifest(folder: Path) -> dict | None:
    """The folder's manifest if it is soadwa's (a JSON object with "tool": "soadwa"), else None."""
    try:
        path = folder / MANIFEST
        if path.is_symlink() or not path.is_file() or path.stat().st_size > 64 << 20:
            return None
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    return data if isinstance(data, dict) and data.get("tool") == "soadwa" else None


def walk_files(folder: Path, skip_internal: bool = True, empty_dirs: bool = False) -> list[str]:
    """Relative POSIX paths of every non-folder entry under `folder` (symbolic links are entries,
    never followed), sorted; with `empty_dirs`, empty folders too, as ``"name/"``."""
    out = []
    for root, dirs, files in os.walk(folder):
        rel_root = Path(root).relative_to(folder)
        if skip_internal:
            dirs[:] = [d for d in dirs if d != INTERNAL]
        for d in list(dirs):
            if (Path(root) / d).is_symlink():  # os.walk lists links to folders as folders
                files.append(d)
                dirs.remove(d)
        out.extend((rel_root / name).as_posix() for name in files)
        if empty_dirs and not files and not dirs and rel_root != Path("."):
            out.append(rel_root.as_posix() + "/")
    return sorted(out)


LEGACY_REPRODUCTION_FILES = ("comparison.csv", "claims.csv", "report.md")


def legacy_reproduction(folder: Path) -> set[str] | None:
    """The files of a reproduction folder written before reproductions had a manifest of their
    own (experiment folders with manifests, comparison.csv, claims.csv, report.md, NAME.md),
    or None if `folder` is not one."""
    try:
        entries = list(folder.iterdir())
    except OSError:
        return None
    subs = [e for e in entries if e.is_dir() and not e.is_symlink()]
    if not subs or any(read_manifest(d) is None for d in subs):
        return None
    names = set(LEGACY_REPRODUCTION_FILES) | {f"{d.name}.md" for d in subs}
    files = [e for e in entries if e not in subs]
    if not any(e.name == "report.md" for e in files) or any(e.name not in names or e.is_symlink() for e in files):
        return None
    owned = {e.name for e in files}
    for d in subs:
        owned.update(f"{d.name}/{p}" for p in owned_files(d))
    return owned


def owned_files(folder: Path, manifest: dict | None = None) -> set[str]:
    """The files under a results folder that soadwa wrote (relative POSIX paths)."""
    manifest = read_manifest(folder) if manifest is None else manifest
    if manifest is None:
        return legacy_reproduction(folder) or set()
    owned = {MANIFEST}
    listed = manifest.get("files")
    if isinstance(listed, list):
        owned.update(p for p in listed if _plain_relative(p))
    else:  # a folder written before soadwa recorded its files: the names it writes
        owned.update({"trials.csv", "summary.csv", "summary.md", "trajectories.npz"})
    present = walk_files(folder, skip_internal=False)
    for rel in present:
        parts = Path(rel).parts
        if parts[0] == INTERNAL:  # a checkpoint left by a run killed just after its commit
            owned.add(rel)
        if (len(parts) == 1 and parts[0] in LATER_FILES) or (
                len(parts) == 2 and parts[0] in LATER_DIRS and rel.endswith(".png")):
            owned.add(rel)
        if len(parts) >= 2 and parts[-1] == MANIFEST:  # a nested results folder (reproduce)
            sub = folder.joinpath(*parts[:-1])
            owned.update(f"{Path(*parts[:-1]).as_posix()}/{p}" for p in owned_files(sub))
    # only what is there, reached without passing through a symbolic link
    return {rel for rel in owned if rel in present and not _through_link(folder, rel)}


def _plain_relative(rel) -> bool:
    return isinstance(rel, str) and bool(rel) and not Path(rel).is_absolute() and ".." not in Path(rel).parts


def _through_link(folder: Path, rel: str) -> bool:
    return any((folder / parent).is_symlink() for parent in Path(rel).parents if parent != Path("."))


@dataclass
class FolderState:
    kind: str  # "missing", "empty", "results", "foreign", "file", "symlink"
    foreign: list[str] = field(default_factory=list)  # files soadwa did not write


def folder_state(path: Path) -> FolderState:
    if path.is_symlink():
        return FolderState("symlink")
    if not path.exists():
        return FolderState("missing")
    if not path.is_dir():
        return FolderState("file")
    try:
        entries = walk_files(path, skip_internal=False, empty_dirs=True)
    except OSError:
        return FolderState("foreign", ["(unreadable)"])
    if not entries:
        return FolderState("empty")
    manifest = read_manifest(path)
    owned = owned_files(path, manifest) if manifest is not None else legacy_reproduction(path)
    if owned is None:
        return FolderState("foreign", entries)
    return FolderState("results", [p for p in entries if p not in owned])


def _top_level(names: list[str]) -> list[str]:
    """The first components of relative paths, folders with a trailing slash, in order."""
    out = []
    for name in names:
        head, sep, _ = name.partition("/")
        entry = head + ("/" if sep else "")
        if entry not in out:
            out.append(entry)
    return out


def listing(names: list[str], n: int = 3) -> str:
    shown = ", ".join(short(name, 60).strip("'\"") for name in names[:n])
    return shown + (f" and {len(names) - n} more" if len(names) > n else "")


def check_target(target: Path, force: bool, label: str = "--out") -> FolderState:
    """Raise InputError (nothing touched) if `target` may not receive results; else its state."""
    where = f"{label} {target}"
    absolute = Path(os.path.abspath(target))
    try:
        cwd = Path(os.getcwd())
    except OSError:
        cwd = None
    if cwd is not None and (absolute == cwd or absolute in cwd.parents):
        raise InputError(f"{where}: is the current folder or contains it; give a folder for the results, "
                         f"such as {label} results/NAME")
    if absolute.name in ("", ".", ".."):
        raise InputError(f"{where}: not a folder name")
    state = folder_state(target)
    if state.kind == "symlink":
        raise InputError(f"{where}: is a symbolic link; give the folder itself")
    if state.kind == "file":
        raise InputError(f"{where}: is a file, not a results folder; give another {label}")
    if state.kind == "foreign":
        raise InputError(f"{where}: exists and is not a soadwa results folder (it holds "
                         f"{listing(_top_level(state.foreign))}); "
                         f"nothing was changed; give another {label}")
    if state.kind == "results" and state.foreign and not force:
        raise InputError(f"{where}: holds files soadwa did not write ({listing(state.foreign)}); use --force to "
                         f"replace the results and keep those files, or give another {label}")
    for parent in absolute.parents:
        if parent.exists():
            if not parent.is_dir():
                raise InputError(f"{where}: {parent} is a file, not a folder")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise InputError(f"{where}: cannot write in {parent} (permission denied)")
            break
    return state


def stage_work(stage: Path) -> tuple[int, int]:
    """(trials in the checkpoints, finished results folders) inside a staging folder, nested
    staging folders (reproduce's experiments) included."""
    from soadwa_cli.experiments.checkpoint import count_finished

    trials, folders = count_finished(stage / INTERNAL), 0
    try:
        children = [c for c in stage.iterdir() if c.is_dir() and not c.is_symlink() and c.name != INTERNAL]
    except OSError:
        return trials, folders
    for child in children:
        if child.name.startswith(".") and child.name.endswith(".partial"):
            trials += stage_work(child)[0]
        elif read_manifest(child) is not None:
            folders += 1
    return trials, folders
