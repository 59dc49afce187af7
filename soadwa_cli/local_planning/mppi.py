"""nav2's MPPI controller (``nav2_mppi_controller``) for a differential-drive robot.

Model Predictive Path Integral control as nav2 runs it (``src/optimizer.cpp``, ``tools/utils.hpp``,
``motion_models.hpp``, ``src/critics/*.cpp``; Apache-2.0, read and rewritten here). One control
step (:meth:`MPPIController.plan`):

1. **prepare** (``Optimizer::prepare``): the speed now, the last command clamped to what the
   accelerations allow in one control period from the measured velocity;
2. **noise** (``NoiseGenerator``): eps ~ N(0, vx_std^2), N(0, wz_std^2), (B, T) each, drawn at a
   reset (``regenerate_noises`` false, nav2's default) or every step; the noised controls are
   ``c = u + eps`` around the previous optimal sequence u, whose first control is pinned to the
   speed now (``applyControlSequenceInterIterationConstraints``);
3. **rollouts** (``DiffDriveMotionModel::predict``, ``integrateStateVelocities``): v_0 = speed,
   v_t = clamp(c_{t-1}, bounds of v_{t-1}) with the bounds ``v + model_dt ax_min .. v + model_dt
   ax_max`` (mirrored when v <= 0) and ``w +- model_dt az_max``; yaw_t = yaw_0 + sum_{s<=t} w_s dt,
   x_t = x_0 + sum_{s<=t} v_s cos(yaw_{s-1}) dt (yaw_{-1} = yaw_0), likewise y;
4. **critics** (``CriticManager``, :mod:`mppi_critics`), in nav2_params.yaml's order: Constraint,
   Cost, Goal, GoalAngle, PathAlign, PathFollow, PathAngle, PreferForward;
5. **update** (``Optimizer::updateControlSequence``): S_k += gamma / std^2 sum_t (c_kt - u_t) u_t
   for vx and wz; weights w_k = exp(-(S_k - min S) / temperature) / sum; u_t = sum_k w_k c_kt;
6. **smoothing** (``utils::savitskyGolayFilter``): u_0 .. u_{T-2} replaced by the 9-point
   Savitzky-Golay filter (order 2: (-21, 14, 39, 54, 59, 54, 39, 14, -21) / 231; order 1: the
   mean), the 4 points before u_0 being the last 4 commands' filtered values (``control_history``),
   the sequence's end padded with u_{T-1};
7. **constraints** (``applyControlSequenceConstraints``): u_t clamped to [vx_min, vx_max] and
   |w| <= wz_max, then to the acceleration from u_{t-1} (u_{-1} = the speed now; the first step
   over the control period, the rest over model_dt);
8. **validation** (``DefaultOptimalTrajectoryValidator``): the optimal trajectory's points within
   ``collision_lookahead_time`` must not be inscribed or lethal; a failure, or every rollout
   colliding (CostCritic's fail flag), resets the optimizer (zero sequence, new noise, history
   cleared) and retries, ``retry_attempt_limit`` times, then nav2 throws ``NoValidControl``
   (we return (0, 0));
9. **command**: u_1 (u_0 when the sequence is not shifted), then the sequence is shifted.

Defaults are nav2's source defaults (``Optimizer::getParams``, each critic's ``initialize``) for the
optimizer, nav2_bringup's ``nav2_params.yaml`` for the critics' values and the local costmap (see
:data:`NAV2_PARAMETERS`). The velocity and acceleration limits used are the tighter of nav2's and
the robot's (``observation.robot``): vx_max = min(vx_max, max_speed), vx_min = max(vx_min,
min_speed) (0 for a robot that does not reverse), wz_max = min(wz_max, max_yaw_rate), ax_max =
min(ax_max, max_accel), ax_min = max(ax_min, -max_accel), az_max = min(az_max, max_yaw_accel).

Where this differs from nav2, and why:

* **control period**: nav2 requires ``controller_frequency`` = 1 / model_dt (it throws when the
  period is longer); ours is the config's ``dt`` (0.1 s by default). The sequence is shifted by
  round(dt / model_dt) places a step (nav2: one), and u_1 is sent as nav2 does, so a command moves
  at most model_dt times an acceleration from the speed (nav2's bound on u_1); dt < model_dt runs
  nav2's unshifted mode (u_0 sent, clamped over dt). With two places a step the sequence's later
  part is refined half as often as in nav2 before it is sent (free space, 0.5 m/s allowed: a
  cruise of about 0.43 m/s at dt 0.1 s, 0.47 m/s at dt = model_dt);
* **costmap**: exact distances (the distance field) instead of 5 cm cells, no rolling-window edge
  (outside the map is lethal), pedestrians marked as discs at their current position;
* **path**: the global path (or, without one, the straight line from the first pose to the goal)
  resampled every ``global_costmap_resolution`` metres (nav2's planners put about a pose per cell,
  and the critics' ``offset_from_furthest`` count path points), the goal appended, each pose's
  yaw along the path; nav2's path handler (``FeasiblePathHandler``) prunes it: the closest pose
  within ``max_robot_pose_search_dist``, up to ``prune_distance`` on, inside the local costmap's
  ``local_costmap_width``; the GoalAngleCritic's goal yaw is the path's last direction;
* **arithmetic**: float32 as nav2, sums in order; cos / sin / exp by polynomials of our own (float64,
  then float32) so that the compiled kernel is bit-identical to this reference; the softmax in float64;
* not modelled: model delays, ``clamp_raw_controls``, holonomic / Ackermann models, footprint
  checks, ObstaclesCritic, TwirlingCritic, VelocityDeadbandCritic, dynamic speed limits, and
  nav2's recoveries after ``NoValidControl``.

:meth:`MPPIController.plan` runs :mod:`soadwa_cli.local_planning.mppi_kernel` (numba) when
:func:`soadwa_cli.accel.loop_compiled`, :meth:`MPPIController.plan_reference` this numpy
reference; both read the same noise (one draw of the instance's PCG64 generator, seeded by
``seed``), so they decide the same.
"""

