"""The kernels' contract under numpy's CPU feature sets (run by .ci/run after the test suite).

numpy picks SIMD code for some float64 functions (atan2, exp, asin, ...) by the CPU it runs on;
``NPY_DISABLE_CPU_FEATURES``, set before numpy is imported, switches dispatch targets off.

    python tools/cpu_features.py baseline
        prints the value of NPY_DISABLE_CPU_FEATURES that switches off every dispatch target this
        numpy has (numpy's baseline code only: on x86-64, no AVX2 and no AVX-512)

    python tools/cpu_features.py reproduce [--trials N]
        runs `soadwa reproduce --quick` under the machine's full feature set and under the baseline,
        then compares the two: every claim's verdicts (claims.csv) must be the same, except those
        of planning time (CPU seconds, which differ between any two runs), and every trials.csv
        must agree, timing columns aside: text and counts equal, floats within the kernels'
        contract (tests/contract.py). Exit status 0 when they agree, 1 when not.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from contract import FLOAT_ATOL, FLOAT_RTOL  # noqa: E402

from soadwa_cli.analysis.claims import TIMING_METRICS  # noqa: E402

TIMING_SUFFIX = "_time_s"


def baseline_features() -> str:
    """Every dispatch target of this numpy, space-separated (numpy refuses only baseline names)."""
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__
    except ImportError:  # numpy 1.x
        from numpy.core._multiarray_umath import __cpu_dispatch__
    return " ".join(__cpu_dispatch__)


def _reproduce(out: Path, env: dict, trials: int | None) -> None:
    args = [sys.executable, "-m", "soadwa_cli", "reproduce", "--quick", "--out", str(out), "--workers", "2"]
    if trials:
        args += ["--trials", str(trials)]
    done = subprocess.run(args, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if done.returncode:
        sys.stderr.write(done.stderr[-4000:])
        raise SystemExit(f"soadwa reproduce --quick --out {out} exited with {done.returncode}")


def _texts(column) -> list[str]:
    """A column's cells as text, a missing cell as the empty text (pandas keeps NaN in str columns)."""
    import pandas as pd

    return ["" if pd.isna(v) else str(v) for v in column]


def _read_metric(claim: str, metric: str) -> str:
    """The metric of ours that a claims.csv row reads (c31 is read two ways)."""
    from soadwa_cli.analysis import paper
    from soadwa_cli.analysis.claims import C31_READINGS

    return C31_READINGS.get(claim) or paper.METRIC_NAMES.get(metric, metric)


def _verdict_columns(claims) -> list[str]:
    return [c for c in claims.columns if c.endswith(("holds", "verdict", "significant", "weak", "direction"))]


def compare(full: Path, base: Path) -> tuple[list[str], str]:
    """(differences, summary) between two reproductions' claims and trials."""
    import numpy as np
    import pandas as pd

    problems = []
    claims_a, claims_b = pd.read_csv(full / "claims.csv"), pd.read_csv(base / "claims.csv")
    columns = _verdict_columns(claims_a)
    timing = np.array([_read_metric(c, m) in TIMING_METRICS for c, m in zip(claims_a["claim"], claims_a["metric"])])
    kept_a, kept_b = claims_a[~timing], claims_b[~timing[:len(claims_b)]]
    if len(claims_a) != len(claims_b):
        problems.append(f"claims.csv: {len(claims_a)} rows against {len(claims_b)}")
    else:
        for col in columns:
            differ = np.array(_texts(kept_a[col])) != np.array(_texts(kept_b[col]))
            for i in np.flatnonzero(differ):
                problems.append(f"claims.csv: {kept_a.iloc[i, 0]} {col}: {kept_a[col].iloc[i]} against "
                                f"{kept_b[col].iloc[i]}")
    trials = rows = 0
    for path_a in sorted(full.rglob("trials.csv")):
        path_b = base / path_a.relative_to(full)
        a, b = pd.read_csv(path_a), pd.read_csv(path_b)
        keep = [c for c in a.columns if not c.endswith(TIMING_SUFFIX)]
        if list(a.columns) != list(b.columns) or len(a) != len(b):
            problems.append(f"{path_a.relative_to(full)}: other columns or rows")
            continue
        for col in keep:
            x, y = a[col], b[col]
            if pd.api.types.is_float_dtype(x) and pd.api.types.is_float_dtype(y):
                same = np.isclose(y.values, x.values, rtol=FLOAT_RTOL, atol=FLOAT_ATOL, equal_nan=True)
            else:
                same = np.array(_texts(x)) == np.array(_texts(y))
            for i in np.flatnonzero(~same)[:3]:
                problems.append(f"{path_a.relative_to(full)} row {i} {col}: {x.iloc[i]!r} against {y.iloc[i]!r}")
        trials += 1
        rows += len(a)
    summary = (f"{len(kept_a)} claims' verdicts ({len(columns)} columns; {int(timing.sum())} planning-time claims "
               f"left out) and {rows} trial rows in {trials} trials.csv files compared")
    return problems, summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("baseline")
    rep = sub.add_parser("reproduce")
    rep.add_argument("--trials", type=int)
    args = parser.parse_args(argv)
    if args.command == "baseline":
        print(baseline_features())
        return 0
    env = {k: v for k, v in os.environ.items() if k != "NPY_DISABLE_CPU_FEATURES"}
    with tempfile.TemporaryDirectory(prefix="soadwa-features-") as tmp:
        full, base = Path(tmp) / "full", Path(tmp) / "baseline"
        _reproduce(full, env, args.trials)
        _reproduce(base, {**env, "NPY_DISABLE_CPU_FEATURES": baseline_features()}, args.trials)
        problems, summary = compare(full, base)
    for line in problems[:40]:
        print(line)
    verdict = "differ" if problems else "agree"
    print(f"reproduce --quick under the full CPU feature set and numpy's baseline ({baseline_features()} off): "
          f"{summary}; they {verdict}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
