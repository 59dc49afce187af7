"""Results folders: where a run may write, how it is staged, locked and moved into place.

Rules (docs/guide.md, "Output files"):

* A run writes into a hidden staging folder ``.<name>.partial`` next to its target, which also
  keeps its checkpoint (``.soadwa/``). At the end the staging folder is renamed into place.
* The target may be missing, an empty folder or a soadwa results folder (its ``manifest.json``
  says ``"tool": "soadwa"``). Anything else (a folder holding other files, a file, a symbolic
  link, the current folder or one that contains it, a path that cannot be written) is refused
  before any trial runs, and nothing is touched.
* A target that already holds finished results (a run's, a sweep's, a reproduction's) is refused
  before any trial runs, so that no finished run is replaced by accident: ``force`` replaces it,
  and ``resume`` continues an interrupted run to it (its staging folder holds the checkpoint).
  Folders nested in a staging folder (a sweep's points, a reproduction's experiments) are their
  caller's, which passed this check.
* A results folder is replaced only when every file in it is one soadwa wrote: those the manifest
  lists, and those that ``soadwa stats`` and ``soadwa plot`` add. With ``force``, a results folder
  holding other files is replaced too, and those files are carried over into the new folder
  at the same places. soadwa never deletes a file it did not write.
* While a run lives it holds an exclusive ``flock`` on ``.<name>.lock`` next to the target, so a
  second run to the same target is refused at once. The kernel drops the lock when the process
  dies, whatever kills it.
* Staging folders record their owner (pid, process start time). A new run removes the stale
  ones of its target (those whose owner is dead), unless it resumes one.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import shutil
import socket
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from soadwa_cli.errors import InputError, short

MANIFEST = "manifest.json"
INTERNAL = ".soadwa"  # inside a staging folder: owner.json, the checkpoint, per-trial artifacts
OWNER = "owner.json"
#: files that soadwa adds to a finished results folder later (soadwa stats, soadwa plot)
LATER_FILES = ("stats_anova.csv", "stats_pairwise.csv", "stats_success.csv", "stats_points.csv",
               "stats_points_success.csv",
               "barn_summary.csv", "barn_pairs.csv", "barn.md", "barn_score_vs_difficulty.png")  # BARN runs
LATER_DIRS = ("figures",)


# ----------------------------------------------------------------------------- names

def staging_path(target: Path) -> Path:
    return target.parent / f".{target.name}.partial"


def lock_path(target: Path) -> Path:
    return target.parent / f".{target.name}.lock"


def old_prefix(target: Path) -> str:
    return f".{target.name}.old-"


# ----------------------------------------------------------------------------- what a folder holds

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


def _listing(names: list[str], n: int = 3) -> str:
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
                         f"{_listing(_top_level(state.foreign))}); "
                         f"nothing was changed; give another {label}")
    if state.kind == "results" and state.foreign and not force:
        raise InputError(f"{where}: holds files soadwa did not write ({_listing(state.foreign)}); use --force to "
                         f"replace the results and keep those files, or give another {label}")
    for parent in absolute.parents:
        if parent.exists():
            if not parent.is_dir():
                raise InputError(f"{where}: {parent} is a file, not a folder")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise InputError(f"{where}: cannot write in {parent} (permission denied)")
            break
    return state


# ----------------------------------------------------------------------------- owners and locks

def process_start_ticks(pid: int) -> int | None:
    """The process's start time in clock ticks since boot (Linux), to tell a reused pid apart."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            text = fh.read().decode("ascii", "replace")
        return int(text[text.rindex(")") + 2:].split()[19])
    except (OSError, ValueError, IndexError):
        return None


def owner_alive(owner: dict) -> bool:
    """Whether the process that wrote an owner record still runs (on this host)."""
    pid = owner.get("pid")
    if not isinstance(pid, int) or pid <= 0:
        return False
    if owner.get("host") not in (None, socket.gethostname()):
        return True  # another machine's: we cannot tell, so leave it
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    started = owner.get("start_ticks")
    now = process_start_ticks(pid)
    if started is not None and now is not None and started != now:
        return False  # the pid was reused
    if _is_zombie(pid):
        return False
    return True


