"""The soadwa profile's curves (pruning "shortest" + smoothing "curvature"), map by map, for a
before / after comparison of a change to that profile.

Run: ``PYTHONPATH=. python tools/soadwa_curve_quality.py OUT.json`` (and
``python tools/soadwa_curve_quality.py --compare BEFORE.json AFTER.json``).

The maps: the three maps of ``soadwa bench --scale``'s improved_300 cases (random 300 x 300,
seeds 0, 1, 2), 20 other maps of the same generator (seeds 100..119), all corner to corner with
plan_global's defaults; and the initial global plans of the soadwa rows (algorithms named
``*_plus`` with a global plan) of the article's table configs (table1, table3, table5, table6),
each scenario's trials on random maps, trial 0 on fixed maps (deterministic planners).

Per plan: status, curve length (sum of the sampled curve's segments), and an independent check
of the curve by the numpy references: the exact clearance of its segments
(``bspline.curve_clearance``) >= the robot radius and the largest discrete vertex curvature
(``metrics.vertex_turns``) <= 1 / r_min; and the pruning's key points (count) and plan time.

The comparison's criterion (fixed before the change it judges): every plan found before is found
after, every found curve after passes the check, and the curve length grows by at most 0.5 % in
the median over the plans found in both and at most 2 % on any one.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np


def _check(grid, curve, radius, r_min):
    from soadwa_cli.global_planning.bspline import curve_clearance
    from soadwa_cli.metrics import MetricThresholds, vertex_turns

    clear = float(curve_clearance(grid, curve, radius, reach=radius + 0.1 * grid.resolution).min())
    _, kappa = vertex_turns(curve, MetricThresholds(min_turning_radius_m=r_min))
    kmax = float(kappa.max()) if len(kappa) else 0.0
    return clear, kmax, bool(clear >= radius and kmax <= 1.0 / r_min)


def _row(name, grid, plan, radius, r_min):
    from soadwa_cli.metrics import path_length

    row = {"name": name, "status": plan.status, "time_ms": round(plan.time_s * 1e3, 2),
           "key_points": int(len(plan.key_points))}
    if plan.found:
        clear, kmax, ok = _check(grid, plan.path, radius, r_min)
        row.update(length=path_length(plan.path), clearance=clear, kappa_max=kmax, check_ok=ok)
    return row


def bench_rows():
    from soadwa_cli.bench_scale import _random_grid
    from soadwa_cli.global_planning import plan_global

    for seed in [0, 1, 2] + list(range(100, 120)):
        grid = _random_grid(300, seed)
        plan = plan_global(grid, (0, 0), (299, 299), "improved_astar", pruning="shortest", smoothing="curvature")
        yield _row(f"random300_seed{seed}", grid, plan, 0.3, 0.5)


def config_rows():
    from soadwa_cli.experiments.config import load_config
    from soadwa_cli.experiments.runner import trial_seed_sequence
    from soadwa_cli.experiments.settings import algorithm_settings
    from soadwa_cli.sim.scenario import global_plan, scenario_map

    for name in ("table1_random_astar", "table3_ablation_astar", "table5_soa_dwa", "table6_lab"):
        cfg = load_config(f"configs/{name}.yaml")
        for si, sc in enumerate(cfg.scenarios):
            specs = [cfg.algorithm(n) for n in cfg.scenario_algorithms(sc)]
            specs = [s for s in specs if s.name.endswith("_plus") and s.global_key in ("improved_astar",)]
            if not specs:
                continue
            trials = cfg.trials if sc.map.random is not None else 1
            for t in range(trials):
                seq = trial_seed_sequence(cfg.base_seed, len(cfg.scenarios) + len(cfg.skipped_scenarios),
                                          cfg.written_index(si), cfg.trials, t)
                grid = scenario_map(cfg, sc, np.random.default_rng(seq))
                seen = set()
                for spec in specs:
                    gp, _ = algorithm_settings(cfg, spec)
                    if gp in seen:
                        continue
                    seen.add(gp)
                    plan = global_plan(cfg, sc, grid, spec.global_key, gp)
                    yield _row(f"{name}/{sc.name}/t{t}/{spec.name}", grid, plan, cfg.robot.radius_m,
                               cfg.metrics.min_turning_radius_m)


def compare(before_path, after_path) -> bool:
    before = {r["name"]: r for r in json.load(open(before_path))}
    after = {r["name"]: r for r in json.load(open(after_path))}
    lost = [n for n, r in before.items() if r["status"] == "found" and after[n]["status"] != "found"]
    bad = [n for n, r in after.items() if r["status"] == "found" and not r["check_ok"]]
    both = [n for n in before if before[n]["status"] == "found" and after[n]["status"] == "found"]
    growth = np.array([after[n]["length"] / before[n]["length"] - 1 for n in both])
    changed = int(np.sum(growth != 0))
    big = [n for n in both if n.startswith("random300")]
    tb = np.array([before[n]["time_ms"] for n in big])
    ta = np.array([after[n]["time_ms"] for n in big])
    print(f"plans {len(before)}, found before {sum(r['status'] == 'found' for r in before.values())}, "
          f"after {sum(r['status'] == 'found' for r in after.values())}; lost: {lost or 'none'}")
    print(f"found curves failing the check after: {bad or 'none'}")
    print(f"length growth over {len(both)} plans ({changed} changed): median {np.median(growth) * 100:+.4f} %, "
          f"max {growth.max() * 100:+.4f} %, min {growth.min() * 100:+.4f} %")
    print(f"300 x 300 plan time (one run, noisy): median before {np.median(tb):.1f} ms, after {np.median(ta):.1f} ms")
    ok = not lost and not bad and np.median(growth) <= 0.005 and growth.max() <= 0.02
    print("criterion:", "MET" if ok else "NOT MET")
    return ok


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?")
    ap.add_argument("--compare", nargs=2, metavar=("BEFORE", "AFTER"))
    args = ap.parse_args()
    if args.compare:
        sys.exit(0 if compare(*args.compare) else 1)
    from soadwa_cli.warmup import load_kernels

    load_kernels()
    rows = []
    for row in list(bench_rows()) + list(config_rows()):
        rows.append(row)
        print(row, file=sys.stderr)
    with open(args.out, "w") as fh:
        json.dump(rows, fh, indent=0)


if __name__ == "__main__":
    main()
