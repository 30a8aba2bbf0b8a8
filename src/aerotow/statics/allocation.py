"""General-n inverse problem by tension allocation (a convex program).

Unknowns are the cable force vectors T_i (world, N) that the cables exert on the payload at the
desired pose. Constraints:

* equilibrium: sum_i T_i = m g e3 and sum_i (p_i - r) x T_i = 0 (moments about C);
* cone of directions: |T_i,xy| <= tan(max_angle) T_i,z (angle of cable i from the vertical);
* upper bound: |T_i| <= lambda_max (a second-order cone);
* lower bound: u_i . T_i >= lambda_min with u_i a unit vector. Because |T_i| >= u_i . T_i this
  implies |T_i| >= lambda_min. The first solve uses u_i = e3; if a lower bound is active the
  problem is solved again with u_i along the first solution's cables, which tightens the
  (conservative, convex) inner approximation of the non-convex set |T_i| >= lambda_min;
* for a flat payload, each cable leaves on the robots' side of the attachment plane (n . T_i >= 0).

Objective (documented choice): ``"sum_squares"`` minimises sum_i |T_i|^2, the smallest total load
in the least-squares sense, which for free cables is the Moore-Penrose solution; ``"max_tension"``
minimises the largest tension. Robots are then placed along the cables: q_i = p_i + l_i T_i/|T_i|.

Solver: Clarabel through cvxpy (interior point, tolerances tightened to 1e-10). When the request is
infeasible, an elastic version with one slack per bound and cable says which bound binds.
"""

from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from aerotow.errors import AerotowError, InfeasibleError, fail, require_finite
from aerotow.model.pose import Pose
from aerotow.model.team import Team
from aerotow.statics.wrench import equilibrium_residual

OBJECTIVES = ("sum_squares", "max_tension")
_SOLVER_OPTS = {"tol_gap_abs": 1e-11, "tol_gap_rel": 1e-11, "tol_feas": 1e-11, "max_iter": 200}


@dataclass(frozen=True)
class Allocation:
    """Result of ``allocate``.

    forces: (n, 3) cable forces on the payload, world, N. tensions: (n,) N.
    robots: (n, 3) and attachments: (n, 3) world positions, m. residual: relative to m g.
    objective: the objective's value (N^2 for sum_squares, N for max_tension).
    """

    forces: np.ndarray
    tensions: np.ndarray
    robots: np.ndarray
    attachments: np.ndarray
    residual: float
    objective: float


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def _check_bounds(team: Team, lambda_min: float, lambda_max: float | None, max_angle: float) -> None:
    lmin = float(require_finite("lambda_min", lambda_min))
    if lmin <= 0:
        fail("lambda_min", lmin, "must be positive (N); a cable at zero tension is slack")
    if lambda_max is not None:
        lmax = float(require_finite("lambda_max", lambda_max))
        if lmax <= lmin:
            fail("lambda_max", lmax, f"must exceed lambda_min = {lmin:.6g} N")
        if team.n * lmax < team.weight:
            fail("lambda_max", lmax, f"{team.n} cables at most this strong cannot carry the weight "
                 f"m g = {team.weight:.6g} N")
    ang = float(require_finite("max_angle", max_angle))
    if not 0 < ang < np.pi / 2:
        fail("max_angle", ang, "must be in (0, pi/2) rad from the vertical")


def allocate(
    team: Team,
    pose: Pose,
    *,
    lambda_min: float | None = None,
    lambda_max: float | None = None,
    max_angle: float = np.pi / 3,
    objective: str = "sum_squares",
) -> Allocation:
    """Cable forces and robot positions that hold ``team.payload`` at ``pose``, for any n >= 3.

    lambda_min: N, default 1% of m g. lambda_max: N or None (no upper bound). max_angle: rad from
    the vertical. Raises InfeasibleError naming the bound that cannot be met.
    """
    if objective not in OBJECTIVES:
        fail("objective", objective, f"must be one of {', '.join(OBJECTIVES)}")
    if team.n < 3:
        fail("payload.attachments", team.n, "tension allocation needs at least 3 cables")
    lmin = 0.01 * team.weight if lambda_min is None else lambda_min
    _check_bounds(team, lmin, lambda_max, max_angle)
    att = pose.to_world(team.payload.attachments, team.payload.com)
    arms = att - pose.position
    normal_w = pose.rotation @ team.payload.normal
    flat = team.payload.n == 3 or _is_flat(team)
    u = np.tile([0.0, 0.0, 1.0], (team.n, 1))
    forces, value = _solve(team, arms, u, normal_w if flat else None, lmin, lambda_max, max_angle,
                           objective)
    if forces is None:
        _diagnose(team, arms, u, normal_w if flat else None, lmin, lambda_max, max_angle)
    tens = np.linalg.norm(forces, axis=1)
    if np.any(np.einsum("ij,ij->i", forces, u) <= lmin * (1 + 1e-6)):
        # A lower bound is active: tighten the inner approximation along the actual cables.
        u2 = forces / tens[:, None]
        f2, v2 = _solve(team, arms, u2, normal_w if flat else None, lmin, lambda_max, max_angle,
                        objective)
        if f2 is not None and v2 <= value + 1e-9:
            forces, value = f2, v2
            tens = np.linalg.norm(forces, axis=1)
    robots = att + team.cable_lengths[:, None] * forces / tens[:, None]
    res = float(equilibrium_residual(robots, att, pose.position, team.payload.mass, team.gravity, tens))
    return Allocation(forces, tens, robots, att, res, float(value))


