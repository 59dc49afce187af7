"""`soadwa bench --scale`: the scale targets of issue 9, each printed with its measured value, its
reference (timed in the same run) and pass / fail. Never a timed test.

Every case runs in a fresh subprocess (``python -m soadwa_cli.bench_scale CASE``) so that its peak
memory is its own (``resource.getrusage(RUSAGE_SELF).ru_maxrss`` of that process at its end: the
whole process, the interpreter and numpy / scipy / numba included) and so that a case that
overruns its time limit is stopped without stopping the others. Times are CPU time of the timing
thread (``time.thread_time``, also for pyastar2d, which runs in the calling thread), which is
steadier than wall time on a shared machine; medians over seeded maps. The kernels a case uses are
loaded (compiled, or read from numba's cache) before anything is timed: in the improved A* cases
by one plan of the profile on a small map.

Maps (seeded, 20 % occupied, reachable; start and goal in opposite corners):

* A* cases: ``random_map(n, n, n*n // 5, (0, 0), (n-1, n-1))`` at 1 m cells, seeds 0, 1, 2.
* ``episode_512``: the same rule at 512 x 512, 1 m cells, robot radius 0.25 m.
* ``episode_2000``: 2000 x 2000 cells of 0.05 m (100 m x 100 m): a 100 x 100 random map of 1 m
  blocks by the same rule, each block 20 x 20 cells, so the 0.25 m robot has 1 m passages;
  start and goal at the centres of the corner blocks.
* In both episodes 1 % of the obstacle cells (blocks) are missing from the known map (unknown
  obstacles, revealed by the 5 m sensor) and 8 pedestrians patrol 8 m segments across the
  start-goal diagonal at 0.5 m/s, so that every part of the loop (sensing, field lowering,
  pedestrians) runs. SOA-DWA with the default robot limits, DWA window and weights.
"""

from __future__ import annotations

import json
import math
import os
import resource
import signal
import subprocess
import sys
import time

import numpy as np

TIMEOUT_S = {"astar_1000": 300, "improved": 450, "plan": 300, "episode": 900}
MEMORY_LIMIT_GB = 8  # address-space limit of each case's process: a runaway case fails, not the machine
# an improved A* plan slower than this is reported as timed out (SOADWA_BENCH_PLAN_LIMIT_S overrides)
GLOBAL_PLAN_LIMIT_S = float(os.environ.get("SOADWA_BENCH_PLAN_LIMIT_S", 120))
ASTAR_RATIO_MAX = 5.0
ASTAR_COST_RATIO_MAX = 6.0  # A* through the inflation cost (weight 2, the soadwa profile) vs plain pyastar2d
COST_ROBOT_RADIUS_M = 0.25  # the episodes' robot (1 m cells: inscribed 0.25 m, inflation 0.7 m)
IMPROVED_RATIO_MAX = 3.0
MEMORY_MAX_MB = 1024.0
DWA_STEP_MAX_MS = 0.5
GLOBAL_PLAN_MAX_S = 2.0
PROFILES = {"article": ("turning_reconnect", "bspline"), "soadwa": ("shortest", "curvature")}


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _cpu(fn):
    t0 = time.thread_time()
    out = fn()
    return time.thread_time() - t0, out


class _Alarm(Exception):
    pass


def _with_limit(seconds: float, fn):
    """fn() or raise _Alarm after `seconds` (SIGALRM; only in the subprocess's main thread)."""
    def ring(signum, frame):
        raise _Alarm()

    old = signal.signal(signal.SIGALRM, ring)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        return fn()
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def _random_grid(n: int, seed: int, resolution: float = 1.0, clearance: float = 0.0):
    from soadwa_cli.grids.random_maps import random_map

    return random_map(n, n, n * n // 5, (0, 0), (n - 1, n - 1), np.random.default_rng(seed),
                      clearance=clearance, resolution=resolution, name=f"random_{n}")


