"""Step 2 of the timing (``aerotow.plan.timing``): the time law of a leg.

``topp`` is a time-optimal path speed (the maximum-velocity curve, a backward pass at the
largest deceleration, a forward pass at the largest acceleration) that bounds every robot's
speed and acceleration as vectors, with bounds that may vary along the path; ``_time_law``
turns it into u(t) and convolves that in time with a quintic B-spline: a C4 rest-to-rest law.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from aerotow.plan.forces import geometry
from aerotow.plan.smoothing import _below, _kernel, _Leg
from aerotow.plan.splines import interp_spline

LAW_GRID = 600


@dataclass(frozen=True)
class PathGrid:
    """What ``topp`` needs of the robots' path on a grid of u, apart from the bounds: the local
    repair (``aerotow.plan.timing._repair``) times one leg up to 30 times with other
    acceleration bounds on the same robots, so it is computed once per leg (the same arrays
    as computed inside ``topp``: the laws are identical).

    u: (m,) grid; d1, d2: (m, n, 3) dq/du and d2q/du2 (contiguous); s1: (m, n) |dq/du|^2;
    perp: (m, n) |q''| across the path direction; s1max: (m,) the largest s1 at each sample."""

    u: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    s1: np.ndarray
    perp: np.ndarray
    s1max: np.ndarray


def path_grid(Q: np.ndarray, u: np.ndarray) -> PathGrid:
    """The derivatives of robots Q (m, n, 3) along the grid u (m,) that ``topp`` bounds."""
    d1 = np.gradient(Q, u, axis=0)
    d2 = np.gradient(d1, u, axis=0)
    s1 = np.einsum("kij,kij->ki", d1, d1)
    cross = np.linalg.norm(np.cross(d1, d2), axis=2)
    perp = cross / np.sqrt(np.maximum(s1, 1e-30))  # |q''| across the path direction
    return PathGrid(
        u, np.ascontiguousarray(d1), np.ascontiguousarray(d2), s1, perp,
        np.ascontiguousarray(s1.max(axis=1)),
    )  # fmt: skip


def topp(
    Q: np.ndarray | None,
    u: np.ndarray,
    v: float,
    a: float,
    envelope: int = 0,
    cap=None,
    grid: PathGrid | None = None,
) -> np.ndarray:
    """Time-optimal path speed squared y = u_d^2 (m,) at the grid u (m,) for robots Q (m, n, 3)
    along the path, rest to rest, with every robot's speed |q' u_d| <= v and acceleration
    |q' u_dd + q'' u_d^2| <= a as vectors (numerical integration: the maximum-velocity curve,
    a backward pass at the largest deceleration, a forward pass at the largest acceleration).
    envelope > 0: the maximum-velocity curve is first replaced by a smooth profile below it
    (``_below`` over 2 envelope + 1 samples), so the speed does not follow every wiggle of it.
    grid: ``path_grid(Q, u)`` computed before (Q is then not read)."""
    m = len(u)
    v = np.broadcast_to(np.asarray(v, dtype=float), (m,))
    a = np.broadcast_to(np.asarray(a, dtype=float), (m,))
    g = path_grid(Q, u) if grid is None else grid
    s1, perp = g.s1, g.perp
    with np.errstate(divide="ignore"):
        y_v = np.where(s1 > 1e-24, (v * v)[:, None] / s1, np.inf).min(axis=1)
        y_a = np.where(perp > 1e-12, a[:, None] / perp, np.inf).min(axis=1)
    ymax = np.minimum(y_v, y_a)
    ymax = np.minimum(ymax, 1e12)
    if cap is not None:
        ymax = np.minimum(ymax, cap)
    if envelope > 0:
        ymax = _below(np.sqrt(ymax), envelope) ** 2
    from aerotow._aot import load

    passes = load("aerotow.plan._topp_kernel").passes  # the two passes, compiled

    return passes(
        g.d1, g.d2, g.s1max,
        np.ascontiguousarray(ymax, dtype=float), np.ascontiguousarray(a, dtype=float), np.diff(u),
    )  # fmt: skip


@functools.lru_cache(maxsize=8)
def _time_kernel(width: int) -> np.ndarray:
    """``_kernel(width)``, kept (the time smoothing of every law of a plan uses one width)."""
    k = _kernel(width)
    k.flags.writeable = False
    return k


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
    grid: PathGrid | None = None,
):
    """u(t) (C4 rest to rest) for one leg: the time-optimal profile of ``topp`` on the
    quasi-static robots, sampled at dt and convolved in time with a quintic B-spline of width
    smooth_s. ``robots``: (LAW_GRID, n, 3) the robots along the leg's grid to bound (default:
    the quasi-static ones); ``grid``: their ``path_grid`` (``leg_grid``), computed before.
    Returns (quintic spline of u(t), its duration s)."""
    m = LAW_GRID
    us = np.linspace(0.0, leg.U, m) if grid is None else grid.u
    Q = robots
    if grid is None and robots is None:
        Q = geometry(checker, leg.spline(us)).robots
    cap = None
    if swing > 0:
        # the robots lead the payload by about l a_p / g; its second derivative, l / g times
        # the payload path's fourth derivative times u_d^4, is kept to ``swing`` of a
        x4 = np.linalg.norm(leg.spline(us, 4)[:, :3], axis=1)
        lmax = float(checker.team.cable_lengths.max())
        with np.errstate(divide="ignore"):
            cap = np.where(x4 > 1e-12, (swing * a * checker.team.gravity / (lmax * x4)), np.inf)
        cap = np.sqrt(np.minimum(cap, 1e24))  # u_d^4 <= cap^2 -> u_d^2 <= cap
    y = topp(Q, us, v, a, max(2, round(envelope / max(us[1] - us[0], 1e-12))), cap, grid)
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
    us_ = np.convolve(X, _time_kernel(2 * half + 1), mode="valid")
    us_ = np.clip(us_, 0.0, leg.U)
    us_[0], us_[-1] = 0.0, leg.U
    tt = dt * np.arange(len(us_))
    return interp_spline(tt, us_, 5), float(tt[-1])


def leg_grid(checker, leg: _Leg) -> PathGrid:
    """The ``path_grid`` of the quasi-static robots on the leg's LAW_GRID (what ``_time_law``
    bounds by default), for a caller that times the leg more than once."""
    us = np.linspace(0.0, leg.U, LAW_GRID)
    return path_grid(geometry(checker, leg.spline(us)).robots, us)