def _is_flat(team: Team) -> bool:
    from aerotow.model.payload import attachment_plane

    return attachment_plane(team.payload.attachments)[2] <= 1e-9


def _constraints(team, T, arms, u, normal_w, lmin, lmax, max_angle, slack=None):
    s_min, s_max, s_ang = slack if slack is not None else (0, 0, 0)
    idx = lambda s, i: s if np.isscalar(s) else s[i]  # noqa: E731
    cons = [cp.sum(T, axis=0) == np.array([0.0, 0.0, team.weight])]
    cons.append(sum(_skew(arms[i]) @ T[i] for i in range(team.n)) == 0)
    tan = np.tan(max_angle)
    for i in range(team.n):
        cons.append(u[i] @ T[i] >= lmin - idx(s_min, i))
        cons.append(cp.norm(T[i, :2]) <= tan * T[i, 2] + idx(s_ang, i))
        if lmax is not None:
            cons.append(cp.norm(T[i]) <= lmax + idx(s_max, i))
        if normal_w is not None:
            cons.append(normal_w @ T[i] >= 0)
    return cons


def _solve(team, arms, u, normal_w, lmin, lmax, max_angle, objective):
    T = cp.Variable((team.n, 3))
    cons = _constraints(team, T, arms, u, normal_w, lmin, lmax, max_angle)
    if objective == "sum_squares":
        obj = cp.Minimize(cp.sum_squares(T))
    else:
        t = cp.Variable()
        cons += [cp.norm(T[i]) <= t for i in range(team.n)]
        obj = cp.Minimize(t)
    prob = cp.Problem(obj, cons)
    try:
        prob.solve(solver=cp.CLARABEL, **_SOLVER_OPTS)
    except cp.SolverError as err:
        raise AerotowError(f"allocation: the conic solver failed: {err}") from None
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        return None, None
    return np.array(T.value), float(prob.value)


def _diagnose(team, arms, u, normal_w, lmin, lmax, max_angle) -> None:
    n = team.n
    T = cp.Variable((n, 3))
    s_min, s_max, s_ang = cp.Variable(n, nonneg=True), cp.Variable(n, nonneg=True), cp.Variable(n, nonneg=True)
    cons = _constraints(team, T, arms, u, normal_w, lmin, lmax, max_angle, (s_min, s_max, s_ang))
    w = team.weight
    prob = cp.Problem(cp.Minimize((cp.sum(s_min) + cp.sum(s_max) + cp.sum(s_ang)) / w), cons)
    prob.solve(solver=cp.CLARABEL, **_SOLVER_OPTS)
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise InfeasibleError("allocation: equilibrium itself is infeasible at this pose "
                              "(attachment points degenerate)")
    sm, sx, sa = (np.maximum(np.array(v.value), 0) for v in (s_min, s_max, s_ang))
    worst = max(("lambda_min", sm), ("lambda_max", sx), ("max_angle", sa), key=lambda kv: kv[1].max())
    name, s = worst
    i = int(np.argmax(s))
    if name == "lambda_min":
        need = lmin - s[i]
        if need <= 0:
            raise InfeasibleError(
                f"lambda_min = {lmin:.6g} N cannot be met: at this pose cable {i} would have to push "
                "(no positive tensions hold the payload here)")
        raise InfeasibleError(
            f"lambda_min = {lmin:.6g} N cannot be met: at this pose the vertical load share of cable "
            f"{i} is at most {need:.6g} N (the lower bound acts on the vertical component)")
    if name == "lambda_max":
        raise InfeasibleError(
            f"lambda_max = {lmax:.6g} N cannot be met: at this pose cable {i} needs at least "
            f"{lmax + s[i]:.6g} N")
    raise InfeasibleError(
        f"max_angle = {max_angle:.6g} rad cannot be met: cable {i} would have to lean further from "
        "the vertical to hold the payload at this pose")