def _warm_kernels() -> str:
    """Load the compiled kernels before timing (their first call compiles or loads the cache)."""
    from soadwa_cli import accel

    if not accel.numba_available():
        return "python"
    from soadwa_cli.global_planning.astar_kernel import astar_grid
    from soadwa_cli.sim.geodesic_kernel import grid_dijkstra

    none, scales = np.zeros(0, np.uint8), np.zeros(0)
    astar_grid(np.zeros(4, bool), np.full(16, 2 ** 31 - 1, np.int32), 2, 2, 0, 3, False, False, none, scales, 0)
    astar_grid(np.zeros(4, bool), np.full(16, np.inf), 2, 2, 0, 3, True, False, none, scales, 0)
    grid_dijkstra(np.ones(4, bool), 2, 2, 0)
    return "numba"


def _warm_planning(pruning: str, smoothing: str) -> None:
    """Load every kernel before timing (the plain A* is timed warm too); `pruning` and `smoothing`
    name the profile timed, whose kernels are among them."""
    from soadwa_cli import warmup

    warmup.load_kernels()


# ----------------------------------------------------------------------------- cases (subprocess side)

# the A* rows of case_astar_1000: key, label, heuristic, weighted (the inflation cost, weight 2)
ASTAR_ROWS = (("euclidean", "article's A* (euclidean)", "euclidean", False),
              ("manhattan", "soadwa's A* (manhattan)", "manhattan", False),
              ("cost", "soadwa's A* with the inflation cost (weight 2)", "manhattan", True))


def case_astar_1000(maps: int = 3, reference: bool = True) -> dict:
    """4-connected A* at 1000 x 1000 against pyastar2d (its default heuristic: L1, the Manhattan
    distance, on a 4-connected grid) on the same maps, one row per ASTAR_ROWS entry: the article's
    A* (Euclidean heuristic), soadwa's (Manhattan), and soadwa's through nav2's inflation cost (the
    soadwa profile's weight 2.0, inflation radius 0.7 m, scaling 3.0, inscribed radius
    COST_ROBOT_RADIUS_M; the cost grid is computed before the timing), each against the same
    timings of pyastar2d; the cost row also against pyastar2d through the same cost (its weights
    array = soadwa's step scale 1 + 2 c / 252 per cell, blocked cells infinite: the same weighted
    problem, the like-for-like reference). Each time is the best of three; each row keeps its
    expansion counts."""
    from soadwa_cli import accel
    from soadwa_cli.experiments.spec import GlobalPlannerConfig
    from soadwa_cli.global_planning.astar import astar, astar_python
    from soadwa_cli.grids.inflation import inflation_costs

    backend = _warm_kernels() if accel.use_compiled(1000 * 1000) else "python"
    try:
        import pyastar2d
    except ImportError:
        pyastar2d = None
    gp = GlobalPlannerConfig()
    times = {key: [] for key, *_ in ASTAR_ROWS}
    expanded = {key: [] for key, *_ in ASTAR_ROWS}
    theirs, theirs_weighted, python_ms, checks = [], [], {}, []
    for seed in range(maps):
        grid = _random_grid(1000, seed)
        costs = inflation_costs(grid, COST_ROBOT_RADIUS_M, gp.inflation_radius_m, gp.cost_scaling_factor)
        results = {}
        for key, _label, heuristic, weighted in ASTAR_ROWS:
            kw = dict(costs=costs, cost_weight=2.0) if weighted else {}
            t = math.inf
            for _ in range(3):  # best of three, as for pyastar2d
                tc, res = _cpu(lambda: astar(grid, (0, 0), (999, 999), 4, heuristic=heuristic, **kw))
                t = min(t, tc)
            times[key].append(t)
            expanded[key].append(res.expanded)
            results[key] = res
        checks.append(results["euclidean"].cost == results["manhattan"].cost)  # both optimal
        if pyastar2d is not None:
            weights = np.where(grid.occupancy, np.inf, 1.0).astype(np.float32)  # [y, x]: corners alike
            best = math.inf
            for _ in range(3):
                tp, path = _cpu(lambda: pyastar2d.astar_path(weights, (0, 0), (999, 999)))
                best = min(best, tp)
            theirs.append(best)
            checks.append(len(path) == len(results["euclidean"].cells))  # all optimal: the same number of cells
            scale = (1.0 + (2.0 * costs.astype(np.float64)) / 252.0).astype(np.float32)  # astar.step_scales
            weighted = np.where(grid.occupancy, np.inf, scale).astype(np.float32)
            best = math.inf
            for _ in range(3):
                tp, _path = _cpu(lambda: pyastar2d.astar_path(weighted, (0, 0), (999, 999)))
                best = min(best, tp)
            theirs_weighted.append(best)
        if reference and seed == 0:
            for key, heuristic in (("euclidean", "euclidean"), ("manhattan", "manhattan")):
                t_ref, ref = _cpu(lambda: astar_python(grid, (0, 0), (999, 999), 4, heuristic=heuristic))
                python_ms[key] = round(t_ref * 1e3, 1)
                checks.append(ref.cells == results[key].cells and ref.expanded == results[key].expanded)
    out = {"backend": backend, "same_answers": all(checks), "maps": maps,
           "reference_python_ms": python_ms.get("euclidean"), "reference_python_manhattan_ms": python_ms.get("manhattan"),
           "pyastar2d_ms": [round(t * 1e3, 2) for t in theirs],
           "pyastar2d_median_ms": round(float(np.median(theirs)) * 1e3, 2) if theirs else None,
           "pyastar2d_weighted_ms": [round(t * 1e3, 2) for t in theirs_weighted],
           "pyastar2d_weighted_median_ms": (round(float(np.median(theirs_weighted)) * 1e3, 2) if theirs_weighted
                                            else None), "rows": {}}
    for key, label, heuristic, weighted in ASTAR_ROWS:
        row = {"label": label, "heuristic": heuristic, "cost_weight": 2.0 if weighted else 0.0,
               "ms": [round(t * 1e3, 2) for t in times[key]], "median_ms": round(float(np.median(times[key])) * 1e3, 2),
               "expanded": expanded[key], "median_expanded": int(np.median(expanded[key])),
               "ratio": (round(float(np.median(np.array(times[key]) / np.array(theirs))), 2) if theirs else None)}
        if weighted and theirs_weighted:  # the same weighted problem: the row's like-for-like ratio
            row["ratio_vs_plain"] = row["ratio"]
            row["ratio"] = round(float(np.median(np.array(times[key]) / np.array(theirs_weighted))), 2)
        out["rows"][key] = row
    return out


