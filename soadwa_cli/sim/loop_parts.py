"""The pieces of the compiled loop (:mod:`soadwa_cli.sim.episode_loop`) that run in Python: the
crowd model's arrays as the kernel takes them, the chunks of linear walks and random draws it
asks for, and, once it is done, the last steps' inputs for the failure explanation."""

from __future__ import annotations

import numpy as np

from soadwa_cli.local_planning.dwa import Decision, Obstacles
from soadwa_cli.robot import RobotState
from soadwa_cli.sim.crowds import LinearCrowd, OrcaCrowd, SocialForceCrowd
from soadwa_cli.sim.failure import DIAGNOSED_STEPS, StepInputs

CHUNK = 128  # steps of linear walks, or of random draws, prepared at a time (as CrowdTimeline's)


def start_gap(truth_field, peds_now: np.ndarray, ped_radius: np.ndarray, x: float, y: float, radius: float) -> float:
    """The clearance at the start pose (as the reference loop computes it)."""
    gap0 = truth_field.at(x, y) - radius
    if len(peds_now):
        gap0 = min(gap0, float((np.hypot(*(peds_now - [x, y]).T) - ped_radius - radius).min()))
    return gap0


def read_only(a: np.ndarray) -> np.ndarray:
    """A read-only view of an input of the kernel: one compiled signature, whether the array
    handed in was writable (a fresh one) or not (a cached map's)."""
    view = a.view()
    view.flags.writeable = False
    return view


class ReadOnlyViews:
    """:func:`read_only` of each array once: the view made at an array's first call is returned
    for it again (the kernel's arguments are made anew after every event, about six times an
    episode, and most of them are the same arrays). An array replaced by a new one gets its own
    view; every array seen is kept, so no other array can take its id."""

    def __init__(self):
        self._views: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def __call__(self, a: np.ndarray) -> np.ndarray:
        seen = self._views.get(id(a))
        if seen is not None and seen[0] is a:
            return seen[1]
        view = read_only(a)
        self._views[id(a)] = (a, view)
        return view


def state_of(st: np.ndarray, lk) -> RobotState:
    """The robot's state from the kernel's ``st``."""
    return RobotState(float(st[0]), float(st[1]), float(st[2]), float(st[lk.ST_V]), float(st[lk.ST_W]))


def goals(guidance, waypoints: bool, i: int) -> tuple[np.ndarray, np.ndarray]:
    """(local goal, segment start) of a step whose waypoint index was `i`."""
    if waypoints:
        return guidance.points[i], guidance.points[i - 1]
    return guidance.goal, guidance.start


def obstacles_at(static_field, pos: np.ndarray, vel: np.ndarray, ped_radius: np.ndarray, xy, range_m: float):
    """What the planner saw at a step: the field and the pedestrians in range (episode_kernel.in_range)."""
    from soadwa_cli.sim import episode_kernel as ek

    if len(pos):
        pos, vel, ped_radius = ek.in_range(np.ascontiguousarray(pos), np.ascontiguousarray(vel), ped_radius,
                                           float(xy[0]), float(xy[1]), range_m)
    else:
        vel = pos
    return Obstacles(static_field, pos, vel, ped_radius)


def recent_inputs(k: int, start: RobotState, poses, vels, rec, rec_v, track, static_field, ped_radius, range_m,
                  guidance, waypoints: bool, lk) -> list[StepInputs]:
    """The StepInputs of the last DIAGNOSED_STEPS steps the local planner decided (not a
    recovery's), as the Python loop keeps them: the state at the step's start (the pose before it,
    the velocities of the step before), the pedestrians in range then, its goals and decision."""
    steps = [j for j in range(k, 0, -1) if not rec[j, lk.R_COMMAND]][:DIAGNOSED_STEPS][::-1]
    out = []
    for j in steps:
        v, w = (start.v, start.omega) if j == 1 else (float(vels[j - 2, 0]), float(vels[j - 2, 1]))
        state = RobotState(float(poses[j - 1, 0]), float(poses[j - 1, 1]), float(poses[j - 1, 2]), v, w)
        obstacles = obstacles_at(static_field, track[0][j - 1], track[1][j - 1], ped_radius, poses[j - 1], range_m)
        local_goal, seg_start = goals(guidance, waypoints, int(rec[j, lk.R_WIDX]))
        decision = Decision(float(rec_v[j, 0]), float(rec_v[j, 1]), bool(rec[j, lk.R_BRAKING]),
                            int(rec[j, lk.R_ADMISSIBLE]), int(rec[j, lk.R_EXS]), int(rec[j, lk.R_EXY]))
        out.append(StepInputs(state, obstacles, local_goal, seg_start, decision, bool(rec[j, lk.R_REVEALED])))
    return out


def respawn_velocity(model) -> np.ndarray:
    """Each walker's velocity when it respawns (``ReactiveCrowd._next_waypoints``: v0 d / |d| along
    its first segment d, 0 for a segment of no length), computed here as there: |d| is Python's
    ``math.hypot``, which is not the C library's hypot the kernels call."""
    import math

    out = np.zeros((len(model.pos), 2))
    for i in range(len(model.pos)):
        first, second = model.points[i, 0], model.points[i, 1]
        d = second - first
        n = math.hypot(d[0], d[1])
        out[i] = model.v0[i] * d / n if n > 0 else 0.0
    return out


