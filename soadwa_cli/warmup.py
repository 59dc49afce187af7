"""Compile (or load from the on-disk cache) every kernel by running each on a small problem.

:func:`warm_up` runs the groups below, one process each, the first time an installation needs its
kernels (:func:`soadwa_cli.accel.compile_pending`), so that the trials of a run do not each compile
them; :func:`load_kernels` loads them into a process before it times anything. The CLI, the runner
and the test session call these; :mod:`soadwa_cli.accel` below the planners only names the kernel
modules. The problems
go through the same Python wrappers as real runs, so the kernels are compiled for exactly the
argument types real runs pass:

* ``closed_loop``: short episodes on a 12 x 12 map with an unknown obstacle and a pedestrian (the
  DWA step, sensing, the move checks): first one with the planner's field in tiles, which takes the
  per-step loop (its kernels called from Python, as on maps too large for one table), then two, with
  and without the curvature limit, in the whole-loop kernel (sim/loop_kernel.py), and one whose
  social-force crowd does not see the robot and is replayed (``loop_kernel.crowd_steps``);
* ``pruning``: the article's B-spline after the three prunings on a 145 x 145 map (over
  ``accel.PLANNING_MIN_CELLS``, where their kernels run);
* ``astar``: A* with both connectivities on a 330 x 330 map (over ``accel.COMPILED_MIN_CELLS``),
  the grid Dijkstra of the geodesic field, and nav2's inflation cost of that map (its table and the
  exact squared distance transform, grids/inflation_kernel.py), which soadwa's cost-aware A* plans on;
* ``curvature``: soadwa's curvature smoother, whose kernels run at every map size;
* ``crowds``: the social force pedestrians' step (sim/crowds_kernel.py) on a 12 x 12 map with a
  wall, seeing the robot and not, the nearest-obstacle kernel on its own, the random walkers'
  walk check, and the episode metrics' kernels (metrics_kernel.py);
* ``nav2``: nav2's planners beside SOA-DWA: NavFn, Theta*, and a step of each controller (RPP, DWB,
  MPPI), each module's own ``warm_up`` (the kernels of those that are installed).
"""

from __future__ import annotations

import numpy as np

from soadwa_cli import accel

# the groups, longest first (compile CPU on 2 cores, quiet: about 21, 15, 14, 8 and 6 s before the
# whole-loop kernel, which took closed_loop to about 50 s: it alone now sets the first compile's wall
# time, the other groups fit beside it in the second process): two processes take them in this order.
# closed_loop is not split: most of it is one numba function (loop_kernel.run_loop, 27-31 s of one
# core at a load of 1, the DWA step and ORCA compiled inside it), and the rest shares the DWA step's
# inner kernels with it, which one process compiles once (its per-step episode first: 40 s against
# 43 s); the other groups took 38 s in the second process beside it. nav2 (nav2's planners and
# controllers) goes second: the process that finishes closed_loop takes the groups after it
GROUPS = ("closed_loop", "nav2", "pruning", "astar", "curvature", "crowds")
PLANNING_GROUPS = ("astar", "pruning", "curvature")  # what a single global plan calls (soadwa plan)
# a kernel each group calls from Python: once it has machine code in a process, the group is loaded there
PROBES = {"closed_loop": ("soadwa_cli.local_planning.dwa_kernel", "dwa_step"),
          "pruning": ("soadwa_cli.global_planning.pruning_kernel", "prune_two_pass"),
          "astar": ("soadwa_cli.global_planning.astar_kernel", "astar_grid"),
          "curvature": ("soadwa_cli.global_planning.curvature_lm_kernel", "solve_window"),
          "crowds": ("soadwa_cli.sim.crowds_kernel", "social_force_finish"),
          "nav2": ("soadwa_cli.local_planning.rpp_kernel", "rpp_step")}
# the modules of nav2's planners whose warm_up the nav2 group runs
NAV2_MODULES = ("soadwa_cli.global_planning.navfn", "soadwa_cli.global_planning.theta_star",
                "soadwa_cli.local_planning.rpp", "soadwa_cli.local_planning.mppi")


def loaded(group: str) -> bool:
    """Has this process loaded (or compiled) the kernels of `group`?"""
    import sys

    module, name = PROBES[group]
    # another thread may be importing the module (a threaded executor's first trials): then it is
    # in sys.modules without its kernels yet, and not loaded here; warming up imports it again,
    # which waits for that import to finish
    kernel = getattr(sys.modules.get(module), name, None)
    return bool(getattr(kernel, "signatures", None))