from __future__ import annotations

import math

import numpy as np

from soadwa_cli.accel import loop_compiled
from soadwa_cli.grids.distance_field import DistanceField
from soadwa_cli.local_planning import mppi_critics as mc

F32 = np.float32
CRITICS = ("ConstraintCritic", "CostCritic", "GoalCritic", "GoalAngleCritic", "PathAlignCritic",
           "PathFollowCritic", "PathAngleCritic", "PreferForwardCritic")
_OPT = "nav2_mppi_controller/src/optimizer.cpp, getParam default"
_YAML = "nav2_bringup/params/nav2_params.yaml, FollowPath"
NAV2_PARAMETERS = (  # (name, default, unit, where nav2 sets it)
    ("batch_size", 1000, "", _OPT + " (nav2_params.yaml: 2000)"),
    ("time_steps", 56, "", _OPT),
    ("model_dt", 0.05, "s", _OPT),
    ("iteration_count", 1, "", _OPT),
    ("temperature", 0.3, "", _OPT),
    ("gamma", 0.015, "", _OPT),
    ("vx_max", 0.5, "m/s", _OPT + "; the robot's max_speed when smaller"),
    ("vx_min", -0.35, "m/s", _OPT + "; the robot's min_speed when larger"),
    ("wz_max", 1.9, "rad/s", _OPT + "; the robot's max_yaw_rate when smaller"),
    ("ax_max", 3.0, "m/s^2", _OPT + "; the robot's max_accel when smaller"),
    ("ax_min", -3.0, "m/s^2", _OPT + "; minus the robot's max_accel when larger"),
    ("az_max", 3.5, "rad/s^2", _OPT + "; the robot's max_yaw_accel when smaller"),
    ("vx_std", 0.2, "m/s", _OPT),
    ("wz_std", 0.4, "rad/s", _OPT),
    ("retry_attempt_limit", 1, "", _OPT),
    ("open_loop", False, "", _OPT),
    ("sgf_order", 2, "", _OPT),
    ("regenerate_noises", False, "", "nav2_mppi_controller/src/noise_generator.cpp (nav2_params.yaml: true)"),
    ("TrajectoryValidator_collision_lookahead_time", 2.0, "s",
     "nav2_mppi_controller/optimal_trajectory_validator.hpp, TrajectoryValidator.collision_lookahead_time"),
    ("prune_distance", 2.0, "m", "nav2_controller/plugins/feasible_path_handler.cpp, PathHandler.prune_distance"),
    ("max_robot_pose_search_dist", 1.5, "m",
     "nav2_controller/plugins/feasible_path_handler.cpp: half the local costmap's size (3 m)"),
    ("local_costmap_width", 3.0, "m", "nav2_params.yaml, local_costmap width (rolling window)"),
    ("global_costmap_resolution", 0.05, "m", "nav2_params.yaml, global_costmap resolution (path pose spacing)"),
    ("inflation_radius", 0.7, "m", "nav2_params.yaml, local_costmap inflation_layer"),
    ("cost_scaling_factor", 3.0, "", "nav2_params.yaml, local_costmap inflation_layer"),
    ("critics", CRITICS, "", _YAML + ".critics"),
    ("ConstraintCritic_cost_power", 1, "", _YAML + ".ConstraintCritic"),
    ("ConstraintCritic_cost_weight", 4.0, "", _YAML + ".ConstraintCritic"),
    ("CostCritic_cost_power", 1, "", _YAML + ".CostCritic"),
    ("CostCritic_cost_weight", 3.81, "", _YAML + ".CostCritic"),
    ("CostCritic_critical_cost", 300.0, "", _YAML + ".CostCritic"),
    ("CostCritic_near_collision_cost", 253, "", _YAML + ".CostCritic"),
    ("CostCritic_collision_cost", 1000000.0, "", _YAML + ".CostCritic"),
    ("CostCritic_near_goal_distance", 1.0, "m", _YAML + ".CostCritic (source default 0.5)"),
    ("CostCritic_trajectory_point_step", 2, "", _YAML + ".CostCritic"),
    ("GoalCritic_cost_power", 1, "", _YAML + ".GoalCritic"),
    ("GoalCritic_cost_weight", 5.0, "", _YAML + ".GoalCritic"),
    ("GoalCritic_threshold_to_consider", 1.4, "m", _YAML + ".GoalCritic"),
    ("GoalAngleCritic_cost_power", 1, "", _YAML + ".GoalAngleCritic"),
    ("GoalAngleCritic_cost_weight", 3.0, "", _YAML + ".GoalAngleCritic"),
    ("GoalAngleCritic_threshold_to_consider", 0.5, "m", _YAML + ".GoalAngleCritic"),
    ("PathAlignCritic_cost_power", 1, "", _YAML + ".PathAlignCritic"),
    ("PathAlignCritic_cost_weight", 14.0, "", _YAML + ".PathAlignCritic (source default 10.0)"),
    ("PathAlignCritic_max_path_occupancy_ratio", 0.05, "", _YAML + ".PathAlignCritic (source default 0.07)"),
    ("PathAlignCritic_trajectory_point_step", 4, "", _YAML + ".PathAlignCritic"),
    ("PathAlignCritic_threshold_to_consider", 0.5, "m", _YAML + ".PathAlignCritic"),
    ("PathAlignCritic_offset_from_furthest", 20, "", _YAML + ".PathAlignCritic"),
    ("PathAlignCritic_use_path_orientations", False, "", _YAML + ".PathAlignCritic"),
    ("PathFollowCritic_cost_power", 1, "", _YAML + ".PathFollowCritic"),
    ("PathFollowCritic_cost_weight", 5.0, "", _YAML + ".PathFollowCritic"),
    ("PathFollowCritic_offset_from_furthest", 5, "", _YAML + ".PathFollowCritic (source default 6)"),
    ("PathFollowCritic_threshold_to_consider", 1.4, "m", _YAML + ".PathFollowCritic"),
    ("PathAngleCritic_cost_power", 1, "", _YAML + ".PathAngleCritic"),
    ("PathAngleCritic_cost_weight", 2.0, "", _YAML + ".PathAngleCritic (source default 2.2)"),
    ("PathAngleCritic_offset_from_furthest", 4, "", _YAML + ".PathAngleCritic"),
    ("PathAngleCritic_threshold_to_consider", 0.5, "m", _YAML + ".PathAngleCritic"),
    ("PathAngleCritic_max_angle_to_furthest", 1.0, "rad", _YAML + ".PathAngleCritic (source default 0.785398)"),
    ("PathAngleCritic_mode", 0, "", _YAML + ".PathAngleCritic (0: forward preference, the only mode here)"),
    ("PreferForwardCritic_cost_power", 1, "", _YAML + ".PreferForwardCritic"),
    ("PreferForwardCritic_cost_weight", 5.0, "", _YAML + ".PreferForwardCritic"),
    ("PreferForwardCritic_threshold_to_consider", 0.5, "m", _YAML + ".PreferForwardCritic"),
)
DEFAULTS = {name: default for name, default, _, _ in NAV2_PARAMETERS}


