"""The compiled DWA step (local_planning/dwa_kernel.py) against the numpy reference
(`DWAPlanner.plan_reference`), by the kernels' contract (tests/contract.py): the very same Decision
(v, omega, braking flag, admissible count, Va's exclusion counts: discrete, compared with ==) at
every step, and floats within the contract's bound.

* replay: reference episodes of bundled scenarios (static unknown: the known map, and the field
  lowered as cells are revealed; dynamic with pedestrians) for SOA-DWA and SOA-DWA+ (the curvature
  limit). At every control step the planner computes the reference decision (which the
  episode follows) and the compiled one on the very same inputs, for the episode's own settings
  and, every few steps, for variants (minmax normalisation, each `va` mode, the curvature limit
  with minmax, prefer_motion off, a 5 x 80 window over 3 s, and a 0.2 s horizon on a robot that
  turns fast, shorter than its stopping distance: there Va's speed part excludes clear rollouts,
  many of which fail its yaw-rate part too, and each counts once, as a speed exclusion);
* random states on scenario1 near walls and pedestrians, and constructed braking steps (a wall
  close ahead, a pedestrian walking at the robot, braking under the curvature limit);
* Va's counts on a constructed step (test_dwa.py's): every clear rollout fails both parts of Va,
  and each counts once, as a speed exclusion, as in the reference; a robot whose two terms of
  d_cap differ (BARN's Jackal): the cap is the larger, so Va admits the whole yaw window in open space;
* whole trials run compiled and with ``SOADWA_REFERENCE=1``: the same outcomes, steps, counts and
  trajectories;
* a tiled field (tiles of 64 and 128 sub-cells) gives the dense field's decisions; steps whose
  look-ups do not fall into one tile run the reference and are counted in `reference_steps`;
* the standstill recovery (``curvature_gives_way``): the closed loop from rest in front of a box
  under the curvature limit, with the key off (the robot stands) and on (the limit gives way and
  it drives round), and random slow states near walls with pedestrians.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache

import numpy as np
import pytest

from soadwa_cli import accel, warmup
from soadwa_cli.experiments.config import load_config
from soadwa_cli.experiments.resources import resolve_path
from soadwa_cli.experiments.runner import TrialKey, run_trial
from soadwa_cli.grids.distance_field import DistanceField
from soadwa_cli.grids.formats import load_map
from soadwa_cli.grids.grid import GridMap
from soadwa_cli.local_planning.dwa import DWAConfig, DWAPlanner, Obstacles
from soadwa_cli.robot import RobotConfig, RobotState
from soadwa_cli.sim import episode_loop
from tests.contract import assert_floats_agree, ulps_apart
from tests.limits import capped_address_space

pytest.importorskip("numba")
pytestmark = [pytest.mark.kernel_contract,
              pytest.mark.skipif(not accel.loop_compiled(), reason="SOADWA_REFERENCE=1: no compiled loop")]

ALL_TERMS = ("heading", "velocity", "clearance", "path_distance", "path_heading", "dynamic")
ROBOT = RobotConfig()
VARIANTS = {
    "minmax": dict(normalization="minmax"),
    "va_speed": dict(va="speed"),
    "va_yaw_rate": dict(va="yaw_rate"),
    "va_none": dict(va="none"),
    "curvature": dict(min_turning_radius_m=0.4),
    "curvature_minmax": dict(min_turning_radius_m=0.8, normalization="minmax", va="none"),
    "no_prefer_motion": dict(prefer_motion=False),
    "window_5x80": dict(v_samples=5, omega_samples=80, horizon_s=3.0),
    # 0.2 s, 0.2 m at full speed, under the stopping distance v^2 / (2 a_v) of 0.5 m, on a robot
    # whose yaw window spans +-4 rad/s: free arcs past the horizon short enough to fail both parts of Va
    "short_horizon_agile": dict(horizon_s=0.2, robot=dict(max_yaw_rate=4.0, max_yaw_accel=40.0)),
}
VARIANT_EVERY = 8  # variants on every 8th step of a replay (the episode's own settings on all)


@pytest.fixture(autouse=True, scope="module")
def memory_cap():
    """At most 3 GiB more address space than the process holds when the module starts."""
    with open("/proc/self/status") as f:
        held = next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmSize:"))
    with capped_address_space(held + (3 << 30)):
        yield


def compiled_planner(config: DWAConfig, terms=ALL_TERMS, robot: RobotConfig = ROBOT) -> DWAPlanner:
    return DWAPlanner(robot, config, terms, compiled=True)


def both(planner: DWAPlanner, state, obstacles, goal, seg):
    """(reference decision, compiled decision or None where the kernel cannot run the step)."""
    return (planner.plan_reference(state, obstacles, goal, seg),
            planner._plan_compiled(state, obstacles, goal, seg))


@lru_cache(maxsize=None)
def scenario1() -> tuple[GridMap, DistanceField]:
    grid = load_map(resolve_path("scenario1", "maps", (".txt",)))
    return grid, DistanceField(grid, grid.occupancy, 20)


# ----------------------------------------------------------------------------- replayed episodes

class Replay:
    """Replaces DWAPlanner.plan: the reference decision drives the episode, and the compiled step
    (of the planner and of its variants: DWAConfig changes, and RobotConfig ones under "robot") is
    checked on the same inputs."""

    def __init__(self):
        self.steps = self.variant_steps = self.braking = self.with_pedestrians = 0
        self.fallbacks = 0
        self.mismatches: list = []
        self.variants: dict = {}
        self.speed_excluded = dict.fromkeys(["own", *VARIANTS], 0)  # steps where Va's speed part excluded some

    def plan(self, planner, state, obstacles, goal, seg):
        if not hasattr(planner, "_kcfg"):
            planner._setup_kernel()
        ref, got = both(planner, state, obstacles, goal, seg)
        self._record("own", ref, got, len(obstacles.pedestrian_pos))
        if self.steps % VARIANT_EVERY == 0:
            for name, change in VARIANTS.items():
                key = (id(planner), name)
                if key not in self.variants:
                    change = dict(change)
                    robot = replace(planner.robot, **change.pop("robot", {}))
                    self.variants[key] = compiled_planner(replace(planner.config, **change), tuple(planner.weights),
                                                          robot)
                vref, vgot = both(self.variants[key], state, obstacles, goal, seg)
                self._record(name, vref, vgot, 0)
        self.steps += 1
        return ref

    def _record(self, name, ref, got, peds):
        self.variant_steps += name != "own"
        self.braking += ref.braking
        self.with_pedestrians += peds > 0
        self.fallbacks += got is None
        self.speed_excluded[name] += ref.va_excluded_speed > 0
        if got != ref:
            self.mismatches.append((name, ref, got))


def test_replayed_episodes_give_the_reference_decision_at_every_step(monkeypatch, capsys, contract_tally):
    warmup.load_kernels()  # before the patch: the warm-up's own episodes are not the replay's steps
    replay = Replay()
    monkeypatch.setattr(DWAPlanner, "plan", lambda self, *args: replay.plan(self, *args))
    # the per-step loop, which asks DWAPlanner.plan at every step (the whole-loop kernel calls the
    # compiled step itself): the same episodes, the same inputs
    monkeypatch.setattr(episode_loop, "applies", lambda *args: False)
    cfg = load_config("table5_soa_dwa")
    names = ("s1_static_unknown", "s2_dynamic_unknown")
    cfg = replace(cfg, algorithms=["soa_dwa", "soa_dwa_plus"], trials=1,
                  scenarios=[s for s in cfg.scenarios if s.name in names])
    assert len(cfg.scenarios) == 2
    for index in range(len(cfg.scenarios)):
        run_trial(cfg, TrialKey(index, 0))
    with capsys.disabled():
        print(f"\nDWA kernel replay: {replay.steps} steps with the episodes' settings and {replay.variant_steps} "
              f"variant steps, {replay.braking} braking, {replay.with_pedestrians} with pedestrians in view; "
              f"{len(replay.mismatches)} differ; Va's speed part excluded clear rollouts at "
              f"{replay.speed_excluded['short_horizon_agile']} short_horizon_agile steps")
    assert replay.mismatches == []
    contract_tally["DWA decisions"] += replay.steps + replay.variant_steps
    assert replay.fallbacks == 0  # a dense field: every step compiled
    assert replay.steps > 1000 and replay.with_pedestrians > 50 and replay.braking > 5
    assert replay.speed_excluded["short_horizon_agile"] > 20  # Va's speed part excludes clear rollouts there


# ----------------------------------------------------------------------------- random and braking states

def test_random_states_near_walls_and_pedestrians_give_the_reference_decision(contract_tally):
    grid, field = scenario1()
    rng = np.random.default_rng(7)
    free = np.argwhere(~grid.occupancy)  # (row, col) of free cells
    configs = [DWAConfig(), DWAConfig(normalization="minmax", min_turning_radius_m=0.5),
               DWAConfig(v_samples=5, omega_samples=80, horizon_s=3.0, va="speed")]
    planners = [compiled_planner(c) for c in configs] + [compiled_planner(DWAConfig(), ("heading", "velocity",
                                                                                        "clearance"))]
    counts = {"steps": 0, "braking": 0}
    for _ in range(150):
        row, col = free[rng.integers(len(free))]
        x, y = grid.cell_to_world((col, row))
        x, y = x + rng.uniform(-0.5, 0.5), y + rng.uniform(-0.5, 0.5)
        state = RobotState(float(x), float(y), float(rng.uniform(-np.pi, np.pi)), float(rng.uniform(0, 1)),
                           float(rng.uniform(-2, 2)))
        n = int(rng.integers(0, 4))
        pos = np.array([x, y]) + rng.uniform(-2.5, 2.5, (n, 2))
        vel = rng.uniform(-1, 1, (n, 2))
        obstacles = Obstacles(field, pos, vel, np.full(n, 0.3))
        goal = np.array([x, y]) + rng.uniform(-6, 6, 2)
        seg = goal if rng.random() < 0.1 else np.array([x, y]) + rng.uniform(-2, 2, 2)  # sometimes no segment
        for planner in planners:
            ref, got = both(planner, state, obstacles, goal, seg)
            assert got == ref, (state, n)
            counts["steps"] += 1
            counts["braking"] += ref.braking
    contract_tally["DWA decisions"] += counts["steps"]
    assert counts["braking"] > 20  # the braking path is covered too


def wall_ahead() -> tuple[GridMap, DistanceField]:
    occ = np.zeros((12, 12), bool)
    occ[:, 7] = True
    grid = GridMap(occ)
    return grid, DistanceField(grid, occ, 20)


@pytest.mark.parametrize("config", [DWAConfig(), DWAConfig(min_turning_radius_m=0.6),
                                    DWAConfig(normalization="minmax", va="none")])
@pytest.mark.parametrize("theta, omega", [(0.0, 0.0), (0.3, 0.8), (-0.2, -1.5)])
def test_braking_in_front_of_a_wall_is_the_reference_brake(config, theta, omega):
    _, field = wall_ahead()
    planner = compiled_planner(config)
    no_peds = Obstacles(field, np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))
    braked = 0
    for gap in (0.45, 0.6, 0.8):  # the wall's face is at x = 6.5
        state = RobotState(6.5 - 0.3 - gap, 5.0, theta, 1.0, omega)
        ref, got = both(planner, state, no_peds, np.array([11.0, 5.0]), np.array([1.0, 5.0]))
        assert got == ref
        braked += ref.braking
    if theta == 0.0:  # driving straight at it at 1 m/s: nothing admissible (turning away may be)
        assert braked == 3


@pytest.mark.parametrize("config", [DWAConfig(), DWAConfig(min_turning_radius_m=0.5)])
def test_a_pedestrian_walking_at_the_robot_gives_the_reference_brake(config):
    grid = GridMap(np.zeros((20, 20), bool))
    field = DistanceField(grid, grid.occupancy, 20)
    planner = compiled_planner(config)
    braked = 0
    for distance in (0.9, 1.2, 1.6, 2.2):
        for v0, omega in ((0.8, 0.0), (0.5, 0.6)):
            state = RobotState(8.0, 8.0, 0.0, v0, omega)
            obstacles = Obstacles(field, np.array([[8.0 + distance, 8.0]]), np.array([[-1.2, 0.0]]), np.array([0.3]))
            ref, got = both(planner, state, obstacles, np.array([15.0, 8.0]), np.array([5.0, 8.0]))
            assert got == ref
            braked += ref.braking
    assert braked > 0


@pytest.mark.parametrize("posts, expected", [(((7, 6), (11, 2)), -0.04), (((14, 0), (10, 4)), -0.12),
                                             (((16, 0), (10, 6)), -0.28)])
def test_braking_among_equal_times_to_contact_is_the_reference_rule(posts, expected):
    """The kernel's brake among equal times to contact: the staged mirror-symmetric brakes of
    test_dwa.py (test_braking_among_equal_times_to_contact_takes_the_clearest_then_the_lowest_yaw_rate):
    the same decision as the reference, i.e. the latest contact, then the largest clearance, then,
    between mirrored yaw rates that tie exactly, the lower one. The tie is exact in both because the
    C library's atan2 and numpy's SIMD one are both odd (atan2(-y, x) = -atan2(y, x)); an ulp
    between them elsewhere could break a tie either way (the kernels' contract, tests/contract.py)."""
    from test_dwa import braking_tie

    state, obstacles, goal, seg = braking_tie(posts)
    planner = compiled_planner(DWAConfig())
    ref, got = both(planner, state, obstacles, goal, seg)
    assert got is not None and got == ref
    assert got.braking and got.admissible == 0 and got.omega == pytest.approx(expected)


# ----------------------------------------------------------------------------- Va

@pytest.mark.parametrize("va", ["both", "speed", "yaw_rate"])
def test_a_clear_rollout_failing_both_parts_of_va_counts_once_as_a_speed_exclusion(va):
    """The kernel's Va counts on test_dwa.py's fast_turn_at_a_wall (a 0.1 s horizon, the wall 0.2 m
    ahead): all 147 rollouts are clear over the horizon and their free arcs fail both parts of Va;
    the compiled step counts each once, as a speed exclusion, (va_excluded_speed, va_excluded_yaw) =
    (147, 0) whichever parts apply, admits none and brakes: the reference's decision."""
    from test_dwa import (SHORT_HORIZON, VA_BOTH_FAIL_GOAL, VA_BOTH_FAIL_SEGMENT_START, fast_turn_at_a_wall,
                          wall_face_at_6_5)

    _, field = wall_face_at_6_5()
    planner = compiled_planner(replace(SHORT_HORIZON, va=va))
    no_peds = Obstacles(field, np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))
    ref, got = both(planner, fast_turn_at_a_wall(), no_peds, VA_BOTH_FAIL_GOAL, VA_BOTH_FAIL_SEGMENT_START)
    assert got is not None and got == ref
    assert (got.va_excluded_speed, got.va_excluded_yaw) == (7 * 21, 0)
    assert got.braking and got.admissible == 0


