"""The checkpoint of a run: every finished trial, appended durably as it completes.

A checkpoint is a folder (``<staging folder>/.soadwa/``) holding

* ``checkpoint.jsonl``: a header line (the run's fingerprint, its trial count), then one line
  per finished trial, ``{"type": "trial", "scenario_index", "trial", "rows", "artifacts"}``, and
  one ``{"type": "session", ...}`` line per start or resume. Each line is written with a single
  ``write`` on an ``O_APPEND`` descriptor and fsynced; a torn last line (a crash mid-write) is
  dropped when the file is read again;
* ``trials/s<scenario>_t<trial>.npz``: the paths and trajectories of a kept trial (written, and
  fsynced, before its line).

The fingerprint is a SHA-256 of the resolved config (trials and seed included), the bytes of its
map files, the number of kept trials, the package version and the source of any planner plugin
the config uses: resuming with anything different is refused.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from soadwa_cli import __version__
from soadwa_cli.errors import InputError
from soadwa_cli.fileio import fsync_dir

FILE = "checkpoint.jsonl"
TRIALS = "trials"
FORMAT = 1


def normalise_row(row: dict) -> dict:
    """A trial row as it reads back from the checkpoint (numpy scalars -> Python values)."""
    return json.loads(json.dumps(row, default=_plain))


def _plain(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def _input_file_hashes(cfg, sc) -> dict:
    """SHA-256 of the files a scenario reads besides its map file: a ROS map's image and a .scen."""
    from soadwa_cli.experiments.config import map_file_path

    files = {}
    if sc.map.file is not None:
        path = map_file_path(cfg, sc.map)
        if path.suffix.lower() in (".yaml", ".yml"):
            from soadwa_cli.grids.formats.ros import read_ros_yaml

            try:
                files["image"] = read_ros_yaml(path).image
            except Exception:  # an unreadable map is reported by validation, not here
                pass
    if getattr(sc, "scen", None) is not None:
        from soadwa_cli.experiments.problem_sets import scen_file_path

        files["scen"] = scen_file_path(cfg, sc.scen)
    out = {}
    for key, path in files.items():
        try:
            out[key] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
        except OSError:
            out[key] = None
    return out


def fingerprint(cfg, keep_trials: int) -> str:
    """SHA-256 of what a run's trials depend on (see the module docstring)."""
    from soadwa_cli.experiments.config import map_file_path

    data = cfg.as_dict()
    data.pop("source", None)
    maps = {}
    for sc in cfg.scenarios:
        if sc.map.file is not None:
            try:
                maps[sc.name] = hashlib.sha256(map_file_path(cfg, sc.map).read_bytes()).hexdigest()
            except OSError:
                maps[sc.name] = None
        extra_inputs = _input_file_hashes(cfg, sc)  # a ROS map's image, a problem set
        if extra_inputs:
            maps[f"{sc.name}/inputs"] = extra_inputs
    extra = {}
    if any(cfg.algorithm(name).uses_plugins for name in cfg.algorithms):  # the plugins' source, too
        from soadwa_cli.experiments.plugins import plugin_provenance

        extra["plugins"] = {target: p.get("sha256") for target, p in plugin_provenance(cfg).items()}
    blob = json.dumps({"config": data, "maps": maps, "keep_trials": keep_trials, "version": __version__, **extra},
                      sort_keys=True, default=_plain)
    return hashlib.sha256(blob.encode()).hexdigest()


@dataclass
class Finished:
    scenario_index: int
    trial: int
    rows: list[dict]
    has_artifacts: bool


