"""Step 3 of the timing (``aerotow.plan.timing``): the trajectory evaluated and checked.

``_evaluate`` samples the legs back to back at a time scale: states and their derivatives, the
wrench of the model (dynamic: m (a + g) and I omega_dot + omega x I omega; quasi-static: the
weight), the cable forces and the robots that follow from them, the robots' speeds,
accelerations and thrust by finite differences; ``_passes`` checks every sample against the
limits and Q_M, ``_fastest`` finds the largest time scale that passes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aerotow.plan.forces import Geometry, geometry
from aerotow.plan.smoothing import _Leg, _smoothstep
from aerotow.plan.timelaw import LAW_GRID
from aerotow.statics.nullspace import dynamic_wrench, static_wrench


def _euler_rates_to_body(ang: np.ndarray, dang: np.ndarray) -> np.ndarray:
    """Body angular velocity (k, 3) of R = Rz(yaw) Ry(pitch) Rx(roll) from the angles and their
    rates (k, 3)."""
    r, p = ang[:, 0], ang[:, 1]
    dr, dp, dy = dang[:, 0], dang[:, 1], dang[:, 2]
    return np.stack(
        [
            dr - np.sin(p) * dy,
            np.cos(r) * dp + np.sin(r) * np.cos(p) * dy,
            -np.sin(r) * dp + np.cos(r) * np.cos(p) * dy,
        ],
        axis=1,
    )


@dataclass(frozen=True)
class _Eval:
    t: np.ndarray
    states: np.ndarray
    wrench: np.ndarray
    acc: np.ndarray
    g: object
    vel: np.ndarray
    racc: np.ndarray
    thrust: np.ndarray
    leg: np.ndarray  # (K,) leg index of each sample
    u: np.ndarray  # (K,) path parameter of each sample


def _evaluate(
    checker, legs, laws, lam: float, dt: float, model: str, compiled: bool = True
) -> _Eval:
    """The whole trajectory at time scale lam on a grid of step dt (legs back to back).
    compiled: the wrench, the robots and their finite differences by the compiled kernels
    (``aerotow.plan._evaluate_kernel``, the numpy route's arithmetic in its order: the same
    bits); False: by numpy (``aerotow.statics.nullspace``), the tests' reference."""
    from aerotow.model.pose import rotation_from_euler

    team = checker.team
    S, Sd, Sdd, LU = [], [], [], []
    for j, (leg, (law, T0)) in enumerate(zip(legs, laws, strict=True)):
        # u_lam(t) = u(lam t)
        t = np.linspace(0.0, T0 / lam, max(2, round(T0 / lam / dt) + 1))
        x = np.minimum(lam * t, T0)
        ul = np.clip(law(x), 0.0, leg.U)
        du, ddu = lam * law(x, 1), lam * lam * law(x, 2)
        ul[0], ul[-1] = 0.0, leg.U
        du[0] = du[-1] = ddu[0] = ddu[-1] = 0.0
        X, X1, X2 = leg.spline(ul), leg.spline(ul, 1), leg.spline(ul, 2)
        S.append(X)
        Sd.append(X1 * du[:, None])
        Sdd.append(X2 * du[:, None] ** 2 + X1 * ddu[:, None])
        LU.append(np.stack([np.full(len(ul), float(j)), ul], axis=1))
        if len(S) > 1:  # drop the repeated junction sample
            S[-1], Sd[-1], Sdd[-1], LU[-1] = S[-1][1:], Sd[-1][1:], Sdd[-1][1:], LU[-1][1:]
    states, vel_s, acc_s = np.concatenate(S), np.concatenate(Sd), np.concatenate(Sdd)
    t = dt * np.arange(len(states))
    R = rotation_from_euler(states[:, 3], states[:, 4], states[:, 5])
    mr = np.array([r.mass for r in team.robots])
    if compiled:
        from aerotow._aot import load

        ek = load("aerotow.plan._evaluate_kernel")

        if model == "dynamic":
            om = _euler_rates_to_body(states[:, 3:6], vel_s[:, 3:6])
            pl = team.payload
            w = ek.dynamic_wrench(
                R, np.ascontiguousarray(acc_s[:, :3]), np.ascontiguousarray(om), dt,
                float(pl.mass), float(team.gravity), np.ascontiguousarray(pl.inertia, dtype=float),
            )  # fmt: skip
        else:
            w = np.ascontiguousarray(static_wrench(checker.fm, R))
        c = checker.consts
        robots, att, tens, fw, v, a, thrust = ek.robots_and_rates(
            states, R, w, dt, c[0], c[1], c[2], c[4], float(checker.fm.weight), mr,
            float(team.gravity),
        )  # fmt: skip
        g = Geometry(robots, att, tens, fw, states[:, :3], R)
    else:
        if model == "dynamic":
            om = _euler_rates_to_body(states[:, 3:6], vel_s[:, 3:6])
            dom = np.gradient(om, dt, axis=0)
            w = dynamic_wrench(team, R, acc_s[:, :3], om, dom)
        else:
            w = static_wrench(checker.fm, R)
        g = geometry(checker, states, w)
        v = np.gradient(g.robots, dt, axis=0)
        a = np.gradient(v, dt, axis=0)
        v[0] = v[-1] = a[0] = a[-1] = 0.0
        thrust = np.linalg.norm(
            mr[None, :, None] * (a + [0.0, 0.0, team.gravity]) + g.forces, axis=2
        )
    lu = np.concatenate(LU)
    return _Eval(t, states, w, acc_s[:, :3], g, v, a, thrust, lu[:, 0].astype(int), lu[:, 1])


