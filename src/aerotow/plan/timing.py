"""Timing a geometric path for any team: a payload trajectory smooth to its fourth derivative,
the cable forces that carry its motion, and the robots that follow from them.

Two models (``timing.model``):

- ``dynamic`` (default): the cables supply the wrench the moving payload needs,
  w = (R^T m (a + g e3), I omega_dot + omega x I omega) in the body frame, so the forces are
  f = A^+ w + m g N z and the robots sit one cable length along them (the system is flat in the
  payload pose and z: Sreenath and Kumar, RSS 2013); the robots' accelerations then involve the
  payload's fourth derivative, which the smoothing below keeps continuous.
- ``quasi-static``: the forces hold the payload as if at rest (w = (R^T m g e3, 0)) and the
  motion is kept slow relative to the payload's swing: a pendulum of natural frequency omega
  driven by an acceleration a lags by about a / omega^2, so the robots' acceleration bound is
  min(a_max, quasi_static_m omega_min^2), omega_min the smallest natural frequency along the path.

Steps, per leg between the mission's waypoints (the robots stop at each):

1. Geometry: the polyline, resampled uniformly in u (a step of u moves no coordinate more than
   its checking resolution), is convolved along u with a quintic B-spline kernel (C4) of
   half-width H state-resolution steps (odd reflection at the ends keeps them exact), and
   interpolated by a quintic spline; every sample is checked by the compiled validator, and H is
   halved until it is valid. Where no H > 0 is valid, the leg falls back to its polyline, flown
   edge by edge with a stop at every corner: straight edges the planner checked, so the path never
   leaves Q_M.
2. Time law: toppra parameterises the quasi-static robot coordinates (and u) under per-axis
   bounds v / sqrt(3), a / sqrt(3) (``margin`` of the limits); its u(t) (constant acceleration
   pieces) is then convolved in time with a quintic B-spline kernel of width ``smooth_s``, which
   gives a C4 rest-to-rest u(t) whose speeds and accelerations are averages of toppra's.
3. Check and scale: the trajectory is evaluated at 5x the plan rate; the robots (from the
   forces of the model) must keep every sample in Q_M (the validator with the sample's wrench:
   tensions, the plane side, separation, room, obstacles with the planned margin, stability),
   their speeds (finite differences) <= v_max, accelerations <= a_max and thrust
   |m_r (q_dd + g e3) + f_i| <= f_max. The largest time scale lambda in (0, 1] (u(lambda t),
   found by bisection) that passes is kept.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from aerotow.errors import AerotowError
from aerotow.plan.forces import ForceChecker, frequencies, geometry
from aerotow.statics.nullspace import dynamic_wrench, static_wrench

OVERSAMPLE = 5


@dataclass(frozen=True)
class TimedPlan:
    """t: (k,) s; states: (k, 3n); robots, velocities, accelerations: (k, n, 3) m, m/s, m/s^2;
    tensions: (k, n) N; forces: (k, n, 3) world N; attachments: (k, n, 3) m; rotation:
    (k, 3, 3); wrenches: (k, 6) body N, N m; payload_acceleration: (k, 3) m/s^2; thrust: (k, n)
    N; fmin_hz: (k,) smallest natural frequency of the all-taut rest (nan: rigid); a_bound: the
    robots' acceleration bound given to toppra, m/s^2; blend: the smallest smoothing half-width
    kept (state-resolution steps; 0: a polyline leg); scale: the time scale lambda kept."""

    t: np.ndarray
    states: np.ndarray
    robots: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    tensions: np.ndarray
    forces: np.ndarray
    attachments: np.ndarray
    rotation: np.ndarray
    wrenches: np.ndarray
    payload_acceleration: np.ndarray
    thrust: np.ndarray
    fmin_hz: np.ndarray
    a_bound: float
    blend: float
    scale: float
    model: str


def _kernel(width: int) -> np.ndarray:
    """Quintic B-spline weights over ``width`` samples (odd), summing to 1."""
    from scipy.interpolate import BSpline

    b = BSpline.basis_element(np.linspace(-3.0, 3.0, 7), extrapolate=False)
    x = np.linspace(-3.0, 3.0, width + 2)[1:-1]
    k = np.nan_to_num(b(x))
    return k / k.sum()


def _uniform(W: np.ndarray, res: np.ndarray, h: float = 0.5) -> np.ndarray:
    """The polyline W (k, d) resampled at uniform steps of h in u (u = sum of the largest
    coordinate step / resolution)."""
    seg = np.max(np.abs(np.diff(W, axis=0)) / res, axis=1)
    u = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(2, int(np.ceil(u[-1] / h)) + 1)
    grid = np.linspace(0.0, u[-1], n)
    return np.stack([np.interp(grid, u, W[:, j]) for j in range(W.shape[1])], axis=1)


def _smoothed(P: np.ndarray, half: int) -> np.ndarray:
    """P (m, d) uniform samples convolved with a quintic B-spline of half-width ``half``
    samples; odd reflection about both ends keeps them (and straight runs) exact."""
    if half < 1:
        return P
    pad = min(half, len(P) - 1)
    left = 2 * P[0] - P[1 : pad + 1][::-1]
    right = 2 * P[-1] - P[-pad - 1 : -1][::-1]
    X = np.concatenate([left, P, right])
    k = _kernel(2 * pad + 1)
    out = np.stack([np.convolve(X[:, j], k, mode="valid") for j in range(P.shape[1])], axis=1)
    out[0], out[-1] = P[0], P[-1]
    return out


@dataclass(frozen=True)
class _Leg:
    spline: object  # u -> state (quintic), u in [0, U]
    U: float
    half: float


LEVELS = (256, 128, 64, 32, 16, 8, 4)  # smoothing half-widths, samples of 0.5 resolution steps


def _smoothstep(f: np.ndarray) -> np.ndarray:
    """C4 step from 0 to 1 on [0, 1] (degree 9)."""
    f = np.clip(f, 0.0, 1.0)
    return f**5 * (126 - 420 * f + 540 * f**2 - 315 * f**3 + 70 * f**4)


def _blend(Xs: list[np.ndarray], w: np.ndarray) -> np.ndarray:
    """Samples blended between smoothing levels: w (m,) in [0, len(Xs) - 1], C4 in w."""
    j0 = np.clip(np.floor(w).astype(int), 0, len(Xs) - 2)
    f = _smoothstep(w - j0)[:, None]
    X = np.stack(Xs)  # (J, m, d)
    idx = np.arange(len(w))
    return (1 - f) * X[j0, idx] + f * X[j0 + 1, idx]


def _smooth_leg(checker: ForceChecker, W: np.ndarray, h: float = 0.5) -> list[_Leg]:
    """One smooth leg through W (k, d), or a leg per edge (straight, rest to rest).

    The polyline is smoothed at every half-width of ``LEVELS``; each sample takes the widest
    level valid within twice its half-width around it, that choice is smoothed from above
    (never wider than allowed) and the levels are blended with a C4 step, so corners in open
    space are rounded widely and those in narrow passages tightly."""
    from scipy.interpolate import make_interp_spline
    from scipy.ndimage import maximum_filter1d

    if len(W) <= 2:
        return _polyline_legs(checker, W)
    P = _uniform(W, checker.resolution, h)
    Xs = [_smoothed(P, half) for half in LEVELS]
    allowed = np.full(len(P), len(LEVELS) - 1, dtype=float)
    for j in range(len(LEVELS) - 1, -1, -1):
        bad = checker.codes(Xs[j]) != 0
        ok = ~maximum_filter1d(bad, 4 * LEVELS[j] + 1)
        allowed[ok] = j
        if j == len(LEVELS) - 1 and bad.any():
            allowed[bad] = np.inf
    if not np.isfinite(allowed).all():
        return _polyline_legs(checker, W)
    u = h * np.arange(len(P))
    for _ in range(4):
        w = -_below(-allowed, 2 * LEVELS[0])
        w = np.clip(w, 0.0, len(LEVELS) - 1)
        X = _blend(Xs, w)
        X[0], X[-1] = P[0], P[-1]
        sp = make_interp_spline(u, X, k=5)
        fine = sp(np.linspace(0.0, u[-1], 2 * len(X)))
        bad = checker.codes(fine) != 0
        if not bad.any():
            return [_Leg(sp, float(u[-1]), LEVELS[int(np.ceil(w.max()))] * h)]
        k = np.unique(np.clip(np.flatnonzero(bad) // 2, 0, len(P) - 1))
        grow = np.zeros(len(P), bool)
        grow[k] = True
        grow = maximum_filter1d(grow, 2 * LEVELS[0] + 1)
        allowed[grow] = np.minimum(allowed[grow] + 1, len(LEVELS) - 1)
    return _polyline_legs(checker, W)


def _polyline_legs(checker: ForceChecker, W: np.ndarray) -> list[_Leg]:
    """A straight leg per edge of W (the planner checked each), rest to rest."""
    from scipy.interpolate import make_interp_spline

    res = checker.resolution
    legs = []
    for a, b in itertools.pairwise(W):
        U = float(np.max(np.abs(b - a) / res))
        if U <= 0:
            continue
        sp = make_interp_spline([0.0, U], np.stack([a, b]), k=1)
        legs.append(_Leg(sp, U, 0.0))
    return legs


def _accel_range(d1, d2, y, a):
    """(lowest, highest) path acceleration x = u_dd at path speed squared y = u_d^2 keeping
    every robot's |q' x + q'' y| <= a; d1, d2: (n, 3) dq/du, d2q/du2. (nan, nan) if none."""
    A = np.einsum("ij,ij->i", d1, d1)
    B = np.einsum("ij,ij->i", d1, d2) * y
    C = np.einsum("ij,ij->i", d2, d2) * y * y - a * a
    D = B * B - A * C
    if np.any(D < 0):
        return np.nan, np.nan
    r = np.sqrt(D)
    moving = A > 1e-24
    lo = np.where(moving, (-B - r) / np.where(moving, A, 1.0), -np.inf)
    hi = np.where(moving, (-B + r) / np.where(moving, A, 1.0), np.inf)
    return float(lo.max()), float(hi.min())


LAW_GRID = 600


def _mvc(Q: np.ndarray, u: np.ndarray, v: float, a: float) -> np.ndarray:
    """(m,) the maximum-velocity curve u_d^2 of robots Q (m, n, 3) along the grid u."""
    d1 = np.gradient(Q, u, axis=0)
    d2 = np.gradient(d1, u, axis=0)
    s1 = np.einsum("kij,kij->ki", d1, d1)
    perp = np.linalg.norm(np.cross(d1, d2), axis=2) / np.sqrt(np.maximum(s1, 1e-30))
    with np.errstate(divide="ignore"):
        y_v = np.where(s1 > 1e-24, v * v / s1, np.inf).min(axis=1)
        y_a = np.where(perp > 1e-12, a / perp, np.inf).min(axis=1)
    return np.minimum(np.minimum(y_v, y_a), 1e12)


def topp(
    Q: np.ndarray, u: np.ndarray, v: float, a: float, envelope: int = 0, cap=None
) -> np.ndarray:
    """Time-optimal path speed squared y = u_d^2 (m,) at the grid u (m,) for robots Q (m, n, 3)
    along the path, rest to rest, with every robot's speed |q' u_d| <= v and acceleration
    |q' u_dd + q'' u_d^2| <= a as vectors (numerical integration: the maximum-velocity curve,
    a backward pass at the largest deceleration, a forward pass at the largest acceleration).
    envelope > 0: the maximum-velocity curve is first replaced by a smooth profile below it
    (``_below`` over 2 envelope + 1 samples), so the speed does not follow every wiggle of it."""
    d1 = np.gradient(Q, u, axis=0)
    d2 = np.gradient(d1, u, axis=0)
    s1 = np.einsum("kij,kij->ki", d1, d1)
    cross = np.linalg.norm(np.cross(d1, d2), axis=2)
    perp = cross / np.sqrt(np.maximum(s1, 1e-30))  # |q''| across the path direction
    with np.errstate(divide="ignore"):
        y_v = np.where(s1 > 1e-24, v * v / s1, np.inf).min(axis=1)
        y_a = np.where(perp > 1e-12, a / perp, np.inf).min(axis=1)
    ymax = np.minimum(y_v, y_a)
    ymax = np.minimum(ymax, 1e12)
    if cap is not None:
        ymax = np.minimum(ymax, cap)
    if envelope > 0:
        ymax = _below(np.sqrt(ymax), envelope) ** 2
    from aerotow.plan._topp_kernel import passes  # the passes below, compiled (same bits)

    m = len(u)
    return passes(
        np.ascontiguousarray(d1), np.ascontiguousarray(d2), np.ascontiguousarray(s1.max(axis=1)),
        np.ascontiguousarray(ymax, dtype=float), np.full(m, float(a)), np.diff(u),
    )  # fmt: skip


def _below(x: np.ndarray, half: int) -> np.ndarray:
    """A smooth profile below x (m,): the minimum over a window of 2 half + 1 samples, then a
    quintic B-spline average over the same window (each output is an average of values that are
    each at most x there, so the result never exceeds x). The ends stay at x's values."""
    from scipy.ndimage import minimum_filter1d

    lo = minimum_filter1d(x, 2 * half + 1, mode="nearest")
    pad = np.concatenate([np.full(half, lo[0]), lo, np.full(half, lo[-1])])
    out = np.convolve(pad, _kernel(2 * half + 1), mode="valid")
    return np.minimum(out, x)