@dataclass
class Checkpoint:
    folder: Path
    fingerprint: str
    total: int
    finished: dict[tuple[int, int], Finished] = field(default_factory=dict)
    sessions: list[dict] = field(default_factory=list)

    @property
    def path(self) -> Path:
        return self.folder / FILE

    @classmethod
    def open(cls, folder: str | Path, fingerprint: str, total: int, describe: dict | None = None,
             what: str = "--resume") -> "Checkpoint":
        """Open (or start) the checkpoint in `folder`; refuse one made for another run."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        cp = cls(folder, fingerprint, total)
        if cp.path.exists():
            header, finished, sessions = read(cp.path)
            if header is None or header.get("fingerprint") != fingerprint or header.get("total") != total:
                theirs = (header or {}).get("describe") or {}
                ours = describe or {}
                diff = ", ".join(f"{k} {theirs.get(k)} there, {ours.get(k)} now" for k in ours
                                 if theirs.get(k) != ours.get(k))
                raise InputError(f"{what}: the checkpoint in {folder.parent} was made with a different config or "
                                 f"seed ({diff or 'the config differs'}); run without --resume to start over")
            cp.finished = finished
            cp.sessions = sessions
        else:
            cp._append({"type": "header", "format": FORMAT, "fingerprint": fingerprint, "total": total,
                        "describe": describe or {}, "version": __version__})
            fsync_dir(folder)
        session = {"type": "session", "pid": os.getpid(), "started_utc": _now(),
                   "finished_before": len(cp.finished)}
        cp._append(session)
        cp.sessions.append(session)
        return cp

    def add(self, scenario_index: int, trial: int, rows: list[dict], artifacts: dict | None) -> None:
        """Record one finished trial durably (its artifacts first, then its line)."""
        has = bool(artifacts)
        if has:
            save_trial_artifacts(self.folder / TRIALS / f"s{scenario_index}_t{trial}.npz", artifacts)
        self._append({"type": "trial", "scenario_index": scenario_index, "trial": trial, "rows": rows,
                      "artifacts": has})
        self.finished[(scenario_index, trial)] = Finished(scenario_index, trial, rows, has)

    def artifacts(self, scenario_index: int, trial: int) -> dict:
        entry = self.finished.get((scenario_index, trial))
        if entry is None or not entry.has_artifacts:
            return {}
        return load_trial_artifacts(self.folder / TRIALS / f"s{scenario_index}_t{trial}.npz")

    def _append(self, record: dict) -> None:
        line = (json.dumps(record, default=_plain, allow_nan=True) + "\n").encode("utf-8")
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
        try:
            view = memoryview(line)
            while view:
                n = os.write(fd, view)
                view = view[n:]
            os.fsync(fd)
        finally:
            os.close(fd)


def read(path: Path) -> tuple[dict | None, dict[tuple[int, int], Finished], list[dict]]:
    """(header, finished trials, sessions) of a checkpoint file; a torn last line is dropped."""
    header, finished, sessions = None, {}, []
    with open(path, "rb") as fh:
        data = fh.read()
    good = 0
    for raw in data.split(b"\n"):
        if not raw:
            good += 1
            continue
        try:
            rec = json.loads(raw.decode("utf-8"))
        except (ValueError, UnicodeDecodeError):
            break  # a torn line: everything after it is dropped
        good += len(raw) + 1
        kind = rec.get("type") if isinstance(rec, dict) else None
        if kind == "header":
            header = rec
        elif kind == "trial":
            key = (int(rec["scenario_index"]), int(rec["trial"]))
            finished[key] = Finished(key[0], key[1], rec["rows"], bool(rec.get("artifacts")))
        elif kind == "session":
            sessions.append(rec)
    if good < len(data):
        with open(path, "r+b") as fh:
            fh.truncate(min(good, len(data)))
    return header, finished, sessions


def count_finished(folder: Path) -> int:
    """How many trials the checkpoint in `folder` holds (0 when there is none)."""
    path = Path(folder) / FILE
    if not path.is_file():
        return 0
    try:
        with open(path, "rb") as fh:
            return sum(1 for line in fh if line.startswith(b'{"type": "trial"') and line.endswith(b"\n"))
    except OSError:
        return 0


def save_trial_artifacts(path: Path, artifacts: dict) -> None:
    from soadwa_cli.fileio import atomic_write_bytes

    arrays = {f"{alg}/{name}": np.asarray(value, dtype=float)
              for alg, fields in artifacts.items() for name, value in fields.items() if value is not None}
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())


def load_trial_artifacts(path: Path) -> dict:
    out: dict[str, dict[str, np.ndarray]] = {}
    with np.load(path, allow_pickle=False) as data:
        for key in data.files:
            alg, name = key.rsplit("/", 1)
            out.setdefault(alg, {})[name] = data[key]
    return out


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