def _is_zombie(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            text = fh.read().decode("ascii", "replace")
        return text[text.rindex(")") + 2:].split()[0] in ("Z", "X")
    except (OSError, ValueError, IndexError):
        return False


def owner_record() -> dict:
    pid = os.getpid()
    return {"tool": "soadwa", "pid": pid, "start_ticks": process_start_ticks(pid), "host": socket.gethostname(),
            "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "argv": list(sys.argv)}


def read_owner(stage: Path) -> dict | None:
    try:
        data = json.loads((stage / INTERNAL / OWNER).read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    return data if isinstance(data, dict) and data.get("tool") == "soadwa" else None


def write_owner(stage: Path) -> None:
    from soadwa_cli.fileio import atomic_write_json

    atomic_write_json(stage / INTERNAL / OWNER, owner_record())


class FolderLock:
    """An exclusive, non-blocking flock on a lock file; the file is removed on release."""

    def __init__(self, path: Path, what: str):
        self.path = path
        self.what = what
        self.fd: int | None = None

    def acquire(self) -> None:
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
            except OSError as exc:
                raise InputError(f"{self.what}: cannot write in {self.path.parent} "
                                 f"({exc.strerror or exc})") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                holder = _read_pid(fd)
                os.close(fd)
                if exc.errno in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                    who = f" (pid {holder})" if holder else ""
                    raise InputError(f"{self.what}: in use by another soadwa run{who}; wait for it to finish "
                                     "or give another --out") from None
                raise InputError(f"{self.what}: cannot lock {self.path} ({exc.strerror or exc})") from None
            try:
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if not same:  # the previous holder removed the file between our open and our lock
                os.close(fd)
                continue
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            self.fd = fd
            return

    def release(self) -> None:
        if self.fd is None:
            return
        try:
            os.unlink(self.path)
        except OSError:
            pass
        os.close(self.fd)
        self.fd = None


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
        return int(text) if text.isdigit() else None
    except (OSError, ValueError):
        return None


# ----------------------------------------------------------------------------- removing safely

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


class signals_deferred:
    """Hold SIGINT and SIGTERM back for the duration of a block (in the thread that runs it);
    they are delivered, and their handlers run, when it ends."""

    def __enter__(self):
        import signal

        self._signals = {signal.SIGINT, signal.SIGTERM}
        try:
            self._old = signal.pthread_sigmask(signal.SIG_BLOCK, self._signals)
        except (AttributeError, OSError, ValueError):
            self._old = None
        return self

    def __exit__(self, *exc):
        import signal

        if self._old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, self._old)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


# ----------------------------------------------------------------------------- the staged results folder

class ResultsFolder:
    """Stage, lock and place one results folder.

    ``with ResultsFolder(target) as rf:`` checks the target (InputError, nothing touched), locks
    it, removes its stale staging folders and opens the staging folder ``rf.stage`` (with
    ``resume``: the interrupted run's one, if there is one). Write the results into ``rf.stage``
    and call ``rf.commit()``. Leaving the block by an exception keeps the staging folder when it
    holds a checkpoint (for ``--resume``), except after bad input.

    With `keep_finished` (default: for a locked, top-level target), a target holding finished
    results is refused unless `force`, or `resume` with an interrupted run's staging folder.
    """

    def __init__(self, target: str | Path, *, force: bool = False, resume: bool = False, label: str = "--out",
                 lock: bool = True, notify: Callable[[str], None] | None = None, keep_finished: bool | None = None):
        self.target = Path(target)
        self.force = force
        self.resume = resume
        self.label = label
        self.lock_needed = lock
        self.keep_finished = lock if keep_finished is None else keep_finished
        self.notify = notify or (lambda message: None)
        self.stage = staging_path(self.target)
        self.resumed = False  # True when an interrupted run's staging folder was reopened
        self.committed = False
        self._lock: FolderLock | None = None
        self._created_stage = False
        self._created_parents: list[Path] = []

    @property
    def internal(self) -> Path:
        return self.stage / INTERNAL

    # -- entering
    def __enter__(self) -> "ResultsFolder":
        where = f"{self.label} {self.target}"
        check_target(self.target, self.force, self.label)
        self._check_finished()
        try:
            self._make_parents()
            if self.lock_needed:
                self._lock = FolderLock(lock_path(self.target), where)
                self._lock.acquire()
            self._check_finished()  # again under the lock, before any stale checkpoint is discarded
            self._clean_stale()
            check_target(self.target, self.force, self.label)  # again, now that we hold the lock
            self._open_stage(where)
        except BaseException:
            self._release()
            self._remove_created_parents()
            raise
        return self

    def _check_finished(self) -> None:
        """Refuse a target that holds finished results (see the class docstring)."""
        if not self.keep_finished or self.force or folder_state(self.target).kind != "results":
            return
        where = f"{self.label} {self.target}"
        interrupted = self.stage.is_dir() and not self.stage.is_symlink() and read_owner(self.stage) is not None
        if self.resume and interrupted:
            return
        if self.resume:
            raise InputError(f"{where}: holds finished results and no interrupted run to resume; nothing was "
                             f"changed; use --force to replace them, or give another {self.label}")
        also = " (an interrupted run to it can be continued with --resume)" if interrupted else ""
        raise InputError(f"{where}: already holds finished results{also}; nothing was changed; use --force to "
                         f"replace them, --resume to continue an interrupted run, or give another {self.label}")

    def _make_parents(self) -> None:
        missing = [p for p in [self.target.parent, *self.target.parent.parents] if not p.exists()]
        for p in reversed(missing):
            try:
                p.mkdir()
            except FileExistsError:
                continue
            except OSError as exc:
                raise InputError(f"{self.label} {self.target}: cannot create the folder {p} "
                                 f"({exc.strerror or exc})") from None
            self._created_parents.append(p)

    def _clean_stale(self) -> None:
        parent = self.target.parent
        prefix = old_prefix(self.target)
        try:
            olds = [p for p in parent.iterdir() if p.name.startswith(prefix) and p.is_dir() and not p.is_symlink()]
        except OSError:
            olds = []
        for old in olds:
            left = remove_owned(old)
            if left and folder_state(self.target).kind == "results":
                left = carry_over(old, self.target, left)
                if not left:
                    remove_owned(old, set())
            if left:
                self.notify(f"note: kept {old}: it holds files soadwa did not write ({_listing(left)})")
        if self.stage.exists() or self.stage.is_symlink():
            owner = read_owner(self.stage) if self.stage.is_dir() and not self.stage.is_symlink() else None
            if owner is None:
                raise InputError(f"{self.label} {self.target}: {self.stage} exists and is not a soadwa staging "
                                 "folder; move it away")
            if owner_alive(owner):
                raise InputError(f"{self.label} {self.target}: in use by another soadwa run (pid {owner['pid']}); "
                                 "wait for it to finish or give another --out")
            if not self.resume:
                trials, folders = stage_work(self.stage)
                remove_stage(self.stage)
                if trials or folders:
                    done = f"{trials} trials" + (f" and {folders} finished experiments" if folders else "")
                    self.notify(f"note: discarded the checkpoint of an interrupted run ({done} done) in "
                                f"{self.stage}; use --resume to continue such a run instead")

    def _open_stage(self, where: str) -> None:
        if self.stage.is_dir():
            self.resumed = True
        else:
            try:
                os.mkdir(self.stage)
            except OSError as exc:
                raise InputError(f"{where}: cannot create {self.stage} ({exc.strerror or exc})") from None
            self._created_stage = True
        try:
            self.internal.mkdir(exist_ok=True)
            write_owner(self.stage)
        except OSError as exc:
            raise InputError(f"{where}: cannot write in {self.stage} ({exc.strerror or exc})") from None

    # -- committing
    def files(self) -> list[str]:
        """Files written so far into the staging folder (what the manifest records)."""
        return walk_files(self.stage)

    def commit(self) -> Path:
        """Move the staging folder into place (see the module's rules)."""
        where = f"{self.label} {self.target}"
        state = folder_state(self.target)
        keep = f"; the finished results are kept in {self.stage}: run again with --resume"
        if state.kind in ("symlink", "file", "foreign"):
            raise InputError(f"{where}: was changed during the run and is no longer a results folder{keep}")
        if state.kind == "results" and state.foreign and not self.force:
            raise InputError(f"{where}: now holds files soadwa did not write ({_listing(state.foreign)}){keep} "
                             "--force")
        old = None
        with signals_deferred():  # the renames happen together or not at all, whatever the user presses
            if state.kind in ("missing", "empty"):
                os.rename(self.stage, self.target)  # onto an empty folder, too (POSIX)
            else:
                old = self.target.parent / f"{old_prefix(self.target)}{os.getpid()}"
                os.rename(self.target, old)
                os.rename(self.stage, self.target)
                left = carry_over(old, self.target, state.foreign)
            self.committed = True
            _fsync_dir(self.target.parent)
        shutil.rmtree(self.target / INTERNAL, ignore_errors=True)  # the checkpoint, kept until now
        if old is not None:
            left = remove_owned(old, owned_files(old) - set(left))
            if left:
                self.notify(f"note: kept {old}: it holds files soadwa did not write ({_listing(left)})")
        return self.target

    # -- leaving
    def has_checkpoint(self) -> bool:
        return any(stage_work(self.stage))

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if not self.committed and self.stage.exists():
                keep = exc_type is not None and not issubclass(exc_type, InputError) and self.has_checkpoint()
                if not keep and (self._created_stage or not self.resumed):
                    remove_stage(self.stage)
                if not self.stage.exists():
                    self._remove_created_parents()
        finally:
            self._release()

    def _release(self) -> None:
        if self._lock is not None:
            self._lock.release()
            self._lock = None

    def _remove_created_parents(self) -> None:
        for p in reversed(self._created_parents):
            try:
                p.rmdir()
            except OSError:
                break
        self._created_parents = []