def _passes(checker, ev: _Eval, v_max: float, a_max: float) -> bool:
    """Every sample within the limits (the cheap tests first; Q_M only if they pass)."""
    if np.linalg.norm(ev.vel, axis=2).max() > v_max:
        return False
    if np.linalg.norm(ev.racc, axis=2).max() > a_max or ev.thrust.max() > checker.f_max:
        return False
    return bool((checker.codes(ev.states, ev.wrench) == 0).all())


MIN_SCALE = 1.0 / 64


def _fastest(checker, legs, laws, dt, model, v_max, a_max):
    """(evaluation, lambda) at the largest time scale in [MIN_SCALE, 1] that passes (bisection
    to 2%), or (None, 0) when even MIN_SCALE fails."""
    lo, hi, best = MIN_SCALE, 1.0, None
    ev = _evaluate(checker, legs, laws, lo, dt, model)
    if not _passes(checker, ev, v_max, a_max):
        return None, 0.0
    best = ev
    while hi - lo > 0.02 * hi:
        mid = np.sqrt(lo * hi) if hi / lo > 4 else 0.5 * (lo + hi)
        e = _evaluate(checker, legs, laws, mid, dt, model)
        if _passes(checker, e, v_max, a_max):
            lo, best = mid, e
        else:
            hi = mid
    return best, lo


FIXED_POINT = 1

TAPER = 40.0  # resolution steps at each end of a leg where the dynamic offset is tapered


def _dynamic_robots(checker, ev: _Eval, legs: list[_Leg]) -> list[np.ndarray]:
    """The robots of evaluation ev resampled on each leg's LAW_GRID of u, (LAW_GRID, n, 3)."""
    out = []
    for j, leg in enumerate(legs):
        sel = ev.leg == j
        u, q = ev.u[sel], ev.g.robots[sel]
        u, idx = np.unique(u, return_index=True)
        q = q[idx]
        grid = np.linspace(0.0, leg.U, LAW_GRID)
        flat = q.reshape(len(u), -1)
        res = np.stack([np.interp(grid, u, flat[:, c]) for c in range(flat.shape[1])], axis=1)
        res = res.reshape(LAW_GRID, *q.shape[1:])
        # near a leg's ends the swing offset grows while u hardly moves (dq/du would blow up):
        # taper the offset from the quasi-static robots to zero there
        static = geometry(checker, leg.spline(grid)).robots
        w = _smoothstep(np.minimum(grid, leg.U - grid) / max(min(TAPER, 0.5 * leg.U), 1e-9))
        out.append(static + w[:, None, None] * (res - static))
    return out
