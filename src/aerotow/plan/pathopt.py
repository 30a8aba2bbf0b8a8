"""Step 0 of the dynamic timing (``aerotow.plan.timing``): the planned polyline re-shaped so
that it times faster.

OMPL's path is valid but its corners are where the search happened to turn, not where the
robots can turn fast: in transport-arena-fast the three robots turn on radii of 6-14 cm where
the formation yaws through the gap, which caps them at 0.3-0.5 m/s, and no smoothing of that
polyline may round those corners wider without leaving Q_M. Moving the corners themselves
does: a deterministic local search moves one interior vertex at a time (Gaussian steps in the
coordinates scaled to the checking resolution, shrinking from 20 to 5 steps) and keeps a move
when the moved vertex is valid, both its edges pass the planner's refined edge check (so the
polyline the timing may fall back to is still one of checked edges), and the leg's cost falls.
The cost is given by the caller: the timing uses its own steps 1-4 on a coarse time grid (the
duration the dynamic timing would find, within 6%, in about a seventeenth of its CPU time). The
waypoints the robots must stop at (the legs' ends) never move.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numpy as np

from aerotow.plan.forces import ForceChecker
from aerotow.plan.planner import REFINE

SIGMAS = (2.0, 1.0, 0.5)  # step sizes of the search, in units of 10 checking steps

EDGE_REFINE = REFINE  # edges checked as finely as the planner checks a solved path's again


def reshape_leg(
    checker: ForceChecker,
    W: np.ndarray,
    cost: Callable[[np.ndarray], float],
    iters: int,
    seed: int = 0,
) -> tuple[np.ndarray, float, float]:
    """(W', cost before, cost after): the polyline W (k, 3n), ends fixed, after ``iters``
    proposed vertex moves (see the module docstring); cost(W) (s, inf where W cannot be timed)
    is what the moves lower. Deterministic for a seed. W' has W's shape, every vertex valid
    and every edge valid at EDGE_REFINE times the resolution."""
    W = np.array(W, dtype=float)
    best = first = float(cost(W))
    k = len(W)
    if k <= 2 or iters <= 0:
        return W, first, best
    rng = np.random.default_rng(seed)
    step = 10.0 * np.asarray(checker.resolution, dtype=float)
    for it in range(iters):
        i = 1 + it % (k - 2)
        s = SIGMAS[min(len(SIGMAS) - 1, it * len(SIGMAS) // iters)]
        cand = W[i] + s * step * rng.standard_normal(W.shape[1])
        if checker.codes(cand[None])[0] != 0 or (
            checker.edge(W[i - 1], cand, EDGE_REFINE)[0]
            or checker.edge(cand, W[i + 1], EDGE_REFINE)[0]
        ):
            continue
        trial = W.copy()
        trial[i] = cand
        c = float(cost(trial))
        if c < best:
            best, W = c, trial
    return W, first, best


def reshape_path(
    checker: ForceChecker,
    W: np.ndarray,
    cuts: list[int],
    cost: Callable[[np.ndarray], float],
    iters: int,
    seed: int = 0,
) -> tuple[np.ndarray, list[int], float, float]:
    """``reshape_leg`` on every leg of W (k, 3n) between the indices ``cuts`` (sorted, the first
    0 and the last k - 1; those vertices stay). Returns (W', its cuts, summed cost before,
    after)."""
    parts, new_cuts = [], [0]
    before = after = 0.0
    for j, (i0, i1) in enumerate(itertools.pairwise(cuts)):
        P, c0, c1 = reshape_leg(checker, W[i0 : i1 + 1], cost, iters, seed + j)
        parts.append(P if j == 0 else P[1:])
        new_cuts.append(new_cuts[-1] + len(P) - 1)
        before, after = before + c0, after + c1
    return np.concatenate(parts), new_cuts, before, after
