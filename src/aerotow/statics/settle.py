"""Where the payload comes to rest from a given pose, for robots held still: the paper's energy
minimisation (min m g z_C subject to |p_i - q_i| <= l_i, SLSQP), polished on the taut set by the
direct problem's Newton iteration. One local answer, where ``direct.equilibria`` gives them all."""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

from aerotow.errors import AerotowError
from aerotow.model.pose import Pose
from aerotow.model.team import Team
from aerotow.statics.equilibrium import Equilibrium, check_robots, length_scale, make_equilibrium
from aerotow.statics.taut_set import TOL, newton_batch


def settle(team: Team, robots: np.ndarray, initial: Pose, max_iter: int = 500) -> Equilibrium:
    """Where the payload comes to rest from ``initial``: the paper's energy minimisation.

    min m g z_C over the pose s.t. |p_i - q_i| <= l_i (rigid payload), by SLSQP from ``initial``,
    then Newton on the cables found taut (within 1e-6 m of their length). One local answer,
    where ``equilibria`` gives them all.

    Args:
        team: the team.
        robots: (n, 3) robot positions held still, world frame, m.
        initial: the pose to start from.
        max_iter: most SLSQP iterations.

    Returns:
        rest: a local minimum; not necessarily valid for cables if the optimiser stops at a
            saddle (check ``valid``).

    Raises:
        AerotowError: bad ``robots`` (as ``equilibria``), or the minimisation did not converge.
    """
    q = check_robots(team, robots)
    a = team.payload.attachments - team.payload.com
    L = team.cable_lengths
    R0 = initial.rotation
    Ls = length_scale(team)

    def pose_of(x):
        return x[:3], Rotation.from_rotvec(x[3:] / Ls).as_matrix() @ R0

    def cons(x):
        r, R = pose_of(x)
        d = q - (r + a @ R.T)
        return (L**2 - np.einsum("ij,ij->i", d, d)) / (2 * L)

    x0 = np.concatenate([initial.position, np.zeros(3)])
    res = minimize(
        lambda x: x[2],
        x0,
        method="SLSQP",
        constraints=[{"type": "ineq", "fun": cons}],
        options={"maxiter": max_iter, "ftol": 1e-14},
    )
    if not res.success and res.status != 8:
        raise AerotowError(f"settle: the energy minimisation did not converge ({res.message})")
    r, R = pose_of(res.x)
    slack = cons(res.x)
    taut = np.flatnonzero(slack < 1e-6)
    if taut.size >= 2:
        # polish on the taut set: exact equilibrium of the active constraints
        a_c = np.ascontiguousarray(a)
        p = r + a @ R.T
        u = (q[taut] - p[taut]) / L[taut, None]
        Wt = np.concatenate([u, np.cross(p[taut] - r, u)], axis=1).T
        lam0 = np.linalg.lstsq(Wt, np.array([0, 0, team.weight, 0, 0, 0.0]), rcond=None)[0]
        rr, RR, lam, _, ok = newton_batch(
            r[None].copy(),
            R[None].copy(),
            lam0[None].copy(),
            a_c,
            np.ascontiguousarray(q),
            L.copy(),
            taut.astype(np.int64),
            team.weight,
            Ls,
            TOL,
            60,
            np.zeros((0, 12)),
        )
        if ok[0]:
            return make_equilibrium(team, q, rr[0], RR[0], lam[0], taut)
    lam = np.array([team.weight]) if taut.size == 1 else np.zeros(taut.size)
    return make_equilibrium(team, q, r, R, lam, taut)