def test_va_cap_of_a_robot_whose_two_stopping_terms_differ():
    """The compiled step with BARN's Jackal (test_dwa.py's JACKAL), whose d_cap = max(0.5^2 / 20,
    1.57^2 / 40) = 0.0616 m (the default robot makes both terms 0.5 m): from rest in open space
    every clear free arc is d_cap, so Va admits |omega| up to omega_max = 1.57 rad/s, at least
    6 x 19 moving pairs (with 0.0125 m as the cap only |omega| <= 0.707, 6 x 9 pairs), and towards a
    goal behind it on the left the robot turns at more than 1.41 rad/s; the reference's decision,
    there and at a few moving states in open space."""
    from test_dwa import JACKAL, open_field

    _, field = open_field()
    planner = compiled_planner(DWAConfig(), robot=JACKAL)
    no_peds = Obstacles(field, np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))
    seg = np.array([10.0, 10.0])
    ref, got = both(planner, RobotState(10.0, 10.0, 0.0, 0.0, 0.0), no_peds, np.array([5.0, 11.0]), seg)
    assert got is not None and got == ref
    assert 6 * 19 <= got.admissible <= 6 * 21 and got.va_excluded_speed == 0
    assert not got.braking and got.omega > 1.41
    for v0, w0, goal in ((0.5, 0.0, (15.0, 10.0)), (0.3, 0.5, (12.0, 14.0)), (0.2, -1.2, (6.0, 8.0))):
        ref, got = both(planner, RobotState(10.0, 10.0, 0.0, v0, w0), no_peds, np.array(goal), seg)
        assert got is not None and got == ref and got.admissible >= 6 * 19, (v0, w0)


