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
* for a flat payload, each cable leaves on the robots' side of the attachment plane (n . T_i >= 0,
  the paper's assumption 4).

Objective (documented choice): ``"sum_squares"`` minimises sum_i |T_i|^2, the smallest total load
in the least-squares sense, which for free cables is the Moore-Penrose solution; ``"max_tension"``
minimises the largest tension. Robots are then placed along the cables: q_i = p_i + l_i T_i/|T_i|.

Solver: Clarabel through cvxpy (interior point, tolerances tightened to 1e-10). When the request is
infeasible, an elastic version with one slack per bound and cable says which bound binds.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from aerotow.errors import AerotowError, InfeasibleError, fail, require_finite
from aerotow.model.pose import Pose, skew
from aerotow.model.team import Team
from aerotow.statics.wrench import equilibrium_residual

OBJECTIVES = ("sum_squares", "max_tension")
_SOLVER_OPTS = {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10, "max_iter": 200}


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


def _check_bounds(
    team: Team, lambda_min: float, lambda_max: float | None, max_angle: float
) -> None:
    lmin = float(require_finite("lambda_min", lambda_min))
    if lmin <= 0:
        fail("lambda_min", lmin, "must be positive (N); a cable at zero tension is slack")
    if lambda_max is not None:
        lmax = float(require_finite("lambda_max", lambda_max))
        if lmax <= lmin:
            fail("lambda_max", lmax, f"must exceed lambda_min = {lmin:.6g} N")
        if team.n * lmax < team.weight:
            # a well-formed bound no configuration can meet: infeasible, not bad input
            fail(
                "lambda_max",
                lmax,
                f"{team.n} cables at most this strong cannot carry the weight "
                f"m g = {team.weight:.6g} N",
                InfeasibleError,
            )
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
    min_separation: float | None = None,
) -> Allocation:
    """Cable forces and robot positions that hold ``team.payload`` at ``pose``, for any n >= 3.

    lambda_min: N, default 1% of m g. lambda_max: N or None (no upper bound). max_angle: rad from
    the vertical. min_separation: m; the robots' separation is not convex in the forces, so
    when the convex program's robots are closer, ``spread`` moves the solution along the null
    space of the wrench map (the same wrench, other internal forces) until they are apart.
    Raises InfeasibleError naming the bound that cannot be met.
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
    forces, value = _solve(
        team, arms, u, normal_w if flat else None, lmin, lambda_max, max_angle, objective
    )
    if forces is None:
        _diagnose(team, arms, u, normal_w if flat else None, lmin, lambda_max, max_angle)
    tens = np.linalg.norm(forces, axis=1)
    if np.any(np.einsum("ij,ij->i", forces, u) <= lmin * (1 + 1e-6)):
        # A lower bound is active: tighten the inner approximation along the actual cables.
        u2 = forces / tens[:, None]
        f2, v2 = _solve(
            team, arms, u2, normal_w if flat else None, lmin, lambda_max, max_angle, objective
        )
        if f2 is not None and v2 <= value + 1e-9:
            forces, value = f2, v2
            tens = np.linalg.norm(forces, axis=1)
    robots = att + team.cable_lengths[:, None] * forces / tens[:, None]
    if min_separation is not None and _min_sep(robots) <= min_separation:
        forces = spread(team, pose, forces, lmin, lambda_max, max_angle, float(min_separation))
        tens = np.linalg.norm(forces, axis=1)
        robots = att + team.cable_lengths[:, None] * forces / tens[:, None]
        value = float(np.sum(tens**2)) if objective == "sum_squares" else float(tens.max())
    res = float(
        equilibrium_residual(robots, att, pose.position, team.payload.mass, team.gravity, tens)
    )
    return Allocation(forces, tens, robots, att, res, float(value))


def _min_sep(q: np.ndarray) -> float:
    d = np.linalg.norm(q[:, None] - q[None], axis=-1) + 1e12 * np.eye(len(q))
    return float(d.min())


def spread(
    team: Team,
    pose: Pose,
    forces: np.ndarray,
    lambda_min: float,
    lambda_max: float | None,
    max_angle: float,
    min_separation: float,
) -> np.ndarray:
    """World cable forces (n, 3) balancing the same wrench as ``forces`` with the robots more
    than ``min_separation`` apart: the smallest sum of squared tensions over the free
    coordinates z of ``aerotow.statics.nullspace`` (SLSQP, from the given forces and from
    splayed formations), subject to the separation, the tension bounds, the cone angle and the
    robots' side of the plane. Raises InfeasibleError when no start reaches a valid point."""
    from scipy.optimize import minimize

    from aerotow.statics.nullspace import force_map

    fm = force_map(team)
    R = pose.rotation
    att = pose.to_world(team.payload.attachments, team.payload.com)
    fb0 = forces @ R  # body
    w = fm.A @ fb0.reshape(-1)
    base = (fm.pinv @ w).reshape(-1, 3)
    nrm = team.payload.normal
    cos_a = np.cos(max_angle)
    L = team.cable_lengths
    iu = np.triu_indices(team.n, 1)
    d2 = (min_separation * (1 + 1e-6)) ** 2

    def fw(z):
        return (base + fm.weight * (fm.null @ z).reshape(-1, 3)) @ R.T

    def robots(z):
        f = fw(z)
        return att + L[:, None] * f / np.linalg.norm(f, axis=1, keepdims=True)

    def cons(z):
        f = fw(z)
        t = np.linalg.norm(f, axis=1)
        q = att + L[:, None] * f / t[:, None]
        d = q[:, None] - q[None]
        sep = np.einsum("ijk,ijk->ij", d, d)[iu] - d2
        out = [sep, t - lambda_min * (1 + 1e-6), f[:, 2] - cos_a * t, (f @ R) @ nrm - 1e-9 * t]
        if lambda_max is not None:
            out.append(lambda_max - t)
        return np.concatenate(out)

    def cost(z):
        return float(np.sum(fw(z) ** 2)) / fm.weight**2

    rel = fm.arms - fm.arms.mean(axis=0)
    out_dir = rel - np.outer(rel @ nrm, nrm)
    out_dir /= np.maximum(np.linalg.norm(out_dir, axis=1, keepdims=True), 1e-12)
    starts = [fb0.reshape(-1) @ fm.null / fm.weight]
    for phi in (0.3, 0.5, 0.7, 0.9):
        f = (fm.weight / team.n / np.cos(phi)) * (np.cos(phi) * nrm + np.sin(phi) * out_dir)
        starts.append(f.reshape(-1) @ fm.null / fm.weight)
    best = None
    for z0 in starts:
        r = minimize(cost, z0, method="SLSQP", constraints=[{"type": "ineq", "fun": cons}],
                     options={"maxiter": 300, "ftol": 1e-12})  # fmt: skip
        if cons(r.x).min() >= -1e-9 and (best is None or cost(r.x) < cost(best)):
            best = r.x
    if best is None:
        raise InfeasibleError(
            f"min_separation = {min_separation:.6g} m cannot be met together with the tension "
            f"bounds and max_angle = {max_angle:.6g} rad at this pose (robots "
            f"{_closest(robots(starts[0]))} are {_min_sep(robots(starts[0])):.4g} m apart in the "
            "least-squares allocation)"
        )
    return fw(best)


