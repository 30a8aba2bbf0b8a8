"""Step 1 of the timing (``aerotow.plan.timing``): the geometry of a leg.

The planned polyline, resampled uniformly in u (a step of u moves no coordinate more than its
checking resolution), is convolved along u with quintic B-spline kernels (C4) at the half-widths
of ``LEVELS``; each sample takes the widest level valid around it, the levels are blended with
a C4 step and interpolated by a quintic spline, and every sample is checked; where no smoothing
is valid the leg falls back to its polyline, flown edge by edge with a stop at every corner.
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import numpy as np

from aerotow.plan.forces import ForceChecker
from aerotow.plan.splines import (
    Spline,
    basis_element,
    interp_spline,
    maximum_filter1d,
    minimum_filter1d,
)


def _kernel(width: int) -> np.ndarray:
    """Quintic B-spline weights over ``width`` samples (odd), summing to 1 (a read-only array,
    computed once per width: the timing and the path re-shaping ask for the same few widths
    thousands of times)."""
    return _kernel_cached(int(width))


@functools.lru_cache(maxsize=256)
def _kernel_cached(width: int) -> np.ndarray:
    b = basis_element(np.linspace(-3.0, 3.0, 7), extrapolate=False)
    x = np.linspace(-3.0, 3.0, width + 2)[1:-1]
    k = np.nan_to_num(b(x))
    k = k / k.sum()
    k.setflags(write=False)
    return k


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
    spline: Spline  # u -> state (quintic), u in [0, U]
    U: float
    half: float


LEVELS = (256, 128, 64, 32, 16, 8, 4)  # smoothing half-widths, samples of 0.5 resolution steps

BLEND_WINDOW = 64  # samples over which the chosen level is smoothed from above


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
        w = -_below(-allowed, BLEND_WINDOW)
        w = np.clip(w, 0.0, len(LEVELS) - 1)
        X = _blend(Xs, w)
        X[0], X[-1] = P[0], P[-1]
        sp = interp_spline(u, X, 5)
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
    res = checker.resolution
    legs = []
    for a, b in itertools.pairwise(W):
        U = float(np.max(np.abs(b - a) / res))
        if U <= 0:
            continue
        sp = interp_spline(np.array([0.0, U]), np.stack([a, b]), 1)
        legs.append(_Leg(sp, U, 0.0))
    return legs


def _below(x: np.ndarray, half: int) -> np.ndarray:
    """A smooth profile below x (m,): the minimum over a window of 2 half + 1 samples, then a
    quintic B-spline average over the same window (each output is an average of values that are
    each at most x there, so the result never exceeds x). The ends stay at x's values."""
    lo = minimum_filter1d(x, 2 * half + 1, mode="nearest")
    pad = np.concatenate([np.full(half, lo[0]), lo, np.full(half, lo[-1])])
    out = np.convolve(pad, _kernel(2 * half + 1), mode="valid")
    return np.minimum(out, x)