def _time_law(
    checker,
    leg: _Leg,
    v: float,
    a: float,
    smooth_s: float,
    dt: float,
    envelope: float = 30.0,
    swing: float = 0.0,
    robots: np.ndarray | None = None,
):
    """u(t) (C4 rest to rest) for one leg: the time-optimal profile of ``topp`` on the
    quasi-static robots, sampled at dt and convolved in time with a quintic B-spline of width
    smooth_s. ``robots``: (LAW_GRID, n, 3) the robots along the leg's grid to bound (default:
    the quasi-static ones). Returns (quintic spline of u(t), its duration s)."""
    from scipy.interpolate import make_interp_spline

    m = LAW_GRID
    us = np.linspace(0.0, leg.U, m)
    Q = geometry(checker, leg.spline(us)).robots if robots is None else robots
    cap = None
    if swing > 0:
        # the robots lead the payload by about l a_p / g; its second derivative, l / g times
        # the payload path's fourth derivative times u_d^4, is kept to ``swing`` of a
        x4 = np.linalg.norm(leg.spline(us, 4)[:, :3], axis=1)
        lmax = float(checker.team.cable_lengths.max())
        with np.errstate(divide="ignore"):
            cap = np.where(x4 > 1e-12, (swing * a * checker.team.gravity / (lmax * x4)), np.inf)
        cap = np.sqrt(np.minimum(cap, 1e24))  # u_d^4 <= cap^2 -> u_d^2 <= cap
    y = topp(Q, us, v, a, max(2, round(envelope / max(us[1] - us[0], 1e-12))), cap)
    sd = np.sqrt(y)
    # constant path acceleration between grid points: dt_k = 2 du / (sd_k + sd_k+1)
    dts = 2.0 * np.diff(us) / np.maximum(sd[:-1] + sd[1:], 1e-12)
    tk = np.concatenate([[0.0], np.cumsum(dts)])
    T = float(tk[-1])
    t = np.arange(0.0, T + dt, dt)
    k = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, m - 2)
    acc = (y[1:] - y[:-1]) / (2.0 * np.diff(us))
    tau = np.minimum(t - tk[k], dts[k])
    u = np.clip(us[k] + sd[k] * tau + 0.5 * acc[k] * tau * tau, 0.0, leg.U)
    u[-1] = leg.U
    half = max(2, round(smooth_s / (2 * dt)))
    X = np.concatenate([np.zeros(2 * half), u, np.full(2 * half, leg.U)])
    us_ = np.convolve(X, _kernel(2 * half + 1), mode="valid")
    us_ = np.clip(us_, 0.0, leg.U)
    us_[0], us_[-1] = 0.0, leg.U
    tt = dt * np.arange(len(us_))
    return make_interp_spline(tt, us_, k=5), float(tt[-1])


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


