"""The staged results folder (:class:`ResultsFolder`): check the target, lock it, stage the
results, and move them into place at once (the rules: :mod:`soadwa_cli.outputs`)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Callable

from soadwa_cli.errors import InputError
from soadwa_cli.fileio import fsync_dir
from soadwa_cli.outputs.contents import check_target, folder_state, listing, owned_files, stage_work, walk_files
from soadwa_cli.outputs.names import INTERNAL, lock_path, old_prefix, staging_path
from soadwa_cli.outputs.owners import FolderLock, owner_alive, read_owner, write_owner
from soadwa_cli.outputs.removal import carry_over, remove_owned, remove_stage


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
                self.notify(f"note: kept {old}: it holds files soadwa did not write ({listing(left)})")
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
        """Move the staging folder into place (see the rules of :mod:`soadwa_cli.outputs`)."""
        where = f"{self.label} {self.target}"
        state = folder_state(self.target)
        keep = f"; the finished results are kept in {self.stage}: run again with --resume"
        if state.kind in ("symlink", "file", "foreign"):
            raise InputError(f"{where}: was changed during the run and is no longer a results folder{keep}")
        if state.kind == "results" and state.foreign and not self.force:
            raise InputError(f"{where}: now holds files soadwa did not write ({listing(state.foreign)}){keep} "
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
            fsync_dir(self.target.parent)
        shutil.rmtree(self.target / INTERNAL, ignore_errors=True)  # the checkpoint, kept until now
        if old is not None:
            left = remove_owned(old, owned_files(old) - set(left))
            if left:
                self.notify(f"note: kept {old}: it holds files soadwa did not write ({listing(left)})")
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