def _profile_planning(profile: str) -> dict:
    """plan_global's keyword arguments for every global_planner setting of `profile` (the pruning,
    the smoothing, and soadwa's cost weight, plan margin and heuristic): the profile as it runs."""
    from soadwa_cli.experiments.profiles import profile_defaults
    from soadwa_cli.experiments.spec import GlobalPlannerConfig

    gp = GlobalPlannerConfig(**profile_defaults(profile, "global_planner"))
    return {"pruning": gp.pruning, "smoothing": gp.smoothing, "cost_weight": gp.cost_weight,
            "inflation_radius": gp.inflation_radius_m, "cost_scaling_factor": gp.cost_scaling_factor,
            "plan_margin": gp.plan_margin_m, "heuristic": gp.heuristic}


def case_improved(n: int, profile: str, maps: int = 3) -> dict:
    """Improved A* with every global_planner setting of one profile against the article's plain A*
    (Euclidean heuristic, no cost) on the same maps, n x n."""
    from soadwa_cli import accel
    from soadwa_cli.global_planning import plan_global
    from soadwa_cli.global_planning.astar import astar

    from soadwa_cli.grids.grid import GridMap

    pruning, smoothing = PROFILES[profile]
    settings = _profile_planning(profile)
    try:  # is this profile there at all? (a tiny map answers at once)
        plan_global(GridMap(np.zeros((6, 6), bool)), (0, 0), (5, 5), "improved_astar", **settings)
    except NotImplementedError as exc:
        return {"available": False, "note": f"not available: {exc}"}
    backend = _warm_kernels() if accel.use_compiled(n * n) else "python"
    _warm_planning(pruning, smoothing)
    plain, improved, ratios, statuses = [], [], [], []
    for seed in range(maps):
        grid = _random_grid(n, seed)
        if seed == 0:  # one untimed run of each: the first call in a process is slower (map 0's ratio was low)
            astar(grid, (0, 0), (n - 1, n - 1), 4)
            plan_global(grid, (0, 0), (n - 1, n - 1), "improved_astar", **settings)
        t_plain, _ = _cpu(lambda: astar(grid, (0, 0), (n - 1, n - 1), 4))
        try:
            plan = _with_limit(GLOBAL_PLAN_LIMIT_S, lambda: plan_global(
                grid, (0, 0), (n - 1, n - 1), "improved_astar", **settings))
        except NotImplementedError as exc:
            return {"available": False, "note": f"not available: {exc}"}
        except _Alarm:
            return {"available": True, "timed_out": True, "note": f"over {GLOBAL_PLAN_LIMIT_S} s on map seed {seed}",
                    "plain_ms": [round(t * 1e3, 2) for t in plain + [t_plain]]}
        plain.append(t_plain)
        improved.append(plan.time_s)
        ratios.append(plan.time_s / t_plain)
        statuses.append(plan.status)
    return {"available": True, "timed_out": False, "astar_backend": backend, "statuses": statuses,
            "plain_ms": [round(t * 1e3, 2) for t in plain], "improved_ms": [round(t * 1e3, 2) for t in improved],
            "plain_median_ms": round(float(np.median(plain)) * 1e3, 2),
            "improved_median_ms": round(float(np.median(improved)) * 1e3, 2),
            "ratio": round(float(np.median(ratios)), 2)}


