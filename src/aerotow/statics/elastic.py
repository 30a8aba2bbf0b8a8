"""Elastic statics: where a payload rests on cables that stretch, for robots held at given points.

The rigid statics (``wrench``) hold the payload at a pose where every cable is exactly at its
length l_i and solve for the tensions. Real cables (and the simulator's, ``aerotow.sim.mjcf``)
are springs of stiffness EA / l_i while taut: carrying T_i they are longer by T_i l_i / EA, so the
payload rests a few millimetres lower than the rigid pose. A run that starts "at rest in
equilibrium" must start there, with every cable already stretched, or every cable starts slack
and the payload drops onto them (a snap of nearly twice the hold tension).

``elastic_rest`` solves the six equations of force and moment balance for the payload pose with
the tensions T_i = EA / l_i max(0, |q_i - p_i| - l_i), by damped Newton steps from a pose (the
rigid one), with the analytic stiffness (elastic plus geometric) as the Jacobian.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aerotow.errors import AerotowError
from aerotow.model import Pose, Team
from aerotow.model.pose import rotation_from_rotvec


@dataclass(frozen=True)
class ElasticRest:
    """pose: the payload's rest pose; tensions: (n,) N; directions: (n, 3) unit vectors from
    attachment point to robot; stretch: (n,) m, how much longer than l_i each cable is;
    residual: |force| + |moment| imbalance at the solution, N (and N m)."""

    pose: Pose
    tensions: np.ndarray
    directions: np.ndarray
    stretch: np.ndarray
    residual: float

    @property
    def cable_forces(self) -> np.ndarray:
        """(n, 3) N: the force each cable pulls its robot with (toward the payload), negated:
        the force a robot must add to carry its cable, as the controller's feedforward."""
        return self.tensions[:, None] * self.directions


def _balance(team: Team, robots: np.ndarray, r: np.ndarray, R: np.ndarray):
    """Force and moment imbalance (6,), the tensions, directions, stretch and the (6, 6)
    stiffness of the imbalance in (dr, dtheta) (dtheta a small world rotation)."""
    p = team.payload
    b = (p.attachments - p.com) @ R.T
    e = robots - (r + b)  # from attachment point to robot
    dist = np.linalg.norm(e, axis=1)
    u = e / dist[:, None]
    k = team.cable_stiffness / team.cable_lengths
    stretch = dist - team.cable_lengths
    taut = stretch > 0
    T = np.where(taut, k * stretch, 0.0)
    f = T[:, None] * u
    res = np.concatenate(
        [f.sum(axis=0) + [0.0, 0.0, -p.mass * team.gravity], np.cross(b, f).sum(axis=0)]
    )
    # d(attachment) = dr + dtheta x b; d(e) = -(dr + dtheta x b); per cable the force's
    # derivative with respect to e is K_i = k u u^T + (T / dist) (I - u u^T) while taut
    J = np.zeros((6, 6))
    eye = np.eye(3)
    for i in np.flatnonzero(taut):
        uu = np.outer(u[i], u[i])
        Ki = k[i] * uu + T[i] / dist[i] * (eye - uu)
        Bx = np.array([[0, -b[i, 2], b[i, 1]], [b[i, 2], 0, -b[i, 0]], [-b[i, 1], b[i, 0], 0]])
        # de/dr = -I, de/dtheta = +[b]x  (since d(theta x b) = -[b]x dtheta)
        dfd = np.concatenate([-Ki, Ki @ Bx], axis=1)  # (3, 6)
        J[:3] += dfd
        fx = np.array([[0, -f[i, 2], f[i, 1]], [f[i, 2], 0, -f[i, 0]], [-f[i, 1], f[i, 0], 0]])
        # moment b x f: d(b) = dtheta x b = -[b]x dtheta; d(b x f) = db x f + b x df
        J[3:] += Bx @ dfd
        J[3:, 3:] += fx @ Bx  # -[f]x db = -[f]x(-[b]x) dtheta
    return res, T, u, stretch, J


def elastic_rest(
    team: Team, robots: np.ndarray, pose: Pose, iterations: int = 60, tol: float = 1e-11
) -> ElasticRest:
    """The payload's rest pose near ``pose`` for robots held at ``robots`` (n, 3) m on cables of
    stiffness ``team.cable_stiffness`` / l_i (``pose``: the rigid statics' pose, or any pose
    from which the rest is reached by Newton steps).

    A rotation the cables do not resist (about a single cable, or about the line through two
    attachment points of two cables) is left where ``pose`` has it: the steps are the
    minimum-norm solutions. Raises ``AerotowError`` when no rest is found (robots that cannot
    hold the payload)."""
    robots = np.asarray(robots, dtype=float)
    r, R = pose.position.astype(float).copy(), pose.rotation.astype(float).copy()
    # a first step that stretches every cable by the rigid tensions' amount: from an exactly
    # rigid pose the tensions are zero and the geometric stiffness vanishes
    scale = team.weight
    for _ in range(iterations):
        res, T, u, stretch, J = _balance(team, robots, r, R)
        err = float(np.abs(res).max())
        if err < tol * max(scale, 1.0):
            break
        if not np.any(stretch > 0):
            # every cable slack: the payload falls straight down (toward the taut set)
            r = r + [0.0, 0.0, -float(min(team.cable_lengths.min(), 0.01))]
            continue
        step = -np.linalg.lstsq(J, res, rcond=1e-10)[0]
        # damp: no step longer than a centimetre or a tenth of a radian
        s = max(np.abs(step[:3]).max() / 0.01, np.abs(step[3:]).max() / 0.1, 1.0)
        r = r + step[:3] / s
        R = rotation_from_rotvec(step[3:] / s) @ R
    res, T, u, stretch, _ = _balance(team, robots, r, R)
    resid = float(np.linalg.norm(res[:3]) + np.linalg.norm(res[3:]))
    if resid > 1e-6 * max(scale, 1.0):
        raise AerotowError(
            f"robots = {np.round(robots, 4).tolist()}: no elastic rest of the payload near the "
            f"pose (imbalance {resid:.2e} N after {iterations} Newton steps)"
        )
    return ElasticRest(Pose(r, R), T, u, stretch, resid)


def restretch(team: Team, robots: np.ndarray, pose: Pose, stretch: np.ndarray) -> Pose:
    """The pose nearest ``pose`` (minimum-norm Gauss-Newton in (dr, dtheta)) at which cable i is
    ``l_i + stretch_i`` long: a payload released from an offset with every cable already
    carrying its rest tension. robots: (n, 3) m; stretch: (n,) m."""
    a = team.payload.attachments - team.payload.com
    want = team.cable_lengths + np.asarray(stretch, dtype=float)
    r, R = pose.position.copy(), pose.rotation.copy()
    for _ in range(50):
        b = a @ R.T
        e = r + b - robots
        dist = np.linalg.norm(e, axis=1)
        g = dist - want
        if np.abs(g).max() < 1e-13:
            break
        u = e / dist[:, None]
        Jg = np.concatenate([u, np.cross(b, u)], axis=1)
        step = -np.linalg.pinv(Jg) @ g
        r = r + step[:3]
        R = rotation_from_rotvec(step[3:]) @ R
    return Pose(r, R)