class Settings:
    """The controller's options (attributes named as nav2's parameters, `critics` a tuple)."""

    def __init__(self, options: dict):
        unknown = set(options) - set(DEFAULTS)
        if unknown:
            raise TypeError(f"unknown MPPI option(s): {', '.join(sorted(unknown))}")
        values = {**DEFAULTS, **options}
        for name, value in values.items():  # the type of nav2's default (a YAML 2000.0 is a batch of 2000)
            kind = type(DEFAULTS[name])
            setattr(self, name, tuple(value) if kind is tuple else kind(value))
        bad = set(self.critics) - set(CRITICS)
        if bad:
            raise ValueError(f"unknown or unsupported critic(s): {', '.join(sorted(bad))}")
        if self.PathAngleCritic_mode != 0:
            raise ValueError("PathAngleCritic_mode: only 0 (forward preference, nav2's default) is implemented")
        if self.sgf_order not in (1, 2):
            self.sgf_order = 2  # nav2: "sgf_order must be 1 or 2, defaulting to 2"
        self.ax_max = abs(self.ax_max)
        self.ax_min = -abs(self.ax_min)  # nav2 flips a positive ax_min
        if int(self.batch_size) < 1 or int(self.time_steps) < 2 or not self.model_dt > 0 or not self.temperature > 0:
            raise ValueError("batch_size >= 1, time_steps >= 2, model_dt > 0 and temperature > 0 are required")


