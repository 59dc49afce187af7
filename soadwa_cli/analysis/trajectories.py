"""Keep paths and trajectories of a few trials in one ``trajectories.npz`` for later figures.

Keys are ``<scenario>/<trial>/<algorithm>/<field>``; every value is a numeric array.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from soadwa_cli.fileio import atomic_write_bytes, npz_compressed_bytes


def save_artifacts(path: str | Path, artifacts: dict[tuple[str, int], dict]) -> None:
    arrays = {}
    for (scenario, trial), by_alg in artifacts.items():
        for alg, fields in by_alg.items():
            for name, value in fields.items():
                if value is not None:
                    arrays[f"{scenario}/{trial}/{alg}/{name}"] = np.asarray(value, dtype=float)
    atomic_write_bytes(path, npz_compressed_bytes(arrays))


def load_artifacts(path: str | Path) -> dict[tuple[str, int], dict[str, dict[str, np.ndarray]]]:
    out: dict[tuple[str, int], dict[str, dict[str, np.ndarray]]] = {}
    with np.load(path, allow_pickle=False) as data:
        for key in data.files:
            scenario, trial, alg, name = key.rsplit("/", 3)
            out.setdefault((scenario, int(trial)), {}).setdefault(alg, {})[name] = data[key]
    return out
