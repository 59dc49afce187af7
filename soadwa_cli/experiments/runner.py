"""Monte Carlo experiment runner: trials of every algorithm on every scenario of a config.

Seeds: trial i of scenario s draws all its randomness (the random map, perturbations) from
``SeedSequence(base_seed).spawn(n_scenarios)[s].spawn(trials)[i]``, s the scenario's place among
the scenarios as the config writes them (those left out by ``unavailable_models: skip`` keep
theirs; a child's stream depends on s and i only, not on the counts). Every algorithm in a trial
sees the same world, so trials are paired across algorithms, and a trial's result depends only on
(config, s, i): the same whatever the number of workers or the order in which they finish. An
algorithm's row does not depend on the other algorithms of the config either: the world is drawn
before any of them runs, and a seeded local planner plugin draws from a stream of its own, made
from the trial's seed and the algorithm's name (experiments/builtin_plugins.py: plugin_seed).

The runner takes any :class:`concurrent.futures.Executor`; ``workers=1`` runs in-process.
With a :class:`~soadwa_cli.experiments.checkpoint.Checkpoint`, every finished trial is recorded
as it completes and the trials already there are not run again. On SIGINT/SIGTERM (or
KeyboardInterrupt) the runner cancels what is left, stops its own workers at once and raises
:class:`~soadwa_cli.errors.Interrupted` with the count of finished trials. Its worker processes
ignore SIGINT (the parent handles it) and exit by themselves within a second of losing their
parent, however it died.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
import pandas as pd

from soadwa_cli.experiments.config import (ExperimentConfig, GlobalPlannerConfig, ScenarioConfig, algorithm_settings,
                                           navigation_settings)
from soadwa_cli.global_planning import GlobalPlan, smooth_path
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.local_planning.guidance import GoalGuidance, WaypointGuidance
from soadwa_cli.metrics import EPISODE_METRIC_NAMES, METRIC_NAMES, episode_metrics, measure_path
from soadwa_cli.sim.episode import Outcome, run_episode
from soadwa_cli.sim.failure import FAILURE_COLUMNS
from soadwa_cli.sim.scenario import (EpisodeSetup, build_episode_setup, global_plan, replanner_for,  # noqa: F401
                                    scenario_map)

from soadwa_cli.errors import Interrupted  # noqa: E402  (kept apart from the planner imports above)
from soadwa_cli.benchmarks.barn import barn_columns
from soadwa_cli.experiments.checkpoint import normalise_row
from soadwa_cli.experiments.problem_sets import endpoint_fields, trial_problem, with_length_ratio
from soadwa_cli.experiments.plugins import PluginRef, make_local_planner, plan_with_plugin
from soadwa_cli.experiments.executors import InProcessExecutor, default_workers, in_flight_limit, iter_results

# The crowd a closed-loop row met, from its scenario's config (crowd_fields): the model ("none": no
# pedestrians), the number of walkers (configured + random) and whether they react to the robot
# (empty without pedestrians; False for linear walkers, which never do).
CROWD_COLUMNS = ["pedestrian_model", "pedestrians", "pedestrians_see_robot"]
TRIAL_COLUMNS = ["scenario", "scenario_kind", "map", "algorithm", "trial", "seed", *CROWD_COLUMNS, "success",
                 "outcome",
                 "path_points", "control_points", "turning_points", "nonsmooth_turning_points",
                 "total_turning_angle_deg", "path_length_m", "planning_time_s", "global_planning_time_s",
                 "local_planning_time_s", "travel_time_s", "min_clearance_m", *EPISODE_METRIC_NAMES, "steps",
                 "astar_expanded", "dwa_candidates_scored", "va_excluded_speed", "va_excluded_yaw", "replans", "recoveries",
                 "recovery_freed", "failure_reason",
                 *FAILURE_COLUMNS]
# Planning times are CPU seconds of the planner calls (time.thread_time): they do not grow with the
# machine's load the way wall time does, but still vary a little from run to run. Everything else
# in a row is a pure function of (config, scenario, trial).
TIMING_COLUMNS = ["planning_time_s", "global_planning_time_s", "local_planning_time_s"]


@dataclass(frozen=True)
class TrialKey:
    scenario_index: int
    trial: int


@dataclass
class TrialResult:
    key: TrialKey
    rows: list[dict]
    artifacts: dict[str, Any] = field(default_factory=dict)  # paths/trajectories kept for figures


def trial_seed_sequence(base_seed: int, n_scenarios: int, scenario_index: int, trials: int,
                        trial: int) -> np.random.SeedSequence:
    """``SeedSequence(base_seed).spawn(n_scenarios)[scenario_index].spawn(trials)[trial]``, made
    directly: a spawned child is the SeedSequence of the parent's entropy with the spawn key
    (scenario_index, trial), the same state whatever the counts (numpy's definition of spawn)."""
    if not (0 <= scenario_index < n_scenarios and 0 <= trial < trials):
        raise IndexError(f"trial {trial} of scenario {scenario_index}: beyond {trials} trials of {n_scenarios}")
    return np.random.SeedSequence(base_seed, spawn_key=(scenario_index, trial))


def trial_seed(seq: np.random.SeedSequence) -> int:
    """A 32-bit integer that stands for the trial's stream in the tables."""
    return int(seq.generate_state(1, dtype=np.uint32)[0])


def crowd_fields(sc: ScenarioConfig) -> dict:
    """The :data:`CROWD_COLUMNS` of a closed-loop row of scenario `sc`: its pedestrian model, the
    number of its walkers (the configured ones and ``random.count``) and ``sees_robot`` (False for
    the linear model, which ignores the robot whatever the config says); without pedestrians
    "none", 0 and empty."""
    if not sc.has_pedestrians:
        return {"pedestrian_model": "none", "pedestrians": 0, "pedestrians_see_robot": ""}
    crowd = sc.crowd_config
    count = len(sc.pedestrians) + (crowd.random.count if crowd.random is not None else 0)
    return {"pedestrian_model": crowd.model, "pedestrians": count,
            "pedestrians_see_robot": bool(crowd.sees_robot) and crowd.model != "linear"}


def run_trial(cfg: ExperimentConfig, key: TrialKey, keep_artifacts: bool = False,
              settings: dict | None = None) -> TrialResult:
    """Run every algorithm of the scenario once on trial `key` (a pure function of its arguments).

    All random draws happen before any algorithm runs and in a fixed order (map, heading,
    pedestrians), so every algorithm of a trial meets the same world. The world comes from
    :mod:`soadwa_cli.sim.scenario`, which keeps what depends only on the scenario (a fixed map,
    its unknown cells, fields, geodesic distances and global plans) for the next trials; a plan
    taken from there reports the CPU time measured when it was planned (``GlobalPlan.time_s``).
    `settings`: where the algorithms' settings of `cfg` (a pure function of it) are kept between
    the trials of one task (:func:`run_trials`); None: made for this trial.
    """
    from soadwa_cli.warmup import load_kernels

    load_kernels(kernel_groups(cfg))  # before anything is timed (once per process; see warmup.load_kernels)
    sc = cfg.scenarios[key.scenario_index]
    # the scenario's place as the config writes it (one left out by unavailable_models: skip keeps
    # its place), so a scenario's trials do not depend on which optional packages are installed
    seq = trial_seed_sequence(cfg.base_seed, len(cfg.scenarios) + len(cfg.skipped_scenarios),
                              cfg.written_index(key.scenario_index), cfg.trials, key.trial)
    rng = np.random.default_rng(seq)
    grid = scenario_map(cfg, sc, rng)
    sc, problem = trial_problem(cfg, sc, grid, key.trial, seq)  # a problem set's or mission's ends (or sc as it is)
    names = cfg.scenario_algorithms(sc)
    specs = [cfg.algorithm(n) for n in names]
    plans: dict[tuple[str, GlobalPlannerConfig], GlobalPlan] = {}

    def plan_for(method: str, gp: GlobalPlannerConfig | None = None) -> GlobalPlan:
        """The global plan of `method` with settings `gp` (default: the config's), planned once a
        trial (a built-in planner's once per process and scenario on a fixed map, see sim/scenario.py)."""
        gp = cfg.global_planner if gp is None else gp
        if (method, gp) not in plans and isinstance(method, PluginRef):  # a global planner plugin
            plans[method, gp] = plan_with_plugin(method, grid, sc.start, sc.goal, cfg.robot,
                                                 f"scenario {sc.name!r}, trial {key.trial}")
        if (method, gp) not in plans:  # a built-in planner: cached per scenario on fixed maps
            plans[method, gp] = global_plan(cfg, sc, grid, method, gp)
        return plans[method, gp]

    setup = build_episode_setup(cfg, sc, grid, rng, plan_for) if any(s.closed_loop for s in specs) else None
    rows, artifacts = [], {}
    base = {"scenario": sc.name, "scenario_kind": sc.kind, "map": grid.name, "trial": key.trial,
            "seed": trial_seed(seq), **endpoint_fields(sc), **problem}
    settings = {} if settings is None else settings
    for spec in specs:
        if ("algorithm", spec.name) not in settings:
            settings["algorithm", spec.name] = algorithm_settings(cfg, spec)
        gp, dwa = settings["algorithm", spec.name]
        if spec.closed_loop:
            if ("navigation", spec.name) not in settings:
                settings["navigation", spec.name] = navigation_settings(cfg, spec)
            row, artifact = _run_closed_loop(cfg, sc, spec, setup, lambda m, _gp=gp: plan_for(m, _gp), dwa,
                                             trial=key.trial, gp=gp, nav=settings["navigation", spec.name],
                                             seed=base["seed"])
            row = {**crowd_fields(sc), **row}
        else:
            row, artifact = _global_row(cfg, plan_for(spec.global_key, gp))
        row.update(barn_columns(sc, key.trial, row["outcome"], artifact))  # BARN scenarios only
        rows.append(with_length_ratio({**base, "algorithm": spec.name, **row}))
        if keep_artifacts:
            artifacts[spec.name] = artifact
    if keep_artifacts:
        artifacts["_world"] = {"occupancy": grid.occupancy.astype(float), "resolution": np.array([grid.resolution]),
                               "start": np.array(grid.cell_to_world(sc.start)),
                               "goal": np.array(grid.cell_to_world(sc.goal)), "origin": np.array(grid.origin),
                               **({} if grid.unmapped is None else {"unmapped": grid.unmapped.astype(float)}),
                               **(setup.world_artifact() if setup is not None else {})}
    return TrialResult(key, rows, artifacts)


TRIALS_PER_TASK = 8  # the most trials one task of a pool runs


def run_trials(cfg: ExperimentConfig, keys: list[TrialKey], keep_trials: int) -> list[TrialResult]:
    """:func:`run_trial` of each key in turn, in one task: the config reaches the worker once for
    them all, and the algorithms' settings are made once (the trials keep their own results)."""
    settings: dict = {}
    return [run_trial(cfg, k, k.trial < keep_trials, settings) for k in keys]


def trials_per_task(remaining: int, workers: int) -> int:
    """Trials the next task runs while `remaining` trials are still to be handed out: up to
    :data:`TRIALS_PER_TASK`, at most a quarter of a worker's share, at least 1 (so tasks shrink
    towards the end of a run, and the workers finish within about a trial of each other)."""
    return max(1, min(TRIALS_PER_TASK, remaining // (4 * max(1, workers))))


def _tasks(keys: list[TrialKey], workers: int):
    """The trials of `keys` in consecutive tasks of :func:`trials_per_task` each."""
    i = 0
    while i < len(keys):
        size = trials_per_task(len(keys) - i, workers)
        yield keys[i:i + size]
        i += size


def _global_row(cfg: ExperimentConfig, plan: GlobalPlan) -> tuple[dict, dict]:
    row = {"success": plan.found, "outcome": plan.status, "failure_reason": "" if plan.found else plan.status,
           "planning_time_s": plan.time_s, "global_planning_time_s": plan.time_s, "local_planning_time_s": 0.0,
           "control_points": len(plan.control_points), "astar_expanded": plan.expanded}
    if plan.found:
        row.update(measure_path(plan.path, plan.output_points, cfg.metrics).as_dict())
    else:
        row.update(dict.fromkeys(METRIC_NAMES, np.nan))
    artifact = {"path": plan.path, "key_points": plan.key_points, "control_points": plan.control_points}
    return row, artifact


def guidance_waypoints(cfg: ExperimentConfig, spec, plan_for, grid: GridMap) -> np.ndarray | None:
    if spec.guidance == "key_points":
        return plan_for(spec.global_key).key_points
    plan = plan_for("astar")
    if spec.guidance == "astar_turns":
        return turning_nodes(plan.path)
    if spec.guidance == "spline_samples":
        smooth = smooth_path(grid, plan.path, cfg.robot.radius_m, cfg.global_planner.spline_step)
        return resample_by_arc_length(smooth.curve, cfg.guidance.spline_sample_spacing_m)
    raise ValueError(f"no waypoints for guidance {spec.guidance!r}")


def turning_nodes(path: np.ndarray) -> np.ndarray:
    """Start, the path points where the direction changes, and the goal."""
    if len(path) <= 2:
        return path.copy()
    d = np.diff(path, axis=0)
    turn = np.abs(d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]) > 1e-9  # the direction changes
    return np.vstack([path[0], path[1:-1][turn], path[-1]])


def resample_by_arc_length(curve: np.ndarray, spacing: float) -> np.ndarray:
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(curve, axis=0).T))])
    n = max(1, int(np.ceil(arc[-1] / spacing)))
    s = np.linspace(0.0, arc[-1], n + 1)
    return np.column_stack([np.interp(s, arc, curve[:, 0]), np.interp(s, arc, curve[:, 1])])


