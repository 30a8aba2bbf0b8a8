"""Position control of the robots (Sect. IV-B): PID in the world frame plus feedforward (11).

F_i = m_i (g e3 + Kp e_i + Kd de_i/dt + Ki int e_i) + F_ff,i, mapped to (alpha, beta, f_z) by the
closed form of (13) at the current yaw, then to nu by (10), saturated; nu3 drives yaw to zero.
F_ff,i is the force robot i must add to carry its cable at the target configuration (the cable
pulls the robot toward the payload with lambda_i along -u_i). The controller is a pure function
of its explicit state (integrators), vectorised over robots.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from aerotow.vehicle.mapping import force_to_attitude, inputs_from_attitude
from aerotow.vehicle.params import QuadrotorParams


@dataclass(frozen=True)
class PIDGains:
    """Per-axis gains (x, y, z): kp 1/s^2, kd 1/s, ki 1/s^3 (accelerations per metre of error).
    yaw: nu3 per rad of yaw. i_limit: bound on each integral, m s. i_zone: the integral only
    accumulates while that axis's error is below this, m (no wind-up during large moves).
    max_acc: bound on the feedback acceleration's norm, m/s^2 (a large step does not ask for
    more than the vehicle can give; avoidance and reference accelerations are added after)."""

    kp: tuple[float, float, float] = (3.0, 3.0, 4.0)
    kd: tuple[float, float, float] = (3.0, 3.0, 3.5)
    ki: tuple[float, float, float] = (0.6, 0.6, 1.0)
    yaw: float = 1.5
    i_limit: float = 1.5
    i_zone: float = 0.25
    max_acc: float = 4.0


@dataclass(frozen=True)
class ControllerState:
    """integral: (n, 3) integrated position error, m s."""

    integral: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))


def position_control(
    params: QuadrotorParams,
    gains: PIDGains,
    state: ControllerState,
    position: np.ndarray,
    velocity: np.ndarray,
    yaw: np.ndarray,
    target: np.ndarray,
    feedforward: np.ndarray,
    dt: float,
    gravity: float,
    extra_acceleration: np.ndarray | None = None,
    target_velocity: np.ndarray | None = None,
    target_acceleration: np.ndarray | None = None,
    integrate: bool = True,
) -> tuple[np.ndarray, ControllerState, np.ndarray]:
    """One control update for n robots.

    position, velocity: (n, 3) estimates, m and m/s. yaw: (n,) rad. target: (n, 3) m.
    feedforward: (n, 3) N. dt: s since the last update. extra_acceleration: (n, 3) m/s^2 added to the
    PID's (e.g. collision avoidance). target_velocity, target_acceleration: (n, 3) of a moving
    reference (zero if omitted): the derivative acts on the velocity error and the reference
    acceleration is fed forward. integrate: False freezes the integrators (while the reference
    moves, so the lag during a move does not wind them up). Returns (nu (n, 4), new state, F (n, 3) N).
    """
    err = target - position
    integral = state.integral if state.integral.shape == err.shape else np.zeros_like(err)
    near = (np.abs(err) < gains.i_zone) & integrate
    integral = np.clip(integral + np.where(near, err, 0.0) * dt, -gains.i_limit, gains.i_limit)
    v_ref = 0.0 if target_velocity is None else target_velocity
    a_ref = 0.0 if target_acceleration is None else target_acceleration
    acc = (
        np.asarray(gains.kp) * err
        + np.asarray(gains.kd) * (v_ref - velocity)
        + np.asarray(gains.ki) * integral
    )
    # bound the feedback part only: the reference and avoidance accelerations are added after
    norm = np.linalg.norm(acc, axis=1, keepdims=True)
    acc = (
        np.where(norm > gains.max_acc, acc * (gains.max_acc / np.maximum(norm, 1e-300)), acc)
        + a_ref
    )
    if extra_acceleration is not None:
        acc = acc + extra_acceleration
    F = params.mass * (acc + np.array([0.0, 0.0, gravity])) + feedforward
    F[:, 2] = np.maximum(F[:, 2], 1e-3)  # thrust points up: (13) needs F_z > 0
    alpha, beta, fz = force_to_attitude(F, yaw)
    nu3 = np.clip(gains.yaw * yaw, -1.0, 1.0)
    return inputs_from_attitude(alpha, beta, nu3, fz, params), ControllerState(integral), F