def _closest(q: np.ndarray) -> str:
    d = np.linalg.norm(q[:, None] - q[None], axis=-1) + 1e12 * np.eye(len(q))
    i, j = np.unravel_index(np.argmin(d), d.shape)
    return f"{min(i, j)} and {max(i, j)}"


def _is_flat(team: Team) -> bool:
    from aerotow.model.payload import attachment_plane

    return attachment_plane(team.payload.attachments)[2] <= 1e-9


def _constraints(team, T, arms, u, normal_w, lmin, lmax, max_angle, slack=None):
    """Constraint list; ``slack`` maps a bound family to an (n,) nonnegative slack variable."""
    import cvxpy as cp  # imported on use: it takes about a second

    slack = slack or {}
    zero = np.zeros(team.n)
    s_min, s_max, s_ang, s_side = (
        slack.get(k, zero) for k in ("lambda_min", "lambda_max", "max_angle", "side")
    )
    cons = [cp.sum(T, axis=0) == np.array([0.0, 0.0, team.weight])]
    cons.append(sum(skew(arms[i]) @ T[i] for i in range(team.n)) == 0)
    tan = np.tan(max_angle)
    for i in range(team.n):
        cons.append(u[i] @ T[i] >= lmin - s_min[i])
        cons.append(cp.norm(T[i, :2]) <= tan * T[i, 2] + s_ang[i])
        if lmax is not None:
            cons.append(cp.norm(T[i]) <= lmax + s_max[i])
        if normal_w is not None:
            cons.append(normal_w @ T[i] >= -s_side[i])
    return cons