# ----------------------------------------------------------------------------- whole trials

TRIAL_COUNTS = ("success", "outcome", "steps", "dwa_candidates_scored", "va_excluded_speed", "va_excluded_yaw")
TRIAL_FLOATS = ("travel_time_s", "min_clearance_m", "length_m")


def test_whole_trials_compiled_are_the_reference_trials(monkeypatch, contract_tally):
    cfg = load_config("table5_soa_dwa")
    names = ("s1_dynamic_unknown", "s2_static_unknown")
    cfg = replace(cfg, algorithms=["dwa", "soa_dwa_plus"], trials=2,
                  scenarios=[s for s in cfg.scenarios if s.name in names])
    keys = [TrialKey(0, 1), TrialKey(1, 0)]
    # one global plan per scenario and process (sim.scenario's cache), as `soadwa run` plans it: the
    # curvature smoother's reference and kernel agree to 1e-13 m, and the closed loop is compared on
    # the same plan
    monkeypatch.setenv(accel.REFERENCE_ENV, "1")
    reference = [run_trial(cfg, key, keep_artifacts=True) for key in keys]
    monkeypatch.delenv(accel.REFERENCE_ENV)
    compiled = [run_trial(cfg, key, keep_artifacts=True) for key in keys]
    for ref, got in zip(reference, compiled):
        for a, b in zip(ref.rows, got.rows):
            assert [b[name] for name in TRIAL_COUNTS if name in a] == [a[name] for name in TRIAL_COUNTS if name in a]
            for name in TRIAL_FLOATS:
                if name in a:
                    assert_floats_agree(b[name], a[name], f"{a['algorithm']} {name}")
        for name in ("dwa", "soa_dwa_plus"):
            assert_floats_agree(got.artifacts[name]["trajectory"], ref.artifacts[name]["trajectory"], name)
        contract_tally["trials"] += len(ref.rows)


