"""Position control of the robots (Sect. IV-B): PID in the world frame plus feedforward (11).

F_i = m_i (g e3 + Kp e_i + Kd de_i/dt + Ki int e_i) + F_ff,i, mapped to (alpha, beta, f_z) by the
closed form of (13) at the current yaw, then to nu by (10), saturated; nu3 drives yaw to zero
(compiled: ``_kernels.pid_to_inputs``; tests check it against ``aerotow.vehicle.mapping``).
F_ff,i is the force robot i must add to carry its cable at the target configuration (the cable
pulls the robot toward the payload with lambda_i along -u_i). The controller is a pure function
of its explicit state (integrators), vectorised over robots.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np

from aerotow.control._kernels import pid_to_inputs
from aerotow.vehicle.params import QuadrotorParams


@dataclass(frozen=True)
class PIDGains:
    """Per-axis gains (x, y, z): kp 1/s^2, kd 1/s, ki 1/s^3 (accelerations per metre of error).
    yaw: nu3 per rad of yaw. i_limit: bound on each integral, m s (ki i_limit is the largest
    steady force per kilogram the integrators can supply: 2.4 m/s^2 horizontally by default, a
    steady wind of 1.2 N on a 0.5 kg robot). max_acc: bound on the feedback acceleration's norm,
    m/s^2 (a large step does not ask for more than the vehicle can give; avoidance and reference
    accelerations are added after). i_rate: the error each integral integrates is clamped to
    +-i_rate, m (it grows by at most i_rate m s per second: the large errors after a fault or a
    push do not wind it up, a steady offset of any size is still integrated away). Anti-windup
    is by clamping: besides i_rate and i_limit, the integrals stop growing toward the
    saturation while the command saturates (``_kernels.pid_to_inputs``); they are frozen while
    the reference moves (``position_control``'s ``integrate``)."""

    kp: tuple[float, float, float] = (3.0, 3.0, 4.0)
    kd: tuple[float, float, float] = (3.0, 3.0, 3.5)
    ki: tuple[float, float, float] = (0.6, 0.6, 1.0)
    yaw: float = 1.5
    i_limit: float = 4.0
    max_acc: float = 4.0
    i_rate: float = 0.15

    @cached_property
    def packed(self) -> np.ndarray:
        """(13,) kp, kd, ki, yaw, i_limit, max_acc, i_rate: the compiled law's parameters."""
        return np.array(
            [*self.kp, *self.kd, *self.ki, self.yaw, self.i_limit, self.max_acc, self.i_rate],
            dtype=float,
        )


@dataclass(frozen=True)
class ControllerState:
    """integral: (n, 3) integrated position error, m s."""

    integral: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))


class Reference(NamedTuple):
    """What the robots are asked to do: target (n, 3) m; velocity (n, 3) m/s and acceleration
    (n, 3) m/s^2 of a moving target (zero if None); feedforward (n, 3) N, the force each robot adds
    to carry its cable (zero if None). Each broadcasts to (n, 3)."""

    target: np.ndarray
    velocity: np.ndarray | None = None
    acceleration: np.ndarray | None = None
    feedforward: np.ndarray | None = None


def position_control(
    params: QuadrotorParams,
    gains: PIDGains,
    state: ControllerState,
    position: np.ndarray,
    velocity: np.ndarray,
    yaw: np.ndarray,
    reference: Reference,
    *,
    dt: float,
    gravity: float,
    extra_acceleration: np.ndarray | None = None,
    integrate: bool = True,
) -> tuple[np.ndarray, ControllerState, np.ndarray]:
    """One control update for n robots.

    position, velocity: (n, 3) estimates, m and m/s. yaw: (n,) rad. reference: target, its
    velocity and acceleration (the derivative acts on the velocity error and the reference
    acceleration is fed forward) and the cable feedforward. dt: s since the last update.
    gravity: m/s^2. extra_acceleration: (n, 3) m/s^2 added to the PID's (e.g. collision
    avoidance). integrate: False freezes the integrators (while the reference moves, so the lag
    during a move does not wind them up). Returns (nu (n, 4), new state, F (n, 3) N).
    """
    target, target_velocity, target_acceleration, feedforward = reference
    position = np.asarray(position, dtype=float)
    m = position.shape[0]
    integral = state.integral if state.integral.shape == (m, 3) else np.zeros((m, 3))
    zero = np.zeros((m, 3))

    def rows(x):
        if x is None:
            return zero
        x = np.asarray(x, dtype=float)
        return x if x.shape == (m, 3) else np.broadcast_to(x, (m, 3))

    yaw = np.asarray(yaw, dtype=float)
    nu, integral, F = pid_to_inputs(
        position,
        rows(velocity),
        yaw if yaw.shape == (m,) else np.broadcast_to(yaw, (m,)),
        rows(target),
        rows(target_velocity),
        rows(target_acceleration),
        rows(extra_acceleration),
        rows(feedforward),
        integral,
        gains.packed,
        bool(integrate),
        float(dt),
        np.array([params.mass, gravity, params.alpha_max, params.beta_max, params.f_max]),
    )
    return nu, ControllerState(integral), F