def episode_world(size: int, seed: int = 0):
    """The world, start and goal of an episode case (see the module docstring)."""
    from soadwa_cli.grids.grid import GridMap
    from soadwa_cli.sim.world import Pedestrian, World

    rng = np.random.default_rng(seed)
    if size == 512:
        known_full = _random_grid(512, seed, 1.0, clearance=0.25)
        block, resolution = 1, 1.0
    elif size == 2000:
        known_full = _random_grid(100, seed, 1.0, clearance=0.25)
        block, resolution = 20, 0.05
    else:
        raise ValueError(f"no episode case of size {size}")
    blocks = known_full.occupancy
    ys, xs = np.nonzero(blocks)
    hidden = rng.choice(len(xs), size=max(1, len(xs) // 100), replace=False)
    unknown_blocks = np.zeros_like(blocks)
    unknown_blocks[ys[hidden], xs[hidden]] = True
    known_blocks = blocks & ~unknown_blocks
    ones = np.ones((block, block), bool)
    known = GridMap(np.kron(known_blocks, ones), resolution, name=f"episode_{size}")
    unknown = np.kron(unknown_blocks, ones)
    start_cell = (block // 2, block // 2)
    goal_cell = (known.width - 1 - block // 2, known.height - 1 - block // 2)
    start_xy = np.array(known.cell_to_world(start_cell))
    goal_xy = np.array(known.cell_to_world(goal_cell))
    diag = (goal_xy - start_xy) / np.linalg.norm(goal_xy - start_xy)
    across = np.array([-diag[1], diag[0]])
    peds = []
    for k in range(8):
        mid = start_xy + (goal_xy - start_xy) * (k + 1) / 9
        peds.append(Pedestrian(tuple(mid - 4 * across), tuple(mid + 4 * across), 0.5, 0.3, "patrol",
                               float(rng.uniform(0, 16))))
    return World(known, unknown, tuple(peds)), start_cell, goal_cell, start_xy, goal_xy


class _TimedPlanner:
    """A DWAPlanner whose plan() calls are timed one by one (CPU and wall)."""

    def __init__(self, planner):
        self._planner = planner
        self.robot = planner.robot
        self.config = planner.config
        self.cpu: list[float] = []
        self.wall: list[float] = []

    def plan(self, *args):
        w0, c0 = time.perf_counter(), time.thread_time()
        out = self._planner.plan(*args)
        self.cpu.append(time.thread_time() - c0)
        self.wall.append(time.perf_counter() - w0)
        return out


def _episode_settings():
    from soadwa_cli.local_planning.dwa import DWAConfig
    from soadwa_cli.robot import RobotConfig

    return RobotConfig(radius_m=0.25), DWAConfig()


def case_plan(size: int, keys_path: str | None = None) -> dict:
    """The improved A* plan (article profile) of an episode case's map, in its own process: its
    time and peak memory; its key points are written to `keys_path` (.npy) for the episode."""
    from soadwa_cli.global_planning import plan_global

    _warm_kernels()
    rss_start = _peak_mb()
    world, start_cell, goal_cell, _, _ = episode_world(size)
    robot, dwa = _episode_settings()
    out = {"rss_before_mb": round(rss_start, 1)}
    plain = plan_global(world.known, start_cell, goal_cell, "astar", 4, robot.radius_m, prefer_straight=True)
    out["astar_plan_s"] = round(plain.time_s, 3)  # the same pipeline stopped after A*: the reference
    try:
        plan = _with_limit(GLOBAL_PLAN_LIMIT_S, lambda: plan_global(
            world.known, start_cell, goal_cell, "improved_astar", 4, robot.radius_m, dwa.safety_margin_m,
            prefer_straight=True, pruning="turning_reconnect", smoothing="bspline"))
    except _Alarm:
        out.update(global_plan_s=None, status=f"timed out (over {GLOBAL_PLAN_LIMIT_S} s)")
    except MemoryError:
        out.update(global_plan_s=None, status=f"out of memory (over {MEMORY_LIMIT_GB} GB of address space)")
    else:
        out.update(global_plan_s=round(plan.time_s, 3), status=plan.status, key_points=len(plan.key_points))
        if plan.found and keys_path:
            np.save(keys_path, plan.key_points)
    out["peak_rss_mb"] = round(_peak_mb(), 1)
    return out


def case_episode(size: int, keys_path: str | None = None) -> dict:
    """One SOA-DWA episode on a large map, guided by the key points in `keys_path` (from
    case_plan) or, without them, by the A* turning nodes: peak memory and the DWA step."""
    from soadwa_cli.experiments.registry import get_algorithm
    from soadwa_cli.experiments.runner import turning_nodes
    from soadwa_cli.global_planning import plan_global
    from soadwa_cli.local_planning.dwa import DWAPlanner
    from soadwa_cli.local_planning.guidance import WaypointGuidance
    from soadwa_cli.robot import RobotState
    from soadwa_cli.sim.episode import SimulationConfig, WorldFields, geodesic_to_goal, run_episode

    rss_imports = _peak_mb()
    backend = _warm_kernels()
    rss_start = _peak_mb()
    world, start_cell, goal_cell, start_xy, goal_xy = episode_world(size)
    robot, dwa = _episode_settings()
    distance = float(np.hypot(*(goal_xy - start_xy)))
    sim = SimulationConfig(max_time_s=math.ceil(3 * distance / robot.max_speed + 60))
    out = {"map": f"{world.known.width} x {world.known.height} at {world.known.resolution:g} m",
           "backend": backend, "rss_after_imports_mb": round(rss_imports, 1),
           "rss_after_kernels_mb": round(rss_start, 1), "straight_line_m": round(distance, 1)}
    if keys_path and os.path.exists(keys_path):
        waypoints = np.load(keys_path)
        out["guidance"] = "improved A* key points"
    else:
        astar_plan = plan_global(world.known, start_cell, goal_cell, "astar", 4, robot.radius_m, prefer_straight=True)
        out["astar_plan_s"] = round(astar_plan.time_s, 3)
        if not astar_plan.found:
            out.update(outcome=f"no global path ({astar_plan.status})", peak_rss_mb=round(_peak_mb(), 1))
            return out
        waypoints = turning_nodes(astar_plan.path)
        out["guidance"] = "A* turning nodes (no improved A* plan)"
    t_fields, fields = _cpu(lambda: WorldFields.build(world, sim))
    t_geo, geodesic = _cpu(lambda: geodesic_to_goal(world.known, goal_cell))
    planner = _TimedPlanner(DWAPlanner(robot, dwa, get_algorithm("soa_dwa").terms))
    guidance = WaypointGuidance(waypoints, sim.switch_radius_m)
    start = RobotState(float(start_xy[0]), float(start_xy[1]),
                       float(np.arctan2(goal_xy[1] - start_xy[1], goal_xy[0] - start_xy[0])))
    w0 = time.perf_counter()
    t_episode, ep = _cpu(lambda: run_episode(world, start, goal_xy, guidance, planner, sim, geodesic, fields))
    wall = time.perf_counter() - w0
    out.update({
        "fields_build_s": round(t_fields, 3), "geodesic_s": round(t_geo, 3),
        "outcome": ep.outcome.value, "reason": ep.reason, "steps": ep.steps,
        "travel_time_s": round(ep.travel_time_s, 1), "episode_cpu_s": round(t_episode, 2),
        "episode_wall_s": round(wall, 2),
        "dwa_step_median_ms": round(float(np.median(planner.cpu)) * 1e3, 4),
        "dwa_step_wall_median_ms": round(float(np.median(planner.wall)) * 1e3, 4),
        "loop_step_mean_ms": round(t_episode / max(ep.steps, 1) * 1e3, 4),
        "field_tiles_built": fields.known.tiles_built,
        "peak_rss_mb": round(_peak_mb(), 1),
    })
    return out


CASES = {
    "astar_1000": lambda: case_astar_1000(),
    "improved_300_article": lambda: case_improved(300, "article"),
    "improved_300_soadwa": lambda: case_improved(300, "soadwa"),
    "improved_1000_article": lambda: case_improved(1000, "article"),
    "improved_1000_soadwa": lambda: case_improved(1000, "soadwa"),
    "plan_512": lambda keys=None: case_plan(512, keys),
    "episode_512": lambda keys=None: case_episode(512, keys),
    "plan_2000": lambda keys=None: case_plan(2000, keys),
    "episode_2000": lambda keys=None: case_episode(2000, keys),
}


# ----------------------------------------------------------------------------- the driver

def _timeout_for(case: str) -> float:
    for prefix, seconds in TIMEOUT_S.items():
        if case.startswith(prefix):
            return seconds
    return 600


def run_case(case: str, *args: str) -> dict:
    """Run one case in a fresh interpreter; its JSON result, or an error / timeout note."""
    try:
        proc = subprocess.run([sys.executable, "-m", "soadwa_cli.bench_scale", case, *args], capture_output=True,
                              text=True, timeout=_timeout_for(case))
    except subprocess.TimeoutExpired:
        return {"error": f"timed out after {_timeout_for(case)} s"}
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["no output"]
        return {"error": f"exit status {proc.returncode}: {tail[0]}"}
    return json.loads(proc.stdout.strip().splitlines()[-1])


ALL_CASES = ["astar_1000", "improved_300_article", "improved_300_soadwa", "improved_1000_article",
             "improved_1000_soadwa", "episode_512", "episode_2000"]


def run_scale_bench(cases: list[str] | None = None, article: bool = True, progress=None) -> dict:
    """Every case (each in its own process) and the targets they are judged by. An episode case
    runs its global plan first, in a process of its own (``plan_<size>``)."""
    import tempfile

    from soadwa_cli import accel

    results = {"numba": accel.numba_available(), "install_hint": None if accel.numba_available() else accel.INSTALL_HINT}
    with tempfile.TemporaryDirectory(prefix="soadwa_bench_") as tmp:
        for case in cases or ALL_CASES:
            if progress:
                progress(case)
            if case.startswith("episode_"):
                size = case.split("_")[1]
                keys = os.path.join(tmp, f"keys_{size}.npy")
                results[f"plan_{size}"] = run_case(f"plan_{size}", keys)
                results[case] = run_case(case, keys)
            else:
                results[case] = run_case(case)
    if article:
        if progress:
            progress("article_30x30")
        from soadwa_cli.bench import run_bench

        results["article_30x30"] = run_bench()
    results["targets"] = targets(results)
    return results


def _verdict(ok) -> str:
    return "n/a" if ok is None else ("pass" if ok else "FAIL")


def _astar_rows(a: dict) -> list[dict]:
    """The rows of case_astar_1000: each A* against the same pyastar2d timings, its expansions
    beside its time. The article's A* has no limit: its Euclidean heuristic expands about 14 times
    the cells of the Manhattan heuristic that pyastar2d uses on a 4-connected grid (the row names
    both counts); soadwa's A* is held to ASTAR_RATIO_MAX, through the cost to ASTAR_COST_RATIO_MAX."""
    limits = {"euclidean": None, "manhattan": ASTAR_RATIO_MAX, "cost": ASTAR_COST_RATIO_MAX}
    if "error" in a:
        return [{"target": "A* 1000 x 1000 vs pyastar2d", "measured": a["error"], "reference": "",
                 "limit": f"<= {ASTAR_RATIO_MAX:g}x", "verdict": "FAIL"}]
    ref = (f"pyastar2d {a['pyastar2d_median_ms']:.1f} ms (L1 heuristic)" if a.get("pyastar2d_median_ms") is not None
           else "pyastar2d not installed")
    rows = a["rows"]
    out = []
    for key, limit in limits.items():
        row = rows[key]
        ratio = row["ratio"]
        python = {"euclidean": a.get("reference_python_ms"), "manhattan": a.get("reference_python_manhattan_ms")}.get(key)
        reference = ref + (f"; pure-Python reference {python:.0f} ms" if python else "")
        if key == "cost" and a.get("pyastar2d_weighted_median_ms") is not None:
            reference = (f"pyastar2d through the same cost {a['pyastar2d_weighted_median_ms']:.1f} ms (its weights: "
                         f"1 + 2 c / 252); {row.get('ratio_vs_plain', 0):.1f}x plain pyastar2d")
        if limit is None:
            m = rows["manhattan"]["median_expanded"]
            limit_text = (f"none ({ASTAR_RATIO_MAX:g}x is out of its reach): the Euclidean heuristic expands "
                          f"{row['median_expanded']:,} cells, {row['median_expanded'] / max(m, 1):.0f}x the "
                          f"{m:,} of the Manhattan one (pyastar2d's)")
            verdict = "n/a"
        else:
            limit_text = f"<= {limit:g}x"
            verdict = _verdict(None if ratio is None else ratio <= limit)
        out.append({"target": f"{row['label']} 1000 x 1000 vs pyastar2d",
                    "measured": f"{row['median_ms']:.1f} ms ({a['backend']})" + (f", {ratio:.2f}x" if ratio is not None
                                                                               else "")
                                + f", {row['median_expanded']:,} cells expanded",
                    "reference": reference, "limit": limit_text, "verdict": verdict})
    if not a.get("same_answers", True):
        out.append({"target": "A* 1000 x 1000: the same path costs (all heuristics, pyastar2d, the references)",
                    "measured": "differ", "reference": "", "limit": "equal", "verdict": "FAIL"})
    return out


def targets(r: dict) -> list[dict]:
    """One row per target: name, measured, reference, limit, verdict."""
    rows = []
    a = r.get("astar_1000")
    if a is not None:
        rows.extend(_astar_rows(a))
    for n in (300, 1000):
        for profile, (pruning, smoothing) in PROFILES.items():
            key = f"improved_{n}_{profile}"
            c = r.get(key)
            if c is None:
                continue
            name = f"improved A* {n} x {n} ({pruning} + {smoothing}) vs plain A*"
            limit = f"<= {IMPROVED_RATIO_MAX:g}x"
            if "error" in c:
                rows.append({"target": name, "measured": c["error"], "reference": "", "limit": limit, "verdict": "FAIL"})
            elif not c.get("available", True):
                rows.append({"target": name, "measured": c["note"], "reference": "", "limit": limit, "verdict": "n/a"})
            elif c.get("timed_out"):
                rows.append({"target": name, "measured": c["note"],
                             "reference": f"plain A* {float(np.median(c['plain_ms'])):.1f} ms", "limit": limit,
                             "verdict": "FAIL"})
            else:
                rows.append({"target": name, "measured": f"{c['improved_median_ms']:.1f} ms, {c['ratio']:.2f}x",
                             "reference": f"plain A* {c['plain_median_ms']:.1f} ms ({c['astar_backend']})",
                             "limit": limit, "verdict": _verdict(c["ratio"] <= IMPROVED_RATIO_MAX)})
    for size in (512, 2000):
        e, p = r.get(f"episode_{size}"), r.get(f"plan_{size}") or {}
        if e is None:
            continue
        label = f"SOA-DWA episode {size} x {size}"
        if "error" in e:
            rows.append({"target": label, "measured": e["error"], "reference": "", "limit": "", "verdict": "FAIL"})
            continue
        peak = max(e["peak_rss_mb"], p.get("peak_rss_mb", 0.0))
        rows.append({"target": f"{label}: peak memory (max RSS)",
                     "measured": f"{peak:.0f} MB (plan {p.get('peak_rss_mb', float('nan')):.0f}, "
                                 f"drive {e['peak_rss_mb']:.0f})",
                     "reference": f"{e['rss_after_kernels_mb']:.0f} MB after imports and kernels",
                     "limit": f"< {MEMORY_MAX_MB:g} MB", "verdict": _verdict(peak < MEMORY_MAX_MB)})
        if "dwa_step_median_ms" in e:
            rows.append({"target": f"{label}: median DWA step", "measured": f"{e['dwa_step_median_ms']:.3f} ms",
                         "reference": f"{e['steps']} steps, {e['outcome']}, {e['guidance']}; whole loop "
                                      f"{e['loop_step_mean_ms']:.3f} ms a step",
                         "limit": f"< {DWA_STEP_MAX_MS:g} ms",
                         "verdict": _verdict(e["dwa_step_median_ms"] < DWA_STEP_MAX_MS)})
        plan_s = p.get("global_plan_s")
        rows.append({"target": f"{label}: global plan (improved A*, turning_reconnect + bspline)",
                     "measured": f"{plan_s:.2f} s" if plan_s is not None else p.get("status", p.get("error", "?")),
                     "reference": f"plain A* {p['astar_plan_s']:.2f} s" if "astar_plan_s" in p else "",
                     "limit": f"< {GLOBAL_PLAN_MAX_S:g} s",
                     "verdict": _verdict(plan_s is not None and plan_s < GLOBAL_PLAN_MAX_S)})
    b = r.get("article_30x30")
    if b is not None:
        rows.append({"target": "30 x 30: DWA step, 5 x 80 window, 31 states", "measured": f"{b['dwa_step_5x80_ms']:.3f} ms",
                     "reference": "README: 0.25 ms", "limit": "0.3 ms", "verdict": _verdict(b["dwa_step_5x80_ms"] <= 0.3)})
        rows.append({"target": "30 x 30: DWA step, default window", "measured": f"{b['dwa_step_default_ms']:.3f} ms",
                     "reference": "README: 0.18 ms", "limit": "", "verdict": "n/a"})
        rows.append({"target": "30 x 30: SOA-DWA episode, scenario2 with pedestrians", "measured": f"{b['episode_s']:.3f} s",
                     "reference": "README: 0.22 s", "limit": "0.3 s", "verdict": _verdict(b["episode_s"] <= 0.3)})
    return rows


def main() -> None:
    limit = MEMORY_LIMIT_GB << 30
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    case = sys.argv[1]
    print(json.dumps(CASES[case](*sys.argv[2:])))


if __name__ == "__main__":
    main()