def _solve(team, arms, u, normal_w, lmin, lmax, max_angle, objective):
    import cvxpy as cp  # imported on use: it takes about a second

    T = cp.Variable((team.n, 3))
    cons = _constraints(team, T, arms, u, normal_w, lmin, lmax, max_angle)
    if objective == "sum_squares":
        obj = cp.Minimize(cp.sum_squares(T))
    else:
        t = cp.Variable()
        cons += [cp.norm(T[i]) <= t for i in range(team.n)]
        obj = cp.Minimize(t)
    prob = cp.Problem(obj, cons)
    with warnings.catch_warnings():
        # "inaccurate" solutions are judged below by their own equilibrium residual instead
        warnings.simplefilter("ignore", UserWarning)
        try:
            prob.solve(solver=cp.CLARABEL, **_SOLVER_OPTS)
        except cp.SolverError as err:
            raise AerotowError(f"allocation: the conic solver failed: {err}") from None
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        return None, None
    forces = np.array(T.value)
    net = np.concatenate(
        [forces.sum(axis=0) - [0.0, 0.0, team.weight], np.cross(arms, forces).sum(axis=0)]
    )
    if np.linalg.norm(net) > 1e-9 * team.weight:
        raise AerotowError(
            f"allocation: the conic solver stopped at an inaccurate point "
            f"(status {prob.status}, residual {np.linalg.norm(net) / team.weight:.1e})"
        )
    return forces, float(prob.value)


def _feasible(team, arms, u, normal_w, lmin, lmax, max_angle) -> bool:
    import cvxpy as cp  # imported on use: it takes about a second

    T = cp.Variable((team.n, 3))
    prob = cp.Problem(
        cp.Minimize(0), _constraints(team, T, arms, u, normal_w, lmin, lmax, max_angle)
    )
    prob.solve(solver=cp.CLARABEL, **_SOLVER_OPTS)
    return prob.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)


def _diagnose(team, arms, u, normal_w, lmin, lmax, max_angle) -> None:
    """Name the bound that makes the request infeasible, then raise InfeasibleError.

    A bound family binds when relaxing it alone makes the request feasible. Its smallest
    violation per cable (an elastic program with slack on that family only) gives the numbers.
    """
    import cvxpy as cp  # imported on use: it takes about a second

    relaxed = {
        "lambda_max": (lmin, None, max_angle, normal_w),
        "max_angle": (lmin, lmax, 0.999 * np.pi / 2, normal_w),
        "lambda_min": (1e-12 * team.weight, lmax, max_angle, normal_w),
        "side": (lmin, lmax, max_angle, None),
    }
    families = [
        f
        for f in relaxed
        if not (f == "lambda_max" and lmax is None) and not (f == "side" and normal_w is None)
    ]
    binding = [
        f
        for f in families
        if _feasible(team, arms, u, relaxed[f][3], relaxed[f][0], relaxed[f][1], relaxed[f][2])
    ]
    pick = binding or families
    n = team.n
    T = cp.Variable((n, 3))
    slacks = {f: cp.Variable(n, nonneg=True) for f in pick}
    cons = _constraints(team, T, arms, u, normal_w, lmin, lmax, max_angle, slacks)
    prob = cp.Problem(cp.Minimize(sum(cp.sum(v) for v in slacks.values()) / team.weight), cons)
    prob.solve(solver=cp.CLARABEL, **_SOLVER_OPTS)
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise InfeasibleError(
            "allocation: equilibrium itself is infeasible at this pose "
            "(attachment points degenerate)"
        )
    values = {f: np.maximum(np.array(v.value), 0) for f, v in slacks.items()}
    name = max(values, key=lambda f: values[f].max())
    s = values[name]
    i = int(np.argmax(s))
    also = [f for f in binding if f != name]
    tail = f" (relaxing {' or '.join(also)} instead would also work)" if also else ""
    if not binding:
        tail = " (no single bound is to blame: several conflict)"
    if name == "lambda_min":
        need = lmin - s[i]
        if need <= 0:
            raise InfeasibleError(
                f"lambda_min = {lmin:.6g} N cannot be met: at this pose cable {i} would have to push "
                f"(no positive tensions hold the payload here){tail}"
            )
        raise InfeasibleError(
            f"lambda_min = {lmin:.6g} N cannot be met: the closest allocation leaves cable {i} with a "
            f"vertical load share of {need:.6g} N (the lower bound acts on the vertical component)"
            f"{tail}"
        )
    if name == "lambda_max":
        raise InfeasibleError(
            f"lambda_max = {lmax:.6g} N cannot be met: at this pose cable {i} needs at least "
            f"{lmax + s[i]:.6g} N{tail}"
        )
    if name == "side":
        raise InfeasibleError(
            f"pose: cable {i} would have to pull from below the attachment plane (robots must stay on "
            f"one side of the payload, assumption 4 of the paper); try a smaller tilt{tail}"
        )
    raise InfeasibleError(
        f"max_angle = {max_angle:.6g} rad cannot be met: cable {i} would have to lean further from "
        f"the vertical to hold the payload at this pose{tail}"
    )