def _open_map(n: int, wall: tuple[slice, slice]):
    from soadwa_cli.grids.grid import GridMap

    occ = np.zeros((n, n), dtype=bool)
    occ[wall] = True  # one wall to turn round
    return GridMap(occ, 1.0, name="warm-up")


def _astar() -> None:
    from soadwa_cli.global_planning import plan_global
    from soadwa_cli.grids import inflation_kernel
    from soadwa_cli.grids.inflation import inflation_costs
    from soadwa_cli.sim.geodesic_kernel import grid_dijkstra

    grid = _open_map(330, (slice(100, 230), slice(150, 160)))  # over accel.COMPILED_MIN_CELLS
    for connectivity in (4, 8):
        plan_global(grid, (5, 5), (320, 320), "astar", connectivity)
    grid_dijkstra(np.ascontiguousarray(~grid.occupancy).ravel(), grid.width, grid.height, 0)
    inflation_costs(grid, 0.22, 3.0, 3.0)  # the table's kernel (3 cells of 1 m)
    inflation_costs(grid, 0.22, 0.7, 3.0)  # the stamping kernel (a reach of 1 cell)
    inflation_kernel.squared_edt(np.ascontiguousarray(grid.occupancy), 3)  # a table larger than the map's calls


def _pruning() -> None:
    from soadwa_cli.global_planning import plan_global

    grid = _open_map(145, (slice(40, 100), slice(70, 75)))  # over accel.PLANNING_MIN_CELLS, under COMPILED_
    for pruning in ("turning_reconnect", "two_pass", "shortest"):
        plan_global(grid, (5, 72), (140, 72), "improved_astar", pruning=pruning, smoothing="bspline")


def _curvature() -> None:
    from soadwa_cli.global_planning import plan_global

    grid = _open_map(30, (slice(8, 22), slice(14, 16)))  # the smoother's kernels run at every size
    plan_global(grid, (2, 15), (27, 15), "improved_astar", pruning="shortest", smoothing="curvature")


def _closed_loop() -> None:
    from dataclasses import replace

    from soadwa_cli.grids.distance_field import DistanceField
    from soadwa_cli.grids.grid import GridMap
    from soadwa_cli.local_planning.dwa import DWAConfig, DWAPlanner
    from soadwa_cli.local_planning.guidance import WaypointGuidance
    from soadwa_cli.robot import RobotConfig, RobotState
    from soadwa_cli.sim.episode import SimulationConfig, WorldFields, run_episode
    from soadwa_cli.sim.world import Pedestrian, World

    occ = np.zeros((12, 12), dtype=bool)
    occ[4:8, 5] = True
    unknown = np.zeros_like(occ)
    unknown[2, 8] = True
    world = World(GridMap(occ, 1.0, name="warm-up"), unknown, (Pedestrian((9.0, 1.0), (9.0, 10.0), 0.5),))
    sim = SimulationConfig(max_time_s=8.0)
    robot = RobotConfig()
    terms = ("heading", "velocity", "clearance", "path_distance", "path_heading", "dynamic")
    tiled = WorldFields(DistanceField(world.truth, world.truth.occupancy, 10),
                        DistanceField(world.known, world.known.occupancy, 20, tile=64))
    curved = replace(DWAConfig(), min_turning_radius_m=0.5, normalization="minmax")
    # the tiled episode first: its per-step dwa_step compiles the step's inner kernels (the critics'
    # score, the gaps, the free-arc filters, the brake), which the whole-loop kernel's compile then
    # takes from this process instead of compiling them again (about 4 s less on 2 cores, quiet)
    for dwa, fields in ((DWAConfig(), tiled), (DWAConfig(), None), (curved, None)):
        guidance = WaypointGuidance(np.array([[1.0, 1.0], [3.0, 9.0], [10.0, 10.0]]), sim.switch_radius_m)
        run_episode(world, RobotState(1.0, 1.0, 0.0), np.array([10.0, 10.0]), guidance,
                    DWAPlanner(robot, dwa, terms), sim, fields=fields)
    # a crowd that does not see the robot, replayed (sim/crowd_replay.py): loop_kernel.crowd_steps,
    # compiled here beside the whole-loop kernel whose crowd steps it shares
    from soadwa_cli.sim.crowd_replay import CrowdReplay
    from soadwa_cli.sim.crowds import SocialForceParams
    from soadwa_cli.sim.world import CrowdSpec

    unseeing = World(world.known, unknown, world.pedestrians,
                     CrowdSpec("social_force", False, SocialForceParams(), np.random.SeedSequence(0)))
    guidance = WaypointGuidance(np.array([[1.0, 1.0], [3.0, 9.0], [10.0, 10.0]]), sim.switch_radius_m)
    run_episode(unseeing, RobotState(1.0, 1.0, 0.0), np.array([10.0, 10.0]), guidance,
                DWAPlanner(robot, DWAConfig(), terms), sim, crowd_replay=CrowdReplay(unseeing))


