"""Atomic file writes: a file either appears complete or not at all.

Each write goes to a temporary file in the same folder, is flushed to disk and then renamed
over the target (``os.replace`` is atomic on POSIX), so an interrupted run never leaves a
half-written file with the final name. Files get the permissions the umask allows (``0666 &
~umask``), like any file a program creates, not mkstemp's private 0600. JSON is strict: NaN and
infinity become ``null``.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~current_umask())
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


NPZ_COMPRESS_LEVEL = 1  # zlib level of compressed .npz files: 1 instead of numpy's 6 (faster, a little larger)


def npz_compressed_bytes(arrays: dict, level: int = NPZ_COMPRESS_LEVEL) -> bytes:
    """``np.savez_compressed`` of `arrays` (name -> array) into bytes, at zlib `level`: the same
    archive numpy writes (one ``<name>.npy`` member each, deflated, zip64), which ``np.load`` reads."""
    import io
    import zipfile

    import numpy as np

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=level, allowZip64=True) as zf:
        for name, value in arrays.items():
            with zf.open(f"{name}.npy", "w", force_zip64=True) as fh:
                np.lib.format.write_array(fh, np.asanyarray(value), allow_pickle=False)
    return buf.getvalue()


def fsync_dir(path: str | Path) -> None:
    """Flush a folder's entries (a rename or a new file in it) to disk; a folder that cannot be
    opened or synced (some filesystems) is left as it is."""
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


def current_umask() -> int:
    """The process's umask, read without changing it where the system allows (Linux)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)  # elsewhere: set and restore at once
    os.umask(mask)
    return mask


def atomic_write_text(path: str | Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | Path, obj: Any) -> None:
    atomic_write_text(path, json.dumps(strict_json(obj), indent=2, sort_keys=False, allow_nan=False,
                                       default=_json_default) + "\n")


def strict_json(obj: Any) -> Any:
    """`obj` with every non-finite float (NaN, infinity), also numpy's, replaced by None."""
    import numpy as np

    if isinstance(obj, dict):
        return {k: strict_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict_json(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return strict_json(obj.tolist())
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    return obj


def atomic_write_csv(path: str | Path, frame) -> None:
    """Write a pandas DataFrame as CSV atomically (floats with full precision)."""
    atomic_write_text(path, frame.to_csv(index=False, lineterminator="\n"))


def _json_default(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