# ----------------------------------------------------------------------------- tiled fields

@lru_cache(maxsize=None)
def scenario1_states() -> list:
    """(state, pedestrians, goal, segment start) of every step of a reference SOA-DWA episode on
    scenario1, with a few pedestrians added around the robot."""
    grid, _ = scenario1()
    cfg = load_config("table5_soa_dwa")
    cfg = replace(cfg, algorithms=["soa_dwa"], trials=1, scenarios=[s for s in cfg.scenarios
                                                                    if s.name == "s1_static_known"])
    states = []

    def record(self, state, obstacles, goal, seg):
        states.append((state, np.array(goal, float), np.array(seg, float)))
        return self.plan_reference(state, obstacles, goal, seg)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(DWAPlanner, "plan", record)
        mp.setattr(episode_loop, "applies", lambda *args: False)  # the loop that asks DWAPlanner.plan
        run_trial(cfg, TrialKey(0, 0))
    return states


@pytest.mark.parametrize("tile, horizon", [(64, 1.0), (128, 2.0)])
def test_tiled_field_gives_the_dense_decisions(tile, horizon):
    grid, dense = scenario1()
    tiled = DistanceField(grid, grid.occupancy, 20, tile=tile)
    assert tiled._tiles is not None
    config = DWAConfig(horizon_s=horizon)
    on_dense, on_tiles = compiled_planner(config), compiled_planner(config)
    rng = np.random.default_rng(tile)
    states = scenario1_states()
    for state, goal, seg in states[::3]:
        pos = np.array([state.x, state.y]) + rng.uniform(-2, 2, (1, 2))
        peds = (pos, rng.uniform(-1, 1, (1, 2)), np.array([0.3]))
        ref = on_dense.plan_reference(state, Obstacles(dense, *peds), goal, seg)
        assert on_dense.plan(state, Obstacles(dense, *peds), goal, seg) == ref
        assert on_tiles.plan(state, Obstacles(tiled, *peds), goal, seg) == ref
    n = len(states[::3])
    assert on_dense.reference_steps == 0
    # some steps ran the kernel on one tile, others straddled tiles and ran the reference
    assert 0 < on_tiles.reference_steps < n