class MPPIController:
    """nav2's MPPI (module docstring): one instance per episode, keeping the control sequence,
    the noise, the smoothing history and the pruned path between steps.

    Every option is a keyword with nav2's name (a critic's ``CostCritic.cost_weight`` is
    ``CostCritic_cost_weight``) and default (:data:`NAV2_PARAMETERS`). ``seed`` seeds the
    instance's numpy Generator (PCG64), the only source of the noise; ``compiled`` (default
    :func:`soadwa_cli.accel.loop_compiled`) makes :meth:`plan` run the numba kernel.
    """

    def __init__(self, *, batch_size=1000, time_steps=56, model_dt=0.05, iteration_count=1, temperature=0.3,
                 gamma=0.015, vx_max=0.5, vx_min=-0.35, wz_max=1.9, ax_max=3.0, ax_min=-3.0, az_max=3.5,
                 vx_std=0.2, wz_std=0.4, retry_attempt_limit=1, open_loop=False, sgf_order=2,
                 regenerate_noises=False, TrajectoryValidator_collision_lookahead_time=2.0, prune_distance=2.0,
                 max_robot_pose_search_dist=1.5, local_costmap_width=3.0, global_costmap_resolution=0.05,
                 inflation_radius=0.7, cost_scaling_factor=3.0, critics=CRITICS,
                 ConstraintCritic_cost_power=1, ConstraintCritic_cost_weight=4.0,
                 CostCritic_cost_power=1, CostCritic_cost_weight=3.81, CostCritic_critical_cost=300.0,
                 CostCritic_near_collision_cost=253, CostCritic_collision_cost=1000000.0,
                 CostCritic_near_goal_distance=1.0, CostCritic_trajectory_point_step=2,
                 GoalCritic_cost_power=1, GoalCritic_cost_weight=5.0, GoalCritic_threshold_to_consider=1.4,
                 GoalAngleCritic_cost_power=1, GoalAngleCritic_cost_weight=3.0,
                 GoalAngleCritic_threshold_to_consider=0.5,
                 PathAlignCritic_cost_power=1, PathAlignCritic_cost_weight=14.0,
                 PathAlignCritic_max_path_occupancy_ratio=0.05, PathAlignCritic_trajectory_point_step=4,
                 PathAlignCritic_threshold_to_consider=0.5, PathAlignCritic_offset_from_furthest=20,
                 PathAlignCritic_use_path_orientations=False,
                 PathFollowCritic_cost_power=1, PathFollowCritic_cost_weight=5.0,
                 PathFollowCritic_offset_from_furthest=5, PathFollowCritic_threshold_to_consider=1.4,
                 PathAngleCritic_cost_power=1, PathAngleCritic_cost_weight=2.0,
                 PathAngleCritic_offset_from_furthest=4, PathAngleCritic_threshold_to_consider=0.5,
                 PathAngleCritic_max_angle_to_furthest=1.0, PathAngleCritic_mode=0,
                 PreferForwardCritic_cost_power=1, PreferForwardCritic_cost_weight=5.0,
                 PreferForwardCritic_threshold_to_consider=0.5, seed: int = 0, compiled: bool | None = None):
        options = {k: v for k, v in locals().items() if k in DEFAULTS}
        self.s = Settings(options)
        self.rng = np.random.Generator(np.random.PCG64(seed))
        self.compiled = loop_compiled() if compiled is None else bool(compiled)
        self.reference_steps = 0  # compiled steps that ran the reference (no single table block)
        self.failures = 0  # steps where nav2 would have thrown NoValidControl (we returned (0, 0))
        self._limits_of = None  # (robot, dt) the limits were set up for
        self._plan_src = None
        self._eps = None

    # ------------------------------------------------------------------ the step

    def plan(self, observation) -> tuple[float, float]:
        """One control step, compiled (the reference where the kernel cannot run it)."""
        return self._step(observation, self.compiled)

    def plan_reference(self, observation) -> tuple[float, float]:
        """One control step in numpy (what the compiled step reproduces)."""
        return self._step(observation, False)

    def _step(self, obs, compiled: bool) -> tuple[float, float]:
        s = self.s
        self._setup(obs)
        lim, dt = self.lim, self._period
        if s.open_loop:
            speed_vx, speed_wz = self._last_cmd
        else:  # Optimizer::prepare: the last command, as far as the robot can follow it in a period
            v, w = float(obs.velocity[0]), float(obs.velocity[1])
            speed_vx = min(max(self._last_cmd[0], v + dt * lim["ax_min"]), v + dt * lim["ax_max"])
            speed_wz = min(max(self._last_cmd[1], w - dt * lim["az_max"]), w + dt * lim["az_max"])
        self._speed = (F32(speed_vx), F32(speed_wz))
        x, y, theta = (float(q) for q in obs.pose[:3])
        self._pose = (F32(x), F32(y), F32(math.remainder(theta, 2 * math.pi)))
        world = (obs.static_clearance, np.asarray(obs.pedestrian_pos, np.float64).reshape(-1, 2),
                 np.asarray(obs.pedestrian_radius, np.float64).reshape(-1), float(obs.robot.radius_m))
        path = self._local_path(obs)
        path["valid"] = mc.point_costs(path["x"][:-1], path["y"][:-1], *world, s.inflation_radius,
                                       self._thresholds) < mc.INSCRIBED
        self._costs = np.zeros(s.batch_size, F32)
        furthest, fail, attempts = -1, False, 0
        while True:
            for _ in range(int(s.iteration_count)):
                self._inter_iteration_constraints()
                furthest, fail, raw = self._iterate(path, world, furthest, fail, compiled)
                self._update_sequence(raw, compiled)
            if not fail and self._trajectory_valid(world, compiled):
                break
            self._reset()  # Optimizer::fallback; the fail flag stays set until the next step, as in nav2
            attempts += 1
            if attempts > s.retry_attempt_limit:  # nav2 throws NoValidControl
                self.failures += 1
                return 0.0, 0.0
        offset = 1 if self._shift else 0
        cmd = (float(self._u[0][offset]), float(self._u[1][offset]))
        self._last_cmd = cmd
        for _ in range(self._shift):  # Optimizer::shiftControlSequence, once per model_dt of the period
            for u in self._u:
                u[:-1] = u[1:].copy()
        return cmd

    def _setup(self, obs) -> None:
        """Limits, shift and noise from the first observation (again if the robot or dt change)."""
        key = (obs.robot, float(obs.dt))
        if self._limits_of == key:
            return
        s, robot = self.s, obs.robot
        self.lim = {"vx_max": min(s.vx_max, robot.max_speed), "vx_min": max(s.vx_min, robot.min_speed),
                    "wz_max": min(s.wz_max, robot.max_yaw_rate), "ax_max": min(s.ax_max, robot.max_accel),
                    "ax_min": max(s.ax_min, -robot.max_accel), "az_max": min(s.az_max, robot.max_yaw_accel)}
        self._period = float(obs.dt)
        ratio = self._period / s.model_dt  # nav2: shift by one when period == model_dt, refuse a longer one
        self._shift = 0 if ratio + 1e-6 < 1.0 else max(1, int(round(ratio)))
        self._thresholds = mc.inflation_thresholds(robot.radius_m, s.inflation_radius, s.cost_scaling_factor)
        self._buckets = mc.inflation_buckets(robot.radius_m, self._thresholds)
        self._limits_of = key
        self._reset()

    def _reset(self) -> None:
        """Optimizer::reset: zero sequence, history, last command and costs; new noise."""
        s = self.s
        self._u = [np.zeros(int(s.time_steps), F32), np.zeros(int(s.time_steps), F32)]
        self._history = np.zeros((4, 2), F32)
        self._last_cmd = (0.0, 0.0)
        self._costs = np.zeros(s.batch_size, F32)
        self._draw_noise()

    def _draw_noise(self) -> None:
        """NoiseGenerator::generateNoisedControls: eps (T, B) float32 ~ N(0, std^2) for vx and wz."""
        shape = (int(self.s.time_steps), int(self.s.batch_size))
        self._eps = (self.rng.standard_normal(shape, dtype=F32) * F32(self.s.vx_std),
                     self.rng.standard_normal(shape, dtype=F32) * F32(self.s.wz_std))

    def _inter_iteration_constraints(self) -> None:
        """applyControlSequenceInterIterationConstraints: u_0 = the speed now (shifted mode), or
        u_0 clamped by the accelerations over the control period from it."""
        u_vx, u_wz = self._u
        if self._shift:
            u_vx[0], u_wz[0] = self._speed
            return
        dt, lim = F32(self._period), self.lim
        u_vx[0] = mc.clamp_by_accel(self._speed[0], u_vx[0], dt * F32(lim["ax_min"]), dt * F32(lim["ax_max"]))
        u_wz[0] = mc.clamp_by_accel(self._speed[1], u_wz[0], -(dt * F32(lim["az_max"])), dt * F32(lim["az_max"]))

    def _dynamics(self) -> np.ndarray:
        """float32 (model_dt, max dvx, min dvx, max dwz) of one model step (MotionModel::predict)."""
        dt = F32(self.s.model_dt)
        return np.array([dt, dt * F32(self.lim["ax_max"]), dt * F32(self.lim["ax_min"]),
                         dt * F32(self.lim["az_max"])], F32)

    # ------------------------------------------------------------------ one iteration

    def _iterate(self, path, world, furthest, fail, compiled):
        """Rollouts, critics and the control cost added to self._costs, the softmax and the
        weighted mean: returns the furthest reached path point (once a step, as nav2 caches it),
        the fail flag and the raw new sequence (u_vx, u_wz)."""
        out = None
        if compiled:
            out = self._iterate_compiled(path, world, furthest, fail)
            if out is None:
                self.reference_steps += 1
        if out is None:
            out = self._iterate_reference(path, world, furthest, fail)
        if self.s.regenerate_noises:  # nav2's noise thread draws the next iteration's noise
            self._draw_noise()
        return out

    def _iterate_reference(self, path, world, furthest, fail):
        s = self.s
        cvx, cwz, vx, x, y, yaw = mc.rollouts(self._u, self._eps, self._speed, self._pose, self._dynamics())
        costs = self._costs
        if not fail:
            if furthest < 0 and self._path_critics_on(path):
                furthest = mc.furthest_reached_point(x, y, path["x"], path["y"], path["cum"])
            fail = self._critics_reference(costs, path, world, self._gates(path, furthest), vx, x, y, yaw)
        costs += mc.control_cost(cvx, self._u[0], s.gamma, s.vx_std)
        if s.wz_std > 0:
            costs += mc.control_cost(cwz, self._u[1], s.gamma, s.wz_std)
        weights = mc.softmax_weights(costs, s.temperature)
        return furthest, fail, (mc.weighted_mean(cvx, weights), mc.weighted_mean(cwz, weights))

    def _active(self, path) -> dict:
        """Which critics apply this step (their switches and local-path-length thresholds)."""
        s, on, length = self.s, set(self.s.critics), path["length"]
        def at_most(name):  # GoalCritic, GoalAngleCritic: skipped when the path is longer
            return name in on and not length > F32(getattr(s, name + "_threshold_to_consider"))

        def at_least(name):  # the path critics and PreferForwardCritic: skipped when it is shorter
            return name in on and not length < F32(getattr(s, name + "_threshold_to_consider"))

        return {"ConstraintCritic": "ConstraintCritic" in on, "CostCritic": "CostCritic" in on,
                "GoalCritic": at_most("GoalCritic"), "GoalAngleCritic": at_most("GoalAngleCritic"),
                "PathAlignCritic": at_least("PathAlignCritic"),
                "PathFollowCritic": at_least("PathFollowCritic") and len(path["x"]) >= 2,
                "PathAngleCritic": at_least("PathAngleCritic"), "PreferForwardCritic": at_least("PreferForwardCritic")}

    def _path_critics_on(self, path) -> bool:
        a = self._active(path)
        return a["PathAlignCritic"] or a["PathFollowCritic"] or a["PathAngleCritic"]

    def _gates(self, path, furthest) -> dict:
        """The critics that apply, and the path points the furthest reached point selects."""
        s, gates = self.s, self._active(path)
        n = len(path["x"])
        if gates["PathAlignCritic"]:
            gates["PathAlignCritic"] = mc.path_align_applies(path["valid"], furthest,
                                                             s.PathAlignCritic_offset_from_furthest,
                                                             s.PathAlignCritic_max_path_occupancy_ratio)
        gates["follow"] = mc.path_follow_target(path["valid"], furthest, s.PathFollowCritic_offset_from_furthest, n) \
            if gates["PathFollowCritic"] else 0
        gates["angle"] = i = min(furthest + s.PathAngleCritic_offset_from_furthest, n - 1)
        if gates["PathAngleCritic"]:  # only when the robot heads more than max_angle_to_furthest off it
            off = mc.pose_point_angle(*self._pose, path["x"][i], path["y"][i])
            gates["PathAngleCritic"] = not F32(off) < F32(s.PathAngleCritic_max_angle_to_furthest)
        gates["near_goal"] = bool(path["length"] < F32(s.CostCritic_near_goal_distance))
        gates["furthest"] = furthest
        return gates

    def _critics_reference(self, costs, path, world, g, vx, x, y, yaw) -> bool:
        """Every critic that applies, in nav2_params.yaml's order; returns CostCritic's fail flag."""
        s, lim = self.s, self.lim
        px, py = path["x"], path["y"]
        if g["ConstraintCritic"]:
            costs += mc.constraint_critic(vx, lim["vx_max"], lim["vx_min"], s.model_dt,
                                          s.ConstraintCritic_cost_weight, s.ConstraintCritic_cost_power)
        if g["CostCritic"]:
            step = int(s.CostCritic_trajectory_point_step)
            pts = mc.point_costs(x[::step], y[::step], *world, s.inflation_radius, self._thresholds)
            add, fail = mc.cost_critic(pts, g["near_goal"], s.CostCritic_near_collision_cost,
                                       s.CostCritic_critical_cost, s.CostCritic_collision_cost,
                                       s.CostCritic_cost_weight, s.CostCritic_cost_power)
            costs += add
            if fail:  # CriticManager stops at the fail flag
                return True
        if g["GoalCritic"]:
            costs += mc.goal_critic(x, y, px[-1], py[-1], s.GoalCritic_cost_weight, s.GoalCritic_cost_power)
        if g["GoalAngleCritic"]:
            costs += mc.goal_angle_critic(yaw, path["yaw"][-1], s.GoalAngleCritic_cost_weight,
                                          s.GoalAngleCritic_cost_power)
        if g["PathAlignCritic"]:
            costs += mc.path_align_critic(x, y, yaw, px, py, path["yaw"], path["cum"], path["valid"], g["furthest"],
                                          s.PathAlignCritic_offset_from_furthest,
                                          s.PathAlignCritic_trajectory_point_step,
                                          s.PathAlignCritic_max_path_occupancy_ratio,
                                          s.PathAlignCritic_use_path_orientations, s.PathAlignCritic_cost_weight,
                                          s.PathAlignCritic_cost_power)
        if g["PathFollowCritic"]:
            i = g["follow"]
            costs += mc.path_follow_critic(x, y, px[i], py[i], s.PathFollowCritic_cost_weight,
                                           s.PathFollowCritic_cost_power)
        if g["PathAngleCritic"]:
            i = g["angle"]
            costs += mc.path_angle_critic(x, y, yaw, px[i], py[i], s.PathAngleCritic_cost_weight,
                                          s.PathAngleCritic_cost_power)
        if g["PreferForwardCritic"]:
            costs += mc.prefer_forward_critic(vx, s.model_dt, s.PreferForwardCritic_cost_weight,
                                              s.PreferForwardCritic_cost_power)
        return False

    def _update_sequence(self, raw, compiled: bool) -> None:
        """Savitzky-Golay smoothing with the history, then the constraints (steps 6 and 7)."""
        s = self.s
        offset = 1 if self._shift else 0
        lim = self.lim
        lims = np.array([lim["vx_min"], lim["vx_max"], lim["wz_max"], lim["ax_min"], lim["ax_max"], lim["az_max"]], F32)
        dt0, dt = F32(self._period), F32(s.model_dt)
        if compiled:
            kernel = self._kernel_module()
            u_vx, u_wz, history = raw[0].copy(), raw[1].copy(), self._history.copy()
            kernel.smooth_and_constrain(u_vx, u_wz, history, mc.sgf_coefficients(s.sgf_order), lims,
                                        self._speed[0], self._speed[1], dt0, dt, bool(self._shift), offset)
        else:
            u_vx, u_wz, history = mc.savitzky_golay(raw[0], raw[1], self._history, s.sgf_order, offset)
            u_vx, u_wz = u_vx.copy(), u_wz.copy()
            mc.apply_constraints(u_vx, u_wz, self._speed, lims, dt0, dt, bool(self._shift))
        self._u, self._history = [u_vx, u_wz], history

    # ------------------------------------------------------------------ path and validation

    def _local_path(self, obs) -> dict:
        """FeasiblePathHandler: the pruned local path as float32 x, y, yaw, its integrated
        distances (float32, in order) and its length (float32)."""
        s = self.s
        src = obs.global_path
        if src is None:
            if self._plan_src is None:
                self._set_plan(np.array([np.asarray(obs.pose[:2], float), np.asarray(obs.goal, float)]), "straight")
        elif self._plan_src is not src and not (isinstance(self._plan_src, np.ndarray)
                                                and self._plan_src.shape == np.shape(src)
                                                and np.array_equal(self._plan_src, src)):
            pts = np.asarray(src, float).reshape(-1, 2)
            if np.hypot(*(pts[-1] - np.asarray(obs.goal, float))) > 1e-3:
                pts = np.vstack([pts, np.asarray(obs.goal, float)])
            self._set_plan(pts, src)
        plan, yaws = self._plan[self._start:], self._plan_yaw[self._start:]
        rx, ry = float(obs.pose[0]), float(obs.pose[1])
        cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(plan, axis=0).T))])
        upper = max(int(np.searchsorted(cum, s.max_robot_pose_search_dist, side="right")), 1)
        closest = int(np.argmin(np.hypot(plan[:upper, 0] - rx, plan[:upper, 1] - ry)))
        if len(plan) > 1 and closest == len(plan) - 1:
            closest -= 1  # keep two poses for the end-of-path direction
        end = int(np.searchsorted(cum - cum[closest], s.prune_distance, side="right"))
        local, local_yaw = plan[closest:end], yaws[closest:end]
        rel = local - np.array([rx, ry]) + s.local_costmap_width / 2  # in the rolling window's frame
        outside = np.nonzero(~((rel >= 0) & (rel < s.local_costmap_width)).all(axis=1))[0]
        if len(outside):
            local, local_yaw = local[:outside[0]], local_yaw[:outside[0]]
        if len(local) < 2:  # nav2 refuses an empty local plan; we keep the next two poses
            local, local_yaw = plan[closest:closest + 2], yaws[closest:closest + 2]
        self._start += closest
        px, py = local[:, 0].astype(F32), local[:, 1].astype(F32)
        dx, dy = np.diff(px), np.diff(py)
        cum32 = np.concatenate([[F32(0)], np.cumsum(np.sqrt(dx * dx + dy * dy), dtype=F32)]).astype(F32)
        return {"x": px, "y": py, "yaw": local_yaw.astype(F32), "cum": cum32,
                "length": F32(np.hypot(*np.diff(local, axis=0).T).sum())}

    def _set_plan(self, points: np.ndarray, src) -> None:
        """A new global plan (nav2's setPlan): resampled, its pruning restarted."""
        self._plan = resample(points, self.s.global_costmap_resolution)
        d = np.diff(self._plan, axis=0)
        yaw = np.arctan2(d[:, 1], d[:, 0])
        self._plan_yaw = np.concatenate([yaw, yaw[-1:]])
        self._plan_src = src
        self._start = 0

    def _trajectory_valid(self, world, compiled: bool) -> bool:
        """DefaultOptimalTrajectoryValidator: no inscribed or lethal point on the optimal
        trajectory (the sequence integrated as velocities) within collision_lookahead_time."""
        s = self.s
        n = min(int(F32(s.TrajectoryValidator_collision_lookahead_time) / F32(s.model_dt)), int(s.time_steps))
        if n <= 0:
            return True
        if compiled:
            x, y = self._kernel_module().integrate_sequence(self._u[0], self._u[1], *self._pose, F32(s.model_dt))
        else:
            x, y, _ = mc.integrate(self._u[0][:, None], self._u[1][:, None], self._pose, F32(s.model_dt))
            x, y = x[:, 0], y[:, 0]
        costs = mc.point_costs(x[:n], y[:n], *world, s.inflation_radius, self._thresholds)
        return bool((costs < mc.INSCRIBED).all())

    # ------------------------------------------------------------------ compiled

    def _kernel_module(self):
        from soadwa_cli.local_planning import mppi_kernel

        return mppi_kernel

    def _iterate_compiled(self, path, world, furthest, fail):
        """:meth:`_iterate_reference` in the kernel, or None where it cannot run it (the field is
        not a DistanceField, or the rollouts do not fall into one table block)."""
        field, ped_pos, ped_rad, radius = world
        if not isinstance(field, DistanceField):
            return None
        k, s = self._kernel_module(), self.s
        T, B = int(s.time_steps), int(s.batch_size)
        if getattr(self, "_buffers", None) is None or self._buffers[0].shape != (T, B):
            self._buffers = tuple(np.empty((T, B), F32) for _ in range(4))
        vx, x, y, yaw = self._buffers
        want = furthest < 0 and not fail and self._path_critics_on(path)
        box = k.rollouts(self._u[0], self._u[1], self._eps[0], self._eps[1], self._speed[0], self._speed[1],
                         *self._pose, self._dynamics(), field.tiled, want, path["x"], path["y"], path["cum"],
                         vx, x, y, yaw)
        if want:
            furthest = int(box[4])
        pad = 2 * field.h  # a dense field's block is its whole table, whatever the box
        block = field.block(box[0] - pad, box[1] + pad, box[2] - pad, box[3] + pad)
        if block is None:
            return None
        table, row0, col0 = block
        g = self._gates(path, furthest)
        inv_w, above, inside = self._buckets
        flags, fp, dp = k.pack(s, self.lim, g, path, fail, radius, s.inflation_radius, inv_w)
        u_vx, u_wz = np.empty(T, F32), np.empty(T, F32)
        status = k.score(self._costs, self._eps[0], self._eps[1], vx, x, y, yaw, self._u[0], self._u[1], flags, fp, dp,
                         table, row0, col0, float(field.x0), float(field.y0), float(field.inv_h), field.shape[0],
                         field.shape[1], np.ascontiguousarray(ped_pos), np.ascontiguousarray(ped_rad),
                         above, inside, path["x"], path["y"], path["yaw"], path["cum"],
                         np.ascontiguousarray(path["valid"], np.bool_), u_vx, u_wz)
        return furthest, status == 1 or fail, (u_vx, u_wz)