def _run_closed_loop(cfg: ExperimentConfig, sc: ScenarioConfig, spec, setup: EpisodeSetup,
                     plan_for, dwa, trial: int | None = None, gp: GlobalPlannerConfig | None = None,
                     nav=None, seed: int | None = None) -> tuple[dict, dict]:
    """One closed-loop row. With the algorithm's ``navigation`` on, the episode replans (algorithms
    guided by a built-in planner's key points: the soa_dwa family) and recovers (any algorithm).
    `seed`: the trial's (its ``seed`` column), from which a local planner plugin that takes a seed
    gets its own (:func:`~soadwa_cli.experiments.builtin_plugins.plugin_seed`)."""
    world = setup.world
    global_time = 0.0
    expanded = 0
    if spec.guidance == "goal":
        guidance = GoalGuidance(np.array([setup.start.x, setup.start.y]), setup.goal)
        global_path = None
    else:
        method = spec.global_key
        plan = plan_for(method)
        if not plan.found:
            row = {"success": False, "outcome": plan.status, "failure_reason": _no_plan_reason(cfg, sc, world, plan, gp),
                   **dict.fromkeys(FAILURE_COLUMNS, None), "collision_with": "", "dominant_term": "",
                   "failure_detail": f"no global path ({plan.status})",
                   "planning_time_s": plan.time_s, "global_planning_time_s": plan.time_s,
                   "local_planning_time_s": 0.0, "astar_expanded": plan.expanded, "replans": 0, "recoveries": 0,
                   "recovery_freed": "",
                   **dict.fromkeys(METRIC_NAMES, np.nan), **dict.fromkeys(EPISODE_METRIC_NAMES, np.nan)}
            return row, {}
        t0 = time.thread_time()  # the plan is cached by now: this times only the waypoint extraction
        waypoints = guidance_waypoints(cfg, spec, plan_for, world.known)
        global_time = plan.time_s + (time.thread_time() - t0)
        expanded = plan.expanded
        guidance = WaypointGuidance(waypoints, cfg.simulation.switch_radius_m)
        global_path = plan.path
    planner = make_local_planner(cfg, spec, dwa, world.known, setup.goal, global_path,
                                 f"scenario {sc.name!r}, trial {trial}", trial_seed=seed)
    nav = navigation_settings(cfg, spec) if nav is None else nav
    replanner = None
    if nav.enabled and spec.guidance == "key_points":
        replanner = replanner_for(cfg, sc, world.known, spec.global_key, gp or cfg.global_planner,
                                  f"scenario {sc.name!r}, trial {trial}")
    if replanner is not None and spec.local_planner_plugin is not None:
        replanner = path_following(replanner, planner)
    ep = run_episode(world, setup.start, setup.goal, guidance, planner, cfg.simulation, setup.geodesic, setup.fields,
                     nav, replanner, setup.crowd_replay)
    if ep.navigation is not None:
        global_time += ep.navigation.replan_time_s
    reached = ep.outcome is Outcome.REACHED
    row = {"success": reached, "outcome": ep.outcome.value, "failure_reason": ep.reason,
           "planning_time_s": global_time + ep.local_time_s, "global_planning_time_s": global_time,
           "local_planning_time_s": ep.local_time_s, "travel_time_s": ep.travel_time_s,
           "min_clearance_m": ep.min_clearance_m, "steps": ep.steps,
           "astar_expanded": expanded if spec.guidance != "goal" else 0,
           "dwa_candidates_scored": ep.candidates_scored, "va_excluded_speed": ep.va_excluded_speed,
           "va_excluded_yaw": ep.va_excluded_yaw, "replans": ep.replans, "recoveries": ep.recoveries,
           "recovery_freed": ep.recovery_freed, **ep.failure}
    row.update(measure_path(ep.poses[:, :2], len(ep.poses), cfg.metrics).as_dict())
    row.update(episode_metrics(ep.poses, ep.velocities, ep.times, ep.clearance, planner.robot.radius_m,
                               ep.crowd_positions, ep.crowd_velocities, world.crowd.radius, setup.goal, reached,
                               cfg.metrics))  # the social and motion metrics (metrics.py)
    artifact = {"trajectory": ep.poses, "times": ep.times}
    if global_path is not None:
        artifact["path"] = global_path
        artifact["waypoints"] = guidance.points
    if world.pedestrians:
        artifact["pedestrians"] = ep.crowd_positions[::5]  # the recorded walks (any model), at every 5th pose
    return row, artifact