def _evaluate(checker, legs, laws, lam: float, dt: float, model: str) -> _Eval:
    """The whole trajectory at time scale lam on a grid of step dt (legs back to back)."""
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
    mr = np.array([r.mass for r in team.robots])
    thrust = np.linalg.norm(mr[None, :, None] * (a + [0.0, 0.0, team.gravity]) + g.forces, axis=2)
    lu = np.concatenate(LU)
    return _Eval(t, states, w, acc_s[:, :3], g, v, a, thrust, lu[:, 0].astype(int), lu[:, 1])


def _violations(checker, ev: _Eval, v_max: float, a_max: float) -> np.ndarray:
    """(K,) samples where a robot is too fast, accelerates too hard, needs too much thrust, or
    the state with its wrench leaves Q_M."""
    bad = np.linalg.norm(ev.vel, axis=2).max(axis=1) > v_max
    bad |= np.linalg.norm(ev.racc, axis=2).max(axis=1) > a_max
    bad |= ev.thrust.max(axis=1) > checker.f_max
    bad |= checker.codes(ev.states, ev.wrench) != 0
    return bad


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


def _attempt(checker, legs, v_max, a_max, a_bound, margin, smooth_s, dt, model):
    """(evaluation, lambda, beta). The time-optimal law of ``topp`` bounds the quasi-static
    robots; where the trajectory fails, the acceleration bound is lowered by beta (bisection in
    [0.15, 1] to 5%: the swing of the dynamic robots adds to their acceleration), and where even
    0.15 fails the time scale lambda. For the dynamic model the law found is then re-timed on
    the robots' dynamic paths (the robots of that evaluation as functions of u, FIXED_POINT
    times), kept where it passes and is faster."""

    def law(beta, Qs=None):
        a = margin * a_bound * beta
        return [
            _time_law(checker, leg, margin * v_max, a, smooth_s, dt,
                      robots=None if Qs is None else Qs[j])
            for j, leg in enumerate(legs)
        ]  # fmt: skip

    def run(beta):
        laws = law(beta)
        ev = _evaluate(checker, legs, laws, 1.0, dt, model)
        return laws, ev, _passes(checker, ev, v_max, a_max)

    laws, ev, ok = run(1.0)
    beta, lam = 1.0, 1.0
    if not ok:
        lo, hi = 0.15, 1.0
        laws, ev, ok = run(lo)
        if not ok:
            ev, lam = _fastest(checker, legs, laws, dt, model, v_max, a_max)
            return ev, lam, lo
        while hi - lo > 0.05:
            mid = 0.5 * (lo + hi)
            m_laws, e, ok = run(mid)
            if ok:
                lo, laws, ev = mid, m_laws, e
            else:
                hi = mid
        beta = lo
    for _ in range(FIXED_POINT if model == "dynamic" else 0):
        laws2 = law(beta, _dynamic_robots(checker, ev, legs))
        e = _evaluate(checker, legs, laws2, 1.0, dt, model)
        if e.t[-1] < ev.t[-1] and _passes(checker, e, v_max, a_max):
            ev = e
    return ev, lam, beta


