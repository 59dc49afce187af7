"""The robot: a disc with unicycle kinematics and velocity / acceleration limits (SPEC 2, 4.1).

    x_{k+1} = x_k + v dt cos(theta_k),   y_{k+1} = y_k + v dt sin(theta_k),   theta_{k+1} = theta_k + omega dt

with (v, omega) held constant over each step dt.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class RobotConfig:
    """Disc robot limits. The defaults describe a small indoor differential-drive base."""

    radius_m: float = field(default=0.3, metadata={"min": 0.0})
    min_speed: float = field(default=0.0, metadata={"min": 0.0})  # no reversing
    max_speed: float = field(default=1.0, metadata={"min": 0.01})  # m/s
    max_yaw_rate: float = field(default=2.0, metadata={"min": 0.01})  # rad/s
    max_accel: float = field(default=1.0, metadata={"min": 0.01})  # m/s^2
    max_yaw_accel: float = field(default=4.0, metadata={"min": 0.01})  # rad/s^2

    def __post_init__(self) -> None:
        if self.min_speed > self.max_speed:
            raise ValueError("min_speed must not exceed max_speed")


@dataclass(frozen=True)
class RobotState:
    x: float
    y: float
    theta: float
    v: float = 0.0
    omega: float = 0.0


def step(state: RobotState, v: float, omega: float, dt: float) -> RobotState:
    """One unicycle step with (v, omega) held for dt (the same Euler rule as the rollouts)."""
    return RobotState(state.x + v * dt * np.cos(state.theta), state.y + v * dt * np.sin(state.theta),
                      state.theta + omega * dt, v, omega)


def heading_cos_sin(heading: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of float32 headings, computed in float64 and rounded to float32: the same bits
    on every CPU numpy dispatches to (its float32 SIMD cos / sin differ by an ulp between AVX-512
    and the baseline; its float64 ones did not, over 240 000 values each)."""
    h = heading.astype(np.float64)
    return np.cos(h).astype(np.float32), np.sin(h).astype(np.float32)


def rollout_time_major(x: float, y: float, theta: float, v: np.ndarray, omega: np.ndarray, dt: float,
                       steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Trajectories of every (v_i, omega_j) pair over `steps` steps, all at once.

    Returns x, y of shape (steps, len(v), len(omega)) (the poses after steps 1..steps) and the
    final headings, shape (len(omega),). The heading depends on omega only, so its cosines are
    computed once per omega and shared by all speeds. Time is the leading axis so that the
    per-rollout minima over time are element-wise minima of contiguous slices (fast), and
    positions are float32 (sub-millimetre over any map here) to halve the memory traffic.
    """
    f32 = np.float32
    heading = np.multiply.outer(np.arange(steps, dtype=f32) * f32(dt), omega.astype(f32))  # (K, nw), used in step k
    heading += f32(theta)
    cum_cos, cum_sin = heading_cos_sin(heading)
    np.cumsum(cum_cos, axis=0, out=cum_cos)
    np.cumsum(cum_sin, axis=0, out=cum_sin)
    step_len = (v * dt).astype(f32)[None, :, None]
    xs = cum_cos[:, None, :] * step_len
    xs += f32(x)
    ys = cum_sin[:, None, :] * step_len
    ys += f32(y)
    return xs, ys, theta + omega * dt * steps


def rollout(x: float, y: float, theta: float, v: np.ndarray, omega: np.ndarray, dt: float,
            steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """As :func:`rollout_time_major`, with x, y of shape (len(v), len(omega), steps)."""
    xs, ys, end_theta = rollout_time_major(x, y, theta, v, omega, dt, steps)
    return np.moveaxis(xs, 0, -1), np.moveaxis(ys, 0, -1), end_theta