def _no_plan_reason(cfg: ExperimentConfig, sc: ScenarioConfig, world, plan, gp: GlobalPlannerConfig | None) -> str:
    """``global planner: <status>``, and when the plan's margin closed the only ways (a way exists
    for the robot's radius alone), which gap width it needs and what to change."""
    reason = f"global planner: {plan.status}"
    margin = 0.0 if gp is None else gp.plan_margin_m
    if plan.status != "no_path" or margin <= 0:
        return reason
    from soadwa_cli.grids.grid import reachable

    r = cfg.robot.radius_m
    if not reachable(world.known, sc.start, sc.goal, r):
        return reason
    from soadwa_cli.global_planning.gaps import closed_by_margin

    return f"{reason}: {closed_by_margin(r, margin)}"


PARENT_POLL_S = 0.5


def _worker_init(parent_pid: int) -> None:
    """In each worker process: leave SIGINT to the parent, die quietly on SIGTERM, and exit as
    soon as the parent is gone (a daemon thread polls the parent pid)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    from soadwa_cli.threads import limit_blas_threads; limit_blas_threads()  # noqa: E702  one BLAS thread per worker
    ppid = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(PARENT_POLL_S)
            if os.getppid() != ppid or not _pid_alive(parent_pid):
                os._exit(1)

    threading.Thread(target=watch, name="soadwa-parent-watch", daemon=True).start()


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def make_executor(workers: int | None) -> Executor:
    workers = default_workers() if workers is None else workers
    if workers <= 1:
        return InProcessExecutor()
    return ProcessPoolExecutor(max_workers=workers, initializer=_worker_init, initargs=(os.getpid(),))


def stop_executor(executor: Executor, now: bool = False) -> None:
    """Shut an executor down; with `now`, kill its worker processes first instead of waiting for
    their running tasks (a ProcessPoolExecutor's: see :func:`_kill_pool`)."""
    if now and isinstance(executor, ProcessPoolExecutor):
        _kill_pool(executor)
    else:
        executor.shutdown(wait=True, cancel_futures=True)


CANCELLED_DROP_WAIT_S = 2.0


def _kill_pool(pool: ProcessPoolExecutor) -> None:
    """Kill a process pool's workers and wind it up, neither stuck nor noisy. It reads the pool's
    private attributes (defensively), for two faults of CPython's pool:

    * a pool broken by killed workers sets an exception on every work item it still holds, and on
      Python 3.11 one that the caller has cancelled raises InvalidStateError in its manager thread
      (a traceback on stderr, and the pool's clean-up left undone; fixed in 3.12). So the pool is
      first told to shut down, cancelling what has not started, and the workers are killed once its
      manager thread has dropped the cancelled items (within :data:`CANCELLED_DROP_WAIT_S`);
    * a worker killed while it wrote a result leaves half a message in the result pipe, and the
      manager thread then waits in recv() for the rest forever (and shutdown with it). Closing our
      copy of the pipe's write end (the workers held the only others) turns that wait into
      end-of-file, which the pool treats as a broken pool and winds up.
    """
    manager = getattr(pool, "_executor_manager_thread", None)
    processes = list((getattr(pool, "_processes", None) or {}).values())
    writer = getattr(getattr(pool, "_result_queue", None), "_writer", None)
    pool.shutdown(wait=False, cancel_futures=True)  # wakes the manager thread, which drops the cancelled
    deadline = time.monotonic() + CANCELLED_DROP_WAIT_S
    while manager is not None and manager.is_alive() and time.monotonic() < deadline:
        try:
            items = list(getattr(manager, "pending_work_items", {}).values())
        except RuntimeError:  # changed while we read it
            continue
        if not any(item.future.cancelled() for item in items):
            break
        time.sleep(0.005)
    for proc in processes:
        try:
            proc.terminate()
        except (OSError, AttributeError, ValueError):
            pass
    if writer is not None:
        try:
            writer.close()
        except OSError:
            pass
    if manager is not None:
        manager.join()


@dataclass
class ExperimentRun:
    config: ExperimentConfig
    trials: pd.DataFrame
    artifacts: dict[tuple[str, int], dict]  # (scenario, trial) -> algorithm -> artifact
    wall_time_s: float
    workers: int


def run_experiment(cfg: ExperimentConfig, executor: Executor | None = None, workers: int | None = None,
                   progress: Callable[[int, int], None] | None = None, keep_trials: int | None = None,
                   checkpoint=None, max_in_flight: int | None = None) -> ExperimentRun:
    """Run all trials of `cfg`; rows come back in (scenario, trial, algorithm) order.

    The first `keep_trials` (default: the config's keep_trajectories) trials of each scenario keep
    their paths and trajectories for figures. With `checkpoint` (a
    :class:`~soadwa_cli.experiments.checkpoint.Checkpoint`), trials found there are not run
    again and every new one is recorded there as it finishes. Rows are stored as they read back
    from a checkpoint (plain Python values), so a resumed run gives the same table. At most
    `max_in_flight` trials (default: 4 per worker) are submitted and unfinished at once.
    """
    t0 = time.perf_counter()
    keys = [TrialKey(s, i) for s in range(len(cfg.scenarios)) for i in range(cfg.trials)]
    keep_trials = cfg.keep_trajectories if keep_trials is None else keep_trials
    own = executor is None
    n_workers = default_workers() if workers is None else workers
    results: dict[TrialKey, TrialResult] = {}
    if checkpoint is not None:
        for k in keys:
            entry = checkpoint.finished.get((k.scenario_index, k.trial))
            if entry is not None:
                artifacts = checkpoint.artifacts(k.scenario_index, k.trial) if k.trial < keep_trials else {}
                results[k] = TrialResult(k, entry.rows, artifacts)
    todo = [k for k in keys if k not in results]
    if progress:
        progress(len(results), len(keys))
    executor = (make_executor(n_workers) if todo else InProcessExecutor()) if own else executor
    try:
        for res in _completed(executor, cfg, todo, keep_trials, max_in_flight or in_flight_limit(n_workers),
                              n_workers):
            res = TrialResult(res.key, [normalise_row(r) for r in res.rows], res.artifacts)
            if checkpoint is not None:
                checkpoint.add(res.key.scenario_index, res.key.trial, res.rows, res.artifacts)
            results[res.key] = res
            if progress:
                progress(len(results), len(keys))
    except (KeyboardInterrupt, Interrupted) as exc:
        if own:
            stop_executor(executor, now=True)
        signum = exc.signum if isinstance(exc, Interrupted) else signal.SIGINT
        # the checkpoint file is what a resume reads: count its trials (a signal may land between
        # writing a trial there and keeping it here)
        from soadwa_cli.experiments.checkpoint import count_finished

        done = count_finished(checkpoint.folder) if checkpoint is not None else len(results)
        raise Interrupted(signum, done, len(keys)) from None
    except BaseException:
        if own:
            stop_executor(executor, now=True)
        raise
    if own:
        executor.shutdown(wait=True)
    rows = [row for k in keys for row in results[k].rows]
    frame = pd.DataFrame(rows)
    ordered = [c for c in TRIAL_COLUMNS if c in frame.columns] + [c for c in frame.columns if c not in TRIAL_COLUMNS]
    frame = frame[ordered]
    artifacts = {(cfg.scenarios[k.scenario_index].name, k.trial): results[k].artifacts
                 for k in keys if results[k].artifacts}
    return ExperimentRun(cfg, frame, artifacts, time.perf_counter() - t0, n_workers)


def _completed(executor: Executor, cfg: ExperimentConfig, keys: list[TrialKey], keep_trials: int,
               max_in_flight: int = 4, workers: int = 1):
    """Trial results as they finish. In-process executors run one trial at a time, so an
    interrupt stops the run between trials; other executors get tasks of consecutive trials
    (:func:`trials_per_task` of them, :func:`run_trials`), at most `max_in_flight` tasks at a
    time (see :func:`~soadwa_cli.experiments.executors.iter_results`), and what has not started
    is cancelled when the caller stops listening."""
    settings: dict = {}
    if isinstance(executor, InProcessExecutor):
        for k in keys:
            yield run_trial(cfg, k, k.trial < keep_trials, settings)
        return
    tasks = ((cfg, task, keep_trials) for task in _tasks(keys, workers))
    for results in iter_results(executor, run_trials, tasks, max_in_flight):
        yield from results



def path_following(replanner, planner):
    """`replanner` whose found plans also become the local planner plugin's global path: a
    controller that follows the whole path (nav2's) gets the new one, as after nav2's replan."""
    def replan(occupancy: np.ndarray, position: tuple[float, float]) -> GlobalPlan:
        plan = replanner(occupancy, position)
        if plan.found:
            planner.global_path = np.asarray(plan.path, float)
        return plan

    return replan


def kernel_groups(cfg: ExperimentConfig) -> tuple[str, ...]:
    """The warm-up groups a trial of `cfg` loads first: all of them, but nav2's planners only when
    one of its algorithms uses them (their machine code is memory a DWA run does not need)."""
    from soadwa_cli.experiments.builtin_plugins import BUILTIN_PLUGINS
    from soadwa_cli.warmup import GROUPS

    targets = set(BUILTIN_PLUGINS) | set(BUILTIN_PLUGINS.values())
    specs = [cfg.algorithm(name) for name in cfg.algorithms]
    nav2 = any(p in targets for s in specs for p in (s.global_planner_plugin, s.local_planner_plugin) if p)
    return GROUPS if nav2 else tuple(g for g in GROUPS if g != "nav2")