# ----------------------------------------------------------------------------- the kernel's arithmetic

def test_the_kernels_float_functions_are_numpys_within_the_contract():
    """What the kernel's agreement rests on. Its float64 sin, cos, atan2 and hypot are the C
    library's; numpy's may be its own SIMD versions (AVX-512: atan2 differs on about 7 % of these
    values), each within 1 ulp of the true value, so at most 2 ulps apart on any CPU. The critics'
    angle wrap (a float remainder) and numpy's pairwise summation are arithmetic: the same floats
    on every CPU."""
    from numba import njit

    from soadwa_cli.local_planning import critics_kernel as K

    @njit
    def funcs(a, b):
        out = np.empty((5, a.size))
        for i in range(a.size):
            out[0, i] = math.sin(a[i])
            out[1, i] = math.cos(a[i])
            out[2, i] = math.atan2(a[i], b[i])
            out[3, i] = math.hypot(a[i], b[i])
            out[4, i] = K._wrap_abs(a[i])
        return out

    rng = np.random.default_rng(3)
    a = np.concatenate([rng.uniform(-12, 12, 20000), rng.uniform(-1e3, 1e3, 2000),
                        np.arange(-9, 10) * np.pi, [0.0, -0.0, 1e-300]])
    b = rng.uniform(-12, 12, a.size)
    got = funcs(a, b)
    for row, ref in enumerate((np.sin(a), np.cos(a), np.arctan2(a, b), np.hypot(a, b))):
        assert ulps_apart(got[row], ref).max() <= 2, row
        assert_floats_agree(got[row], ref, ("sin", "cos", "atan2", "hypot")[row])
    np.testing.assert_array_equal(got[4], np.abs((a + np.pi) % (2 * np.pi) - np.pi))
    for dtype in (np.float32, np.float64):
        for n in list(range(1, 300)) + [1000, 8191, 8193, 40000]:
            x = (rng.random(n) * 10.0 ** rng.uniform(-3, 3, n)).astype(dtype)
            assert K._pairwise_sum(x, n) == x.sum(), (dtype, n)


