"""Position control of the robots (Sect. IV-B): PID in the world frame plus feedforward (11).

F_i = m_i (g e3 + Kp e_i + Kd de_i/dt + Ki int e_i) + F_ff,i, mapped to (alpha, beta, f_z) by the
closed form of (13) at the current yaw, then to nu by (10), saturated; nu3 drives yaw to zero
(compiled: ``_kernels.pid_to_inputs``; tests check it against ``aerotow.vehicle.mapping``; its
pure-Python twin ``_twins.pid_to_inputs`` gives the same numbers without loading numba).
F_ff,i is the force robot i must add to carry its cable at the target configuration (the cable
pulls the robot toward the payload with lambda_i along -u_i). The controller is a pure function
of its explicit state (integrators), vectorised over robots.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np

from aerotow.vehicle.params import QuadrotorParams


@dataclass(frozen=True)
class PIDGains:
    """Gains of the position PID, per world axis (x, y, z), as accelerations per unit error.

    The law multiplies them by the robot's mass (``position_control``), so one set of gains
    serves robots of any mass. Anti-windup is by clamping: besides ``i_rate`` and ``i_limit``,
    the integrals stop growing toward the saturation while the command saturates
    (``_kernels.pid_to_inputs``); they are frozen while the reference moves
    (``position_control``'s ``integrate``).

    Attributes:
        kp: (3,) proportional gains, 1/s^2 (m/s^2 per m of error).
        kd: (3,) derivative gains on the velocity error, 1/s.
        ki: (3,) integral gains, 1/s^3.
        yaw: nu3 per rad of yaw (the yaw input is yaw * this, saturated to [-1, 1]).
        i_limit: bound on each axis's integral, m s (ki i_limit is the largest steady force per
            kilogram the integrators can supply: 2.4 m/s^2 horizontally by default, a steady wind
            of 1.2 N on a 0.5 kg robot).
        max_acc: bound on the feedback acceleration's norm, m/s^2 (a large step does not ask for
            more than the vehicle can give; avoidance and reference accelerations are added
            after).
        i_rate: the error each integral integrates is clamped to +-i_rate, m (it grows by at most
            i_rate m s per second: the large errors after a fault or a push do not wind it up, a
            steady offset of any size is still integrated away).
    """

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
    """The controller's explicit state, so that ``position_control`` is a pure function.

    Attributes:
        integral: (n, 3) integrated position error per robot, world frame, m s (empty, (0, 3):
            a fresh start; the first update makes it (n, 3) zeros).
    """

    integral: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))


class Reference(NamedTuple):
    """What the robots are asked to do at one control update. Each field broadcasts to (n, 3).

    Attributes:
        target: (n, 3) target positions, world frame, m.
        velocity: (n, 3) velocity of a moving target, m/s (None: zero).
        acceleration: (n, 3) acceleration of a moving target, m/s^2, fed forward (None: zero).
        feedforward: (n, 3) force each robot adds to carry its cable, N (the paper's F_ff, (11);
            None: zero).
    """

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
    compiled: bool = True,
) -> tuple[np.ndarray, ControllerState, np.ndarray]:
    """One control update for n robots: the paper's PID plus feedforward (Sect. IV-B, (11)).

    F_i = m_i (g e3 + Kp e_i + Kd de_i/dt + Ki int e_i) + F_ff,i, then the closed-form attitude
    and thrust at the current yaw (``aerotow.vehicle.force_to_attitude``) and the saturated
    inputs (``aerotow.vehicle.inputs_from_attitude``). Compiled; a pure function of its explicit
    state.

    Args:
        params: the vehicle (mass kg, tilt limits rad, f_max N).
        gains: the PID gains.
        state: the integrators from the previous update (``ControllerState()`` to start).
        position: (n, 3) position estimates, world frame, m.
        velocity: (n, 3) velocity estimates, world frame, m/s.
        yaw: (n,) current yaw, rad.
        reference: target, its velocity and acceleration (the derivative acts on the velocity
            error and the reference acceleration is fed forward) and the cable feedforward.
        dt: time since the last update, s.
        gravity: g, m/s^2.
        extra_acceleration: (n, 3) acceleration added to the PID's, m/s^2 (e.g. collision
            avoidance, ``repulsion``); None: zero.
        integrate: False freezes the integrators (while the reference moves, so the lag during a
            move does not wind them up).
        compiled: the compiled law (numba); False: its pure-Python twin, the same numbers bit
            for bit without loading numba (a third of a second; for short runs,
            ``aerotow.sim.kernels``).

    Returns:
        nu: (n, 4) the paper's inputs (nu1..nu3 in [-1, 1], nu4 in [0, 1]), dimensionless.
        state: the new controller state.
        F: (n, 3) commanded force, world frame, N (the feedback part bounded by
            ``gains.max_acc``, F_z floored at 1e-3 N; before the inputs' saturation).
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
    if compiled:
        from aerotow.control._kernels import pid_to_inputs
    else:
        from aerotow.control._twins import pid_to_inputs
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