def resample(points: np.ndarray, spacing: float) -> np.ndarray:
    """Poses every `spacing` metres along a polyline, its last point included."""
    pts = np.asarray(points, float).reshape(-1, 2)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    keep = np.concatenate([[True], seg > 1e-12])
    pts, cum = pts[keep], np.concatenate([[0.0], np.cumsum(seg[seg > 1e-12])])
    if len(pts) < 2:
        return np.vstack([pts, pts])
    s = np.arange(0.0, cum[-1], spacing)
    if cum[-1] - s[-1] < spacing * 1e-6:
        s = s[:-1]
    s = np.concatenate([s, [cum[-1]]])
    return np.column_stack([np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])])


def warm_up() -> None:
    """Compile (or load from numba's cache) the MPPI kernels: three compiled steps of a small
    batch on a 4 x 4 m map with a wall and a pedestrian, through the same wrappers as real runs
    (for soadwa_cli.warmup; probe: ``mppi_kernel.score``)."""
    from types import SimpleNamespace

    from soadwa_cli.grids.grid import GridMap
    from soadwa_cli.robot import RobotConfig

    occ = np.zeros((40, 40), bool)
    occ[10:30, 25] = True
    field = DistanceField(GridMap(occ, 0.1, (0.05, 0.05)), occ)
    ctrl = MPPIController(batch_size=16, compiled=True)
    path = np.column_stack([np.linspace(0.5, 3.5, 61), np.full(61, 2.0)])
    for step in range(3):
        ctrl.plan(SimpleNamespace(dt=0.1, pose=np.array([0.5 + 0.05 * step, 2.0, 0.0]), velocity=np.array([0.05, 0.0]),
                                  robot=RobotConfig(), static_clearance=field, pedestrian_pos=np.array([[2.0, 2.5]]),
                                  pedestrian_vel=np.zeros((1, 2)), pedestrian_radius=np.array([0.3]),
                                  goal=np.array([3.5, 2.0]), global_path=path))