def crowd_code(model, lk) -> int:
    """The kernel's code of an episode's crowd model."""
    if not len(model):
        return lk.CROWD_NONE
    if isinstance(model, LinearCrowd):
        return lk.CROWD_LINEAR
    if isinstance(model, SocialForceCrowd) and model.compiled:
        return lk.CROWD_SOCIAL_FORCE
    if isinstance(model, OrcaCrowd):
        return lk.CROWD_ORCA
    raise ValueError(f"no compiled loop for {type(model).__name__}")


def crowd_arrays(model, code: int, lk, dt: float, n: int) -> dict:
    """The kernel's crowd arguments: filled for the crowd's model, empty (and typed) otherwise."""
    from soadwa_cli.sim import crowds_kernel, orca_kernel

    a = {"crowd_i": np.zeros(3, np.int64), "crowd_f": np.array([dt, 0.0]),
         "lin_pos": np.empty((0, n, 2)), "lin_vel": np.empty((0, n, 2)), "lin_jumped": np.zeros((0, n), bool),
         "noise": np.zeros((1, n, 2)), "sf_points": np.zeros((n, 1, 2)), "sf_target": np.zeros(n, np.int64),
         "sf_dir": np.zeros(n, np.int64), "sf_done": np.zeros(n, bool), "sf_start": np.zeros(n),
         "sf_v0": np.zeros(n), "sf_respawn": np.zeros((n, 2)), "sf_npoints": np.zeros(n, np.int64),
         "sf_ends": np.zeros(n, np.int64),
         "occ": np.zeros((1, 1), bool), "occ_f": np.zeros(3), "sf_fp": np.zeros(15), **orca_kernel.empty_state()}
    a["crowd_i"][0] = code
    if code in (lk.CROWD_SOCIAL_FORCE, lk.CROWD_ORCA):
        p = model.params
        a["crowd_i"][1:] = int(model.sees_robot), int(p.noise_std > 0)
        a["crowd_f"][1] = p.waypoint_radius_m
        a.update(sf_points=np.ascontiguousarray(model.points, dtype=float),
                 sf_target=np.array(model.target, np.int64), sf_dir=np.array(model.dir, np.int64),
                 sf_done=np.array(model.done, bool), sf_start=np.ascontiguousarray(model.start_time, float),
                 sf_v0=np.ascontiguousarray(model.v0, float), sf_respawn=respawn_velocity(model),
                 sf_npoints=np.ascontiguousarray(model.n_points, np.int64),
                 sf_ends=np.array([crowds_kernel.ENDS[e] for e in model.ends], np.int64))
    if code == lk.CROWD_SOCIAL_FORCE:
        grid = model.truth
        a.update(occ=model._occ, occ_f=np.array([grid.resolution, grid.origin[0], grid.origin[1]], float),
                 sf_fp=model._fp)
    if code == lk.CROWD_ORCA:
        a.update(orca_kernel.initial_state(model))
    return a


def reactive_arguments(arrays: dict, ro=read_only) -> tuple:
    """The reactive crowd model's state as the kernels take it (the tail of ``run_loop``'s and
    ``crowd_steps``' arguments, sf_points .. orca_topo): what the step only reads as read-only
    views (made by `ro`), what it updates as it is; one compiled signature whichever model filled
    them."""
    a = arrays
    return (ro(a["sf_points"]), a["sf_target"], a["sf_dir"], a["sf_done"], ro(a["sf_start"]), ro(a["sf_v0"]),
            ro(a["sf_respawn"]), ro(a["sf_npoints"]), ro(a["sf_ends"]), ro(a["occ"]), ro(a["occ_f"]), ro(a["sf_fp"]),
            ro(a["orca_f"]), a["orca_i"], a["orca_agents"], a["orca_obst"], a["orca_topo"])


def linear_chunk(model: LinearCrowd, first: int, dt: float, arrays: dict, ist: np.ndarray, lk) -> None:
    """The linear walks' states at steps first .. first + CHUNK - 1 (``CrowdTimeline.at``'s: the
    same times k dt), and which walkers respawned within each of those steps (``LinearCrowd.advance``)."""
    ks = np.arange(first, first + CHUNK)
    arrays["lin_pos"], arrays["lin_vel"] = model.crowd.states_at(ks * dt)
    jumped = np.zeros((CHUNK, len(model)), dtype=bool)
    if model._respawn:  # a new lap began within the step (k - 1) dt .. k dt
        c = model.crowd
        laps = np.floor(c.walked(np.concatenate([(ks - 1) * dt, ks * dt])) / c.length)
        jumped = c.respawn & (laps[CHUNK:] > laps[:CHUNK])
    arrays["lin_jumped"] = np.ascontiguousarray(jumped)
    ist[lk.ICHUNK_FIRST], ist[lk.ICHUNK_LEN] = first, CHUNK


def noise_chunk(model, first: int, arrays: dict, ist: np.ndarray, lk) -> None:
    """The reactive model's random draws for steps first .. first + CHUNK - 1: the numbers of one
    draw of shape (P, 2) a step, in their order (each is loc + scale z of the next standard normal)."""
    arrays["noise"] = model.rng.normal(0.0, model.params.noise_std, size=(CHUNK,) + model.pos.shape)
    ist[lk.INOISE_FIRST], ist[lk.INOISE_LEN] = first, CHUNK