def _crowds() -> None:
    from soadwa_cli.grids.grid import GridMap
    from soadwa_cli.sim import crowds_kernel
    from soadwa_cli.sim.crowds import SocialForceCrowd, SocialForceParams
    from soadwa_cli.sim.world import CrowdSpec, Pedestrian, World

    occ = np.zeros((12, 12), dtype=bool)
    occ[0, :] = True
    peds = (Pedestrian((2.0, 1.5), (9.0, 1.5), 0.8), Pedestrian((9.0, 2.0), (2.0, 2.0), 0.6))
    for sees in (True, False):
        world = World(GridMap(occ, 1.0, name="warm-up"), np.zeros_like(occ), peds,
                      CrowdSpec("social_force", sees, SocialForceParams(), np.random.SeedSequence(0)))
        crowd = SocialForceCrowd(world, 0.1, world.crowd_spec.params, sees)
        for k in range(1, 4):
            crowd.advance(k, (5.0, 5.0), (0.3, 0.0), 0.3)
    crowds_kernel.nearest_obstacle_points(occ, 1.0, 0.0, 0.0, np.array([[3.0, 1.5]]), 2.0)
    from soadwa_cli.sim.scenario import _WalkCheck

    _WalkCheck(GridMap(occ, 1.0, name="warm-up"), 0.3).clear(2.0, 3.0, 9.0, 6.0)
    from soadwa_cli import metrics_kernel

    xs = np.linspace(0.0, 3.0, 8)
    metrics_kernel.dedupe_keep(xs, xs.copy(), 0.5)
    metrics_kernel.min_time_to_collision(xs, xs.copy(), xs.copy(), xs.copy(), np.zeros((8, 2, 2)),
                                         np.zeros((8, 2, 2)), np.full(2, 0.6))


def _nav2() -> None:
    import importlib

    for name in NAV2_MODULES:
        importlib.import_module(name).warm_up()
    from soadwa_cli.local_planning.dwb import DWBController
    from soadwa_cli.local_planning.dwb_bench import bench_observation

    DWBController().plan(bench_observation())  # the bench's step: three boxes, three pedestrians


def run(group: str) -> None:
    """Run one group's problems (see the module docstring)."""
    {"closed_loop": _closed_loop, "pruning": _pruning, "astar": _astar, "curvature": _curvature,
     "crowds": _crowds, "nav2": _nav2}[group]()


def _warm_group(group: str) -> None:
    run(group)


def warm_up(notify=None, workers: int = 2) -> bool:
    """Compile every kernel now if some are not cached yet, saying so first through `notify` (one
    line), in up to `workers` processes at once (the groups above); later processes load
    the cache. Returns whether it compiled. Does nothing under ``SOADWA_REFERENCE=1``."""
    if not accel.compile_pending():
        return False
    if notify is not None:
        notify(f"compiling soadwa's kernels: once per installation, about {accel.COMPILE_ESTIMATE_S} s on 2 cores")
    if workers > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        # fresh interpreters: a fork would copy whatever the caller holds, threads included
        with ProcessPoolExecutor(max_workers=min(workers, len(GROUPS)),
                                 mp_context=multiprocessing.get_context("spawn")) as pool:
            list(pool.map(_warm_group, GROUPS))
    else:
        for group in GROUPS:
            _warm_group(group)
    return True


def load_kernels(groups: tuple[str, ...] | None = None) -> None:
    """Load the machine code of every kernel (or of `groups`, of :data:`GROUPS`) into this process
    now, compiling any that is not cached, by running the groups' small problems, unless that was
    done already. Called before a process's first trial (every group) and single plan
    (:data:`PLANNING_GROUPS`), so that no measured planning
    time includes loading (about 0.1-0.5 s for a kernel's first call in a process, which a
    per-scenario cached plan would otherwise carry into every trial of its worker). Does nothing
    under ``SOADWA_REFERENCE=1``."""
    if not accel.numba_available():
        return
    for group in GROUPS if groups is None else groups:
        if not loaded(group):
            run(group)