def time_path(
    checker: ForceChecker,
    W: np.ndarray,
    v_max: float,
    a_max: float,
    model: str = "dynamic",
    quasi_static_m: float = 0.02,
    margin: float = 0.9,
    rate_hz: float = 100.0,
    fixed: tuple[int, ...] = (),
    smooth_s: float = 1.0,
    deviation_m: float = 0.01,
) -> TimedPlan:
    """Time the planned polyline W (k, 3n) (see the module docstring); ``fixed``: indices of
    waypoints the path must pass (the robots stop there)."""
    if model not in ("dynamic", "quasi-static"):
        raise AerotowError(f"timing.model = {model!r}: must be dynamic or quasi-static")
    team = checker.team
    cuts = sorted({0, len(W) - 1, *fixed})
    legs = []
    for i0, i1 in itertools.pairwise(cuts):
        legs += _smooth_leg(checker, W[i0 : i1 + 1])
    if not legs:
        raise AerotowError("plan: start and goal coincide; nothing to time")
    a_bound = a_max
    if model == "quasi-static":
        us = np.concatenate([leg.spline(np.linspace(0, leg.U, 60)) for leg in legs])
        f = frequencies(team, geometry(checker, us))
        if np.isfinite(f).any():
            a_bound = min(a_max, quasi_static_m * (2 * np.pi * float(np.nanmin(f))) ** 2)
    dt = 1.0 / (rate_hz * OVERSAMPLE)
    # the timed samples may give up deviation_m of the planned clearance (dynamic robots)
    flown = checker.with_clearance(max(0.0, checker.clearance - deviation_m))
    ev, scale, beta = _attempt(flown, legs, v_max, a_max, a_bound, margin, smooth_s, dt, model)
    if ev is None and any(leg.half > 0 for leg in legs):
        # the smoothed legs cannot be timed in Q_M: fly the polyline, edge by edge
        legs = [p for i0, i1 in itertools.pairwise(cuts)
                for p in _polyline_legs(checker, W[i0 : i1 + 1])]  # fmt: skip
        ev, scale, beta = _attempt(flown, legs, v_max, a_max, a_bound, margin, smooth_s, dt, model)
    if ev is None:
        raise AerotowError(
            f"plan: no time scale down to {MIN_SCALE:g} keeps the {model} trajectory in Q_M and "
            "within the robots' limits"
        )
    k = np.arange(0, len(ev.t), OVERSAMPLE)
    if k[-1] != len(ev.t) - 1:
        k = np.append(k, len(ev.t) - 1)
    g = ev.g
    states = ev.states[k]
    states[0, :], states[-1, :] = W[0], W[-1]
    fmin = frequencies(team, geometry(checker, states))
    return TimedPlan(
        ev.t[k],
        states,
        g.robots[k],
        ev.vel[k],
        ev.racc[k],
        g.tensions[k],
        g.forces[k],
        g.attachments[k],
        g.rotation[k],
        ev.wrench[k],
        ev.acc[k],
        ev.thrust[k],
        fmin,
        a_bound * beta,
        float(min(leg.half for leg in legs)),
        float(scale),
        model,
    )


def rest_to_rest_time(d: np.ndarray, v: float, a: float) -> np.ndarray:
    """Shortest time (s) to move a distance d (m) from rest to rest with speed <= v and
    acceleration <= a: a bang-bang or trapezoidal speed profile."""
    d = np.asarray(d, dtype=float)
    return np.where(d > v * v / a, d / v + v / a, 2.0 * np.sqrt(np.maximum(d, 0.0) / a))


def duration_lower_bound(robots_at_stops: np.ndarray, v_max: float, a_max: float) -> float:
    """A lower bound on any plan's duration (s): robots_at_stops (k, n, 3) are the robots at the
    start, each waypoint where they stop and the goal; each leg takes at least the time its
    farthest-moving robot needs on a straight line at v_max, a_max."""
    d = np.linalg.norm(np.diff(robots_at_stops, axis=0), axis=2)  # (k - 1, n)
    return float(rest_to_rest_time(d, v_max, a_max).max(axis=1).sum())