def test_the_heading_critics_atan2_is_within_an_ulp_of_the_c_librarys_and_odd():
    """critics_kernel._atan2_many (fdlibm's algorithm, vectorised): within 1 ulp of the C library's
    atan2 on every quadrant and scale, odd in y (mirrored candidates tie exactly, as with the C
    library's), and the C library's own values at fdlibm's special cases (zeros, infinities, NaN,
    quotients beyond 2^+-60)."""
    from numba import njit

    from soadwa_cli.local_planning import critics_kernel as K

    @njit
    def both(y, x):
        ours, libm = np.empty(y.size), np.empty(y.size)
        K._atan2_many(y, x, ours, y.size)
        for i in range(y.size):
            libm[i] = math.atan2(y[i], x[i])
        return ours, libm

    rng = np.random.default_rng(11)
    for scale in (1e-3, 1.0, 30.0, 1e6):
        y, x = rng.uniform(-scale, scale, 200_000), rng.uniform(-scale, scale, 200_000)
        ours, libm = both(y, x)
        assert ulps_apart(ours, libm).max() <= 1, scale
        np.testing.assert_array_equal(both(-y, x)[0], -ours)
    # each of s_atan.c's reduction intervals, at and beside its bounds
    r = np.concatenate([[0.4375, 0.6875, 1.1875, 2.4375, 2.0 ** 59, 2.0 ** -59],
                        np.nextafter([0.4375, 0.6875, 1.1875, 2.4375], 0.0)])
    for sx in (1.0, -1.0):
        ours, libm = both(r, np.full(r.size, sx))
        assert ulps_apart(ours, libm).max() <= 1
    special = np.array([0.0, -0.0, 1.0, -1.0, np.inf, -np.inf, np.nan, 1e-300, 1e300, 5e-324])
    y, x = (a.ravel() for a in np.meshgrid(special, special))
    ours, libm = both(y, x)
    np.testing.assert_array_equal(ours, libm)


