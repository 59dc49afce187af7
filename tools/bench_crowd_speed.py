"""Time the social force pedestrians, numpy reference against the kernels, and the crowd experiment
before and after they were compiled (issue 15, "fast by design").

Run: ``PYTHONPATH=. python tools/bench_crowd_speed.py [--before REV] [--full] [--no-runs]``. In one run:

1. Per step of the social force model (``SocialForceCrowd.advance``: the step and the waypoint
   logic) on the walkers of trial 0 of ``s2_sf_seen_16`` (configs/crowd_density.yaml, 16 walkers
   seeing the robot, which stands at the start): the reference and the compiled step alternately,
   5 blocks of 1000 steps each from the same state, the fastest block of each (thread CPU), and
   the ratio; the two tracks are checked to be the same bits.
2. The wall time of ``soadwa run`` of a 10-scenario subset of crowd_density with ``--workers 2``,
   with the source tree of commit REV (default: the merge base with main, before this work) and
   with this tree, each after warming its kernels up untimed. The subset, by a criterion fixed
   before any timing: scenario 4 j + (j mod 4) for j = 0..9, i.e. each of the five variants of
   each map once, at the densities 2, 4, 8, 16 in rotation (so it holds every model and every
   density, in the proportions of the whole up to one scenario); and whether the two runs'
   trials.csv agree in every column but the CPU times (they must: the kernels give the same
   floats). ``--full``: the whole config too, with this tree only (a full run of the before tree
   took 4 min 6 s, too long to repeat here).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]


def per_step(blocks: int = 5, steps: int = 1000) -> tuple[float, float]:
    """Seconds per step (reference, compiled), fastest block of each."""
    from soadwa_cli import warmup
    from soadwa_cli.experiments.config import load_config
    from soadwa_cli.experiments.runner import trial_seed_sequence
    from soadwa_cli.sim.crowds import SocialForceCrowd
    from soadwa_cli.sim.scenario import build_episode_setup, global_plan, scenario_map

    warmup.load_kernels()
    cfg = load_config(_bundled("crowd_density"))
    index = [s.name for s in cfg.scenarios].index("s2_sf_seen_16")
    sc = cfg.scenarios[index]
    rng = np.random.default_rng(trial_seed_sequence(cfg.base_seed, len(cfg.scenarios) + len(cfg.skipped_scenarios),
                                                    cfg.written_index(index), cfg.trials, 0))
    grid = scenario_map(cfg, sc, rng)
    setup = build_episode_setup(cfg, sc, grid, rng, lambda m: global_plan(cfg, sc, grid, m, cfg.global_planner))
    world, robot = setup.world, np.array([setup.start.x, setup.start.y])
    dt = cfg.dwa.dt
    best = {False: np.inf, True: np.inf}
    tracks = {}
    for _ in range(blocks):
        for compiled in (False, True):
            model = SocialForceCrowd(world, dt, world.crowd_spec.params, world.crowd_spec.sees_robot)
            model.compiled = compiled and model.compiled
            assert model.compiled == compiled, "numba missing or SOADWA_REFERENCE set"
            track = np.empty((steps, len(model), 2))
            t0 = time.thread_time()
            for k in range(1, steps + 1):
                track[k - 1] = model.advance(k, robot, np.zeros(2), cfg.robot.radius_m)[0]
            best[compiled] = min(best[compiled], (time.thread_time() - t0) / steps)
            tracks[compiled] = track
    same = np.array_equal(tracks[False].view(np.int64), tracks[True].view(np.int64))
    print(f"social force step, 16 walkers, robot seen: reference {best[False] * 1e3:.3f} ms, "
          f"compiled {best[True] * 1e3:.3f} ms, ratio {best[False] / best[True]:.1f}; same bits: {same}")
    return best[False], best[True]


def _bundled(name: str) -> Path:
    return ROOT / "configs" / f"{name}.yaml"


def subset_config(folder: Path) -> Path:
    """The 10-scenario subset of crowd_density (module docstring) as a config file in `folder`."""
    data = yaml.safe_load(_bundled("crowd_density").read_text())
    scenarios = data["scenarios"]
    assert len(scenarios) == 40
    data["scenarios"] = [scenarios[4 * j + j % 4] for j in range(10)]
    data["name"] = "crowd_density_subset"
    path = folder / "crowd_density_subset.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _timed_run(tree: Path, config: Path, out: Path) -> float:
    env = dict(os.environ, PYTHONPATH=str(tree))
    env.pop("SOADWA_REFERENCE", None)
    # cwd = the tree: `python -m` puts the working folder first on sys.path
    probe = "from soadwa_cli import warmup; import soadwa_cli; warmup.warm_up(workers=2); print(soadwa_cli.__file__)"
    where = subprocess.run([sys.executable, "-c", probe], env=env, cwd=tree, check=True, capture_output=True,
                           text=True).stdout.strip()  # compile / load the kernels untimed
    assert Path(where).resolve().is_relative_to(tree.resolve()), where
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "soadwa_cli", "run", str(config), "--workers", "2", "--out", str(out)],
                   env=env, cwd=tree, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _same_trials(a: Path, b: Path) -> bool:
    """Do the two runs' trials.csv agree in every column but the CPU times?"""
    import pandas as pd

    from soadwa_cli.experiments.runner import TIMING_COLUMNS

    ta, tb = (pd.read_csv(p / "trials.csv") for p in (a, b))
    keep = [c for c in ta.columns if c not in TIMING_COLUMNS]
    return list(ta.columns) == list(tb.columns) and ta[keep].equals(tb[keep])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", default=None, help="git revision of the 'before' tree (default: merge base with main)")
    ap.add_argument("--full", action="store_true", help="also time the whole crowd_density with this tree")
    ap.add_argument("--no-runs", action="store_true", help="only the per-step timing")
    args = ap.parse_args()
    per_step()
    if args.no_runs:
        return
    rev = args.before or subprocess.run(["git", "-C", str(ROOT), "merge-base", "HEAD", "main"], check=True,
                                        capture_output=True, text=True).stdout.strip()
    with tempfile.TemporaryDirectory(prefix="bench_crowd_") as tmp:
        tmp = Path(tmp)
        before = tmp / "before"
        before.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(before)], input=archive, check=True)
        config = subset_config(tmp)
        t_before = _timed_run(before, config, tmp / "out_before")
        t_after = _timed_run(ROOT, config, tmp / "out_after")
        print(f"soadwa run of the 10-scenario subset, --workers 2: before ({rev[:10]}) {t_before:.1f} s, "
              f"after {t_after:.1f} s, ratio {t_before / t_after:.2f}; "
              f"the same trials (all but the CPU-time columns): {_same_trials(tmp / 'out_before', tmp / 'out_after')}")
        if args.full:
            t_full = _timed_run(ROOT, _bundled("crowd_density"), tmp / "out_full")
            print(f"soadwa run crowd_density --workers 2, after: {t_full:.1f} s ({t_full / 60:.1f} min)")


if __name__ == "__main__":
    main()
