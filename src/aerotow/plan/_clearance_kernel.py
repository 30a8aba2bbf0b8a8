"""Exact Euclidean clearances from axis-aligned boxes, compiled (numba).

The distance from a box is a convex function of the point, so along a segment it is convex in
the segment's parameter (golden-section search, 60 steps: about 1e-12 of the segment's length)
and over a triangle it is convex in the barycentric coordinates (a golden-section search over
one coordinate of the minimum over the other, itself a golden-section search; the minimum of a
convex function over a convex set's slice is convex). The routes are those of
``aerotow.sim.obstacles`` (numpy, a feature-pair search for triangles), which the tests compare.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

INVPHI = 0.6180339887498949
STEPS = 60

# exports compiled ahead of time (aerotow._aot): name -> numba signature
AOT = {
    "clearances": "Tuple((f8[:,:,::1], f8[:,:,::1], f8[:,::1]))"
    "(f8[:,:,::1], f8[:,:,::1], i8[:,::1], f8[:,::1], f8[:,::1])",
    "smallest": "f8[::1](f8[:,:,::1], f8[:,:,::1], i8[:,::1], f8[:,::1], f8[:,::1], f8)",
}

# a part is skipped where the distance of its bounding box from the obstacle exceeds the
# smallest distance so far by more than this, m: far above the rounding of either (1e-16 m), so
# the parts skipped could not have been the smallest (the result is the full search's, bit for bit)
PRUNE_SLACK = 1e-9


@njit(cache=True, inline="always")
def _pb(x, y, z, lo, hi):
    dx = max(lo[0] - x, 0.0, x - hi[0])
    dy = max(lo[1] - y, 0.0, y - hi[1])
    dz = max(lo[2] - z, 0.0, z - hi[2])
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True)
def _seg(a, b, lo, hi):
    """Distance of segment a-b (3,) from the box [lo, hi]."""
    t0, t1 = 0.0, 1.0
    c = t1 - INVPHI * (t1 - t0)
    d = t0 + INVPHI * (t1 - t0)

    def f(t):
        return _pb(
            a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2]), lo, hi
        )

    fc, fd = f(c), f(d)
    for _ in range(STEPS):
        if fc < fd:
            t1, d, fd = d, c, fc
            c = t1 - INVPHI * (t1 - t0)
            fc = f(c)
        else:
            t0, c, fc = c, d, fd
            d = t0 + INVPHI * (t1 - t0)
            fd = f(d)
    return min(fc, fd, f(0.0), f(1.0))


@njit(cache=True)
def _tri_slice(p0, p1, p2, s, lo, hi):
    """Smallest distance on the triangle's slice at barycentric s along p0 -> p1 (the segment
    from p0 + s (p1 - p0) to p0 + s (p2 - p0))."""
    a = np.empty(3)
    b = np.empty(3)
    for k in range(3):
        a[k] = p0[k] + s * (p1[k] - p0[k])
        b[k] = p0[k] + s * (p2[k] - p0[k])
    return _seg(a, b, lo, hi)


@njit(cache=True)
def _tri(p0, p1, p2, lo, hi):
    """Distance of the triangle p0 p1 p2 from the box [lo, hi]."""
    s0, s1 = 0.0, 1.0
    c = s1 - INVPHI * (s1 - s0)
    d = s0 + INVPHI * (s1 - s0)
    fc, fd = _tri_slice(p0, p1, p2, c, lo, hi), _tri_slice(p0, p1, p2, d, lo, hi)
    for _ in range(STEPS):
        if fc < fd:
            s1, d, fd = d, c, fc
            c = s1 - INVPHI * (s1 - s0)
            fc = _tri_slice(p0, p1, p2, c, lo, hi)
        else:
            s0, c, fc = c, d, fd
            d = s0 + INVPHI * (s1 - s0)
            fd = _tri_slice(p0, p1, p2, d, lo, hi)
    return min(fc, fd, _pb(p0[0], p0[1], p0[2], lo, hi), _seg(p1, p2, lo, hi))


@njit(cache=True)
def clearances(robots, attachments, tri, lo, hi):
    """robots, attachments: (N, n, 3); tri: (t, 3) attachment indices of the plate's triangles;
    lo, hi: (k, 3) box corners. Returns (robot centres (N, n, k), cables (N, n, k), plate
    (N, k)) distances, m (the robots' without their radius)."""
    N, n = robots.shape[0], robots.shape[1]
    k = lo.shape[0]
    rob = np.empty((N, n, k))
    cab = np.empty((N, n, k))
    plate = np.empty((N, k))
    for j in range(N):
        for o in range(k):
            for i in range(n):
                rob[j, i, o] = _pb(robots[j, i, 0], robots[j, i, 1], robots[j, i, 2], lo[o], hi[o])
                cab[j, i, o] = _seg(robots[j, i], attachments[j, i], lo[o], hi[o])
            best = np.inf
            for t in range(tri.shape[0]):
                best = min(
                    best,
                    _tri(
                        attachments[j, tri[t, 0]],
                        attachments[j, tri[t, 1]],
                        attachments[j, tri[t, 2]],
                        lo[o],
                        hi[o],
                    ),
                )
            plate[j, o] = best
    return rob, cab, plate


@njit(cache=True, inline="always")
def _box_gap(alo0, alo1, alo2, ahi0, ahi1, ahi2, lo, hi):
    """Distance between the box [alo, ahi] (a part's bounding box) and the box [lo, hi]: no
    more than the distance of any point of the part from [lo, hi]."""
    dx = max(lo[0] - ahi0, 0.0, alo0 - hi[0])
    dy = max(lo[1] - ahi1, 0.0, alo1 - hi[1])
    dz = max(lo[2] - ahi2, 0.0, alo2 - hi[2])
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True)
def smallest(robots, attachments, tri, lo, hi, radius):
    """(N,) the smallest of ``clearances``' robot (less ``radius``), cable and plate distances at
    each state, m: the robots first (points: cheap), then each cable and plate triangle only
    where its bounding box comes within PRUNE_SLACK of the smallest so far (the same distances,
    by the same routes, so the same minimum to the bit, at a fraction of the golden sections)."""
    N, n = robots.shape[0], robots.shape[1]
    k = lo.shape[0]
    out = np.empty(N)
    for j in range(N):
        best = np.inf
        for o in range(k):
            for i in range(n):
                d = _pb(robots[j, i, 0], robots[j, i, 1], robots[j, i, 2], lo[o], hi[o]) - radius
                best = min(best, d)
        for o in range(k):
            for i in range(n):
                a, b = robots[j, i], attachments[j, i]
                gap = _box_gap(
                    min(a[0], b[0]), min(a[1], b[1]), min(a[2], b[2]),
                    max(a[0], b[0]), max(a[1], b[1]), max(a[2], b[2]), lo[o], hi[o],
                )  # fmt: skip
                if gap <= best + PRUNE_SLACK:
                    best = min(best, _seg(a, b, lo[o], hi[o]))
            for t in range(tri.shape[0]):
                p0, p1, p2 = (
                    attachments[j, tri[t, 0]],
                    attachments[j, tri[t, 1]],
                    attachments[j, tri[t, 2]],
                )
                gap = _box_gap(
                    min(p0[0], p1[0], p2[0]), min(p0[1], p1[1], p2[1]), min(p0[2], p1[2], p2[2]),
                    max(p0[0], p1[0], p2[0]), max(p0[1], p1[1], p2[1]), max(p0[2], p1[2], p2[2]),
                    lo[o], hi[o],
                )  # fmt: skip
                if gap <= best + PRUNE_SLACK:
                    best = min(best, _tri(p0, p1, p2, lo[o], hi[o]))
        out[j] = best
    return out