def test_the_path_distance_critics_cos_is_within_an_ulp_of_the_c_librarys():
    """critics_kernel._cos_many (fdlibm's cos, vectorised) on [0, pi/2]: within 1 ulp of the C
    library's cos, on uniform values and at and beside each of fdlibm's bounds (0.3, 0.78125,
    pi/4, the three-part pi/2 from 2^-26 below it, pi/2 itself), exact at 0."""
    from numba import njit

    from soadwa_cli.local_planning import critics_kernel as K

    @njit
    def both(x):
        ours, libm = np.empty(x.size), np.empty(x.size)
        K._cos_many(x, ours, x.size, np.empty(x.size, np.int64))
        for i in range(x.size):
            libm[i] = math.cos(x[i])
        return ours, libm

    rng = np.random.default_rng(13)
    bounds = np.array([K.COS_SMALL_END, K.COS_QX_FIXED_FROM, K.COS_QUARTER_PI_END, K.COS_NEAR_PIO2_FROM,
                       np.pi / 4, 0.3, 0.78125])
    x = np.concatenate([rng.uniform(0.0, np.pi / 2, 400_000), rng.uniform(0.0, 1e-6, 1000),
                        rng.uniform(K.COS_NEAR_PIO2_FROM, np.pi / 2, 1000), bounds, np.nextafter(bounds, 0.0),
                        np.nextafter(bounds, 2.0), [0.0, 5e-324, 1e-300, np.pi / 2]])
    ours, libm = both(x)
    assert ulps_apart(ours, libm).max() <= 1
    assert both(np.array([0.0, 5e-324]))[0].tolist() == [1.0, 1.0]


def test_the_wrap_of_many_angles_is_the_wrap_of_each():
    """critics_kernel._wrap_abs_many (selects that vectorise) gives _wrap_abs's floats, to the bit,
    within 4 pi of -pi and beyond it (where it calls _wrap_abs), at the bounds too."""
    from numba import njit

    from soadwa_cli.local_planning import critics_kernel as K

    @njit
    def both(a):
        many, one = np.empty(a.size), np.empty(a.size)
        K._wrap_abs_many(a, many, a.size)
        for i in range(a.size):
            one[i] = K._wrap_abs(a[i])
        return many, one

    rng = np.random.default_rng(5)
    bounds = np.array([k * np.pi for k in (-5, -3, -1, 1, 3)])
    a = np.concatenate([rng.uniform(-13, 13, 100_000), rng.uniform(-1e4, 1e4, 1000), bounds,
                        np.nextafter(bounds, np.inf), np.nextafter(bounds, -np.inf), [0.0, -0.0]])
    many, one = both(a)
    np.testing.assert_array_equal(many, one)
    np.testing.assert_array_equal(one, np.abs((a + np.pi) % (2 * np.pi) - np.pi))


# ----------------------------------------------------------------------------- standstill recovery

def box_ahead() -> DistanceField:
    """Table 6's standstill staged (as in test_dwa): a two-cell box across the way to (20, 6)."""
    occ = np.zeros((12, 24), bool)
    occ[6, 12:14] = True
    return DistanceField(GridMap(occ), occ, 20)


