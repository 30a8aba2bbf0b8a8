"""Timing a geometric path with toppra: the robots' speed and acceleration limits, and a motion
slow relative to the payload's swing.

1. Corners of the planned polyline (in the 9-D state) are rounded by quadratic Bezier blends of
   half-width ``delta`` (state units); a blend is checked by the compiled validator at 1 cm and
   halved until every sample is valid (a blend of width 0 is the polyline itself, valid by the
   planner), so the smooth path stays in Q_M.
2. The path is sampled at the checking resolution; the closed form gives the robots along it.
   toppra parameterises a cubic spline of the nine robot coordinates (plus the path parameter as
   a tenth, unconstrained coordinate, so the state at any time is known exactly) under per-axis
   bounds v_max / sqrt(3) and a / sqrt(3), so each robot's speed and acceleration stay within
   the limits as vectors; toppra's bounds hold at its grid points only, so it gets ``margin`` of
   them (ParametrizeConstAccel).
3. Swing: a pendulum of natural frequency omega driven by an acceleration a lags its quasi-static
   position by about a / omega^2. The acceleration bound is therefore
   a = min(a_max, quasi_static_m * omega_min^2), omega_min the smallest natural frequency of the
   payload along the path (all-taut rest, ``aerotow.statics.stability``): with the defaults
   (2 cm, omega_min near 2 pi 0.55 Hz) about 0.24 m/s^2, so the motion's harmonics stay well under
   the swing's frequency, as the paper asks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from aerotow.errors import AerotowError
from aerotow.plan.reference import frequencies_batch, geometry
from aerotow.plan.validator import Checker


@dataclass(frozen=True)
class TimedPlan:
    """t: (k,) s; states: (k, 9); robots, velocities, accelerations: (k, n, 3) m, m/s, m/s^2;
    tensions: (k, n) N; attachments: (k, n, 3) m; rotation: (k, 3, 3); fmin_hz: (k,) smallest
    natural frequency of the all-taut rest; a_bound: the acceleration bound used, m/s^2."""

    t: np.ndarray
    states: np.ndarray
    robots: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    tensions: np.ndarray
    attachments: np.ndarray
    rotation: np.ndarray
    fmin_hz: np.ndarray
    a_bound: float
    blend: float


def _blended(W: np.ndarray, delta: np.ndarray, checker: Checker) -> np.ndarray:
    """Dense samples (m, 9) of the polyline W (k, 9) with corner j rounded by half-width
    delta[j] (state units, clipped to 45% of the adjacent segments)."""
    res = checker.resolution
    pts = [W[0][None]]
    cur = W[0]
    for j in range(1, len(W)):
        if j < len(W) - 1:
            a_in, a_out = W[j] - W[j - 1], W[j + 1] - W[j]
            d = min(delta[j], 0.45 * np.linalg.norm(a_in), 0.45 * np.linalg.norm(a_out))
            A = W[j] - d * a_in / max(np.linalg.norm(a_in), 1e-15)
            B = W[j] + d * a_out / max(np.linalg.norm(a_out), 1e-15)
        else:
            A = B = W[j]
        n = max(1, int(np.ceil(np.max(np.abs(A - cur) / res))))
        u = np.linspace(0, 1, n + 1)[1:, None]
        pts.append(cur + u * (A - cur))
        if j < len(W) - 1 and np.any(A != B):
            n = max(2, int(np.ceil(2 * np.max(np.abs(B - A) / res))))
            u = np.linspace(0, 1, n + 1)[1:, None]
            pts.append((1 - u) ** 2 * A + 2 * u * (1 - u) * W[j] + u**2 * B)
        cur = B
    return np.concatenate(pts)


def smooth_path(
    W: np.ndarray, checker: Checker, delta: float = 0.3, fixed: tuple[int, ...] = ()
) -> tuple[np.ndarray, float]:
    """Dense valid samples of the rounded path and the largest blend half-width kept; corners
    listed in ``fixed`` (the mission's waypoints) are kept sharp, so the path passes through
    them (and the robots stop there)."""
    d = np.full(len(W), float(delta))
    d[0] = d[-1] = 0.0
    d[list(fixed)] = 0.0
    for _ in range(12):
        P = _blended(W, d, checker)
        bad = checker.codes(P) != 0
        if not bad.any():
            return P, float(d.max())
        # halve the blends of the corners nearest the invalid samples
        for k in np.flatnonzero(bad):
            j = int(np.argmin(np.linalg.norm(W - P[k], axis=1)))
            d[j] *= 0.5
        d[d < 1e-3] = 0.0
    P = _blended(W, np.zeros(len(W)), checker)
    return P, 0.0


def time_path(
    checker: Checker,
    W: np.ndarray,
    v_max: float,
    a_max: float,
    quasi_static_m: float = 0.02,
    margin: float = 0.9,
    rate_hz: float = 100.0,
    fixed: tuple[int, ...] = (),
) -> TimedPlan:
    """Time the planned polyline W (k, 9) (see the module docstring)."""
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    ta.setup_logging("WARNING")
    team = checker.team
    P, blend = smooth_path(W, checker, fixed=fixed)
    # drop repeated samples, parameter = cumulative chord length in state units
    step = np.linalg.norm(np.diff(P, axis=0), axis=1)
    keep = np.concatenate([[True], step > 1e-12])
    P = P[keep]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    if len(P) < 2 or s[-1] <= 0:
        raise AerotowError("plan: start and goal coincide; nothing to time")
    g = geometry(team, P)
    _, f_sub = frequencies_batch(team, g)
    omega_min = 2 * np.pi * float(np.nanmin(f_sub))
    a_bound = min(a_max, quasi_static_m * omega_min**2)
    n = team.n
    Q = g.robots.reshape(len(P), 3 * n)
    path = ta.SplineInterpolator(s, np.concatenate([Q, s[:, None]], axis=1))
    vb = margin * v_max / np.sqrt(3)
    ab = margin * a_bound / np.sqrt(3)
    big = 1e6
    vlim = np.array([[-vb, vb]] * (3 * n) + [[-big, big]])
    alim = np.array([[-ab, ab]] * (3 * n) + [[-big, big]])
    grid = np.linspace(0, s[-1], max(200, min(2000, int(s[-1] / 0.01))))
    inst = algo.TOPPRA(
        [constraint.JointVelocityConstraint(vlim), constraint.JointAccelerationConstraint(alim)],
        path,
        gridpoints=grid,
        parametrizer="ParametrizeConstAccel",
    )
    traj = inst.compute_trajectory(0, 0)
    if traj is None:
        raise AerotowError("plan: toppra found no time parameterisation of the path")
    T = float(traj.duration)
    t = np.arange(0.0, T, 1.0 / rate_hz)
    t = np.append(t[t < T - 1e-9], T)
    X = traj(t)
    sv = np.clip(X[:, -1], 0.0, s[-1])
    sv[0], sv[-1] = 0.0, s[-1]
    # state at s: a cubic spline through the dense samples (1 cm apart; linear interpolation
    # would put kinks into the robots' motion at every sample)
    states = CubicSpline(s, P, axis=0)(sv)
    states[0], states[-1] = W[0], W[-1]
    bad = checker.codes(states) != 0
    if bad.any():
        raise AerotowError(
            f"plan: the timed path leaves Q_M at t = {t[np.argmax(bad)]:.3f} s (spline of the "
            "rounded path); report this mission"
        )
    gk = geometry(team, states)
    V = traj(t, 1)[:, : 3 * n].reshape(len(t), n, 3)
    A = traj(t, 2)[:, : 3 * n].reshape(len(t), n, 3)
    V[0] = V[-1] = 0.0
    A[0] = A[-1] = 0.0
    _, fmin = frequencies_batch(team, gk)
    return TimedPlan(
        t,
        states,
        gk.robots,
        V,
        A,
        gk.tensions,
        gk.attachments,
        gk.rotation,
        fmin,
        a_bound,
        blend,
    )
