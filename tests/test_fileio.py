"""Tests of soadwa_cli/fileio.py's compressed .npz writer: numpy reads back the very arrays
``np.savez_compressed`` would have written, names, dtypes and shapes included."""

from __future__ import annotations

import io

import numpy as np

from soadwa_cli.fileio import npz_compressed_bytes


def test_npz_compressed_bytes_reads_back_as_numpys_own():
    rng = np.random.default_rng(0)
    arrays = {"s1/0/soa_dwa/trajectory": rng.normal(size=(500, 3)), "s1/0/dwa/times": np.arange(7.0),
              "empty": np.zeros((0, 2)), "ints": np.arange(5, dtype=np.int64)}
    ours = np.load(io.BytesIO(npz_compressed_bytes(arrays)), allow_pickle=False)
    theirs_buf = io.BytesIO()
    np.savez_compressed(theirs_buf, **arrays)
    theirs = np.load(io.BytesIO(theirs_buf.getvalue()), allow_pickle=False)
    assert ours.files == theirs.files == list(arrays)
    for name in arrays:
        assert ours[name].dtype == theirs[name].dtype and np.array_equal(ours[name], theirs[name])