@pytest.mark.parametrize("gives_way", [False, True])
def test_standstill_in_front_of_a_box_gives_the_reference_decisions(gives_way):
    """The closed loop from rest 3 cm before the box under the curvature limit, with and without
    curvature_gives_way: the compiled step's decision is the reference's at every step (the
    reference drives). Without the key the robot stands (turns on the spot only); with it the
    limit gives way at the standstill and the robot drives round the box."""
    field = box_ahead()
    planner = compiled_planner(DWAConfig(min_turning_radius_m=0.5, curvature_gives_way=gives_way))
    no_peds = Obstacles(field, np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))
    goal, seg = np.array([20.0, 6.0]), np.array([2.0, 6.0])
    state = RobotState(11.5 - 0.35 - 0.03, 6.0, 0.1, 0.0, 0.0)
    tight = 0  # steps whose decision is tighter than r_min while moving (the limit gave way)
    for _ in range(120):
        ref, got = both(planner, state, no_peds, goal, seg)
        assert got == ref, state
        tight += ref.v > 0 and abs(ref.omega) > ref.v / 0.5
        s = state
        state = RobotState(s.x + ref.v * 0.1 * math.cos(s.theta), s.y + ref.v * 0.1 * math.sin(s.theta),
                           s.theta + ref.omega * 0.1, ref.v, ref.omega)
    if gives_way:
        assert tight > 0 and state.x > 14.0
    else:
        assert tight == 0 and state.x == 11.5 - 0.35 - 0.03


def test_curvature_gives_way_random_states_give_the_reference_decision():
    """At rest or slow near the walls of scenario1 (where the standstill branch is taken), with
    pedestrians: compiled == reference with the key on; with the key but no curvature limit the
    decisions are those without the key (it does nothing there)."""
    grid, field = scenario1()
    rng = np.random.default_rng(15)
    free = np.argwhere(~grid.occupancy)
    recovering = compiled_planner(DWAConfig(min_turning_radius_m=0.5, curvature_gives_way=True))
    minmax = compiled_planner(DWAConfig(min_turning_radius_m=0.5, curvature_gives_way=True, normalization="minmax",
                                        prefer_motion=False))
    plain, keyed = compiled_planner(DWAConfig()), compiled_planner(DWAConfig(curvature_gives_way=True))
    limited = DWAPlanner(ROBOT, DWAConfig(min_turning_radius_m=0.5), ALL_TERMS, compiled=False)
    standstills = 0
    for _ in range(150):
        row, col = free[rng.integers(len(free))]
        x, y = grid.cell_to_world((col, row))
        x, y = float(x + rng.uniform(-0.5, 0.5)), float(y + rng.uniform(-0.5, 0.5))
        state = RobotState(x, y, float(rng.uniform(-np.pi, np.pi)), float(rng.choice([0.0, 0.05, 0.3])),
                           float(rng.uniform(-0.5, 0.5)))
        n = int(rng.integers(0, 3))
        obstacles = Obstacles(field, np.array([x, y]) + rng.uniform(-2.5, 2.5, (n, 2)), rng.uniform(-1, 1, (n, 2)),
                              np.full(n, 0.3))
        goal, seg = np.array([x, y]) + rng.uniform(-6, 6, 2), np.array([x, y])
        for planner in (recovering, minmax):
            ref, got = both(planner, state, obstacles, goal, seg)
            assert got == ref, state
        assert plain.plan(state, obstacles, goal, seg) == keyed.plan(state, obstacles, goal, seg)
        cands, admissible = limited.candidates(state, obstacles, goal, seg)
        standstills += not (admissible & (cands.v[:, None] > 1e-9)).any()
    assert standstills > 10


@pytest.mark.parametrize("gives_way", [False, True])
def test_braking_in_a_bend_with_the_curvature_limit_is_the_reference(gives_way):
    """The kernel's brake under the curvature limit, kept (gives_way off) or given way (on: the
    article's braking), on test_dwa.py's ring: the reference's decision."""
    from test_dwa import ring_around

    obstacles = ring_around()
    planner = compiled_planner(DWAConfig(min_turning_radius_m=0.5, curvature_gives_way=gives_way))
    for omega in (0.0, 1.0, 1.9, -1.9):
        state = RobotState(2.0, 2.0, 0.0, 1.0, omega)
        ref, got = both(planner, state, obstacles, np.array([3.9, 2.0]), np.array([1.0, 2.0]))
        assert got is not None and got == ref and got.braking
