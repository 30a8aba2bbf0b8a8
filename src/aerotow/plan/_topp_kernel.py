"""The two integration passes of the time-optimal path speed (``aerotow.plan.timing.topp``),
compiled (numba).

The passes step along the path grid one sample at a time (each sample's bound depends on the
speed just found), so numpy cannot batch them: in Python they were 0.8 CPU-s of a 2.5 CPU-s
``aerotow plan transport-arena``. The arithmetic is the Python route's, term for term and in its
order (numpy's einsum adds three products as (x0 y0 + x2 y2) + x1 y1; numba fuses no
multiply-adds), so the speeds are the Python route's to the last bit here: a rounding
difference can matter, since a bound that is exactly met (the discriminant at zero) switches a
sample to the fall-back deceleration. ``accel_range`` is the same bound for one sample, for the tests.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# exports compiled ahead of time (aerotow._aot): name -> numba signature
AOT = {"passes": "f8[::1](f8[:,:,::1], f8[:,:,::1], f8[::1], f8[::1], f8[::1], f8[::1])"}


@njit(cache=True, inline="always")
def _dot(x, y):
    # numpy's einsum over three terms adds the first and the third, then the second
    return (x[0] * y[0] + x[2] * y[2]) + x[1] * y[1]


@njit(cache=True)
def accel_range(d1, d2, y, a):
    """(lowest, highest) path acceleration x = u_dd at path speed squared y = u_d^2 keeping
    every robot's |q' x + q'' y| <= a; d1, d2: (n, 3) dq/du, d2q/du2. (nan, nan) if none."""
    lo, hi = -np.inf, np.inf
    n = d1.shape[0]
    for i in range(n):
        A = _dot(d1[i], d1[i])
        B = _dot(d1[i], d2[i]) * y
        C = _dot(d2[i], d2[i]) * y * y - a * a
        D = B * B - A * C
        if D < 0.0:
            return np.nan, np.nan
        if A > 1e-24:
            r = math.sqrt(D)
            lo = max(lo, (-B - r) / A)
            hi = min(hi, (-B + r) / A)
    return lo, hi


@njit(cache=True)
def passes(d1, d2, s1max, ymax, a, du):
    """y (m,) path speed squared, rest to rest, below ymax (m,): the backward pass at the
    largest deceleration, then the forward pass at the largest acceleration.

    d1, d2: (m, n, 3) dq/du and d2q/du2 of the robots along the grid; s1max: (m,) the largest
    |dq/du|^2 at each sample (the fall-back deceleration where no acceleration keeps every robot
    within a); a: (m,) the acceleration bound at each sample, m/s^2; du: (m - 1,) the grid's
    steps."""
    m = ymax.shape[0]
    y = ymax.copy()
    y[m - 1] = 0.0
    for k in range(m - 2, -1, -1):
        lo, _ = accel_range(d1[k + 1], d2[k + 1], y[k + 1], a[k + 1])
        if math.isnan(lo):
            lo = -a[k + 1] / math.sqrt(max(s1max[k + 1], 1e-30))
        y[k] = min(y[k], max(0.0, y[k + 1] - 2.0 * lo * du[k]))
    y[0] = 0.0
    for k in range(m - 1):
        _, hi = accel_range(d1[k], d2[k], y[k], a[k])
        hi = 0.0 if math.isnan(hi) else max(hi, 0.0)
        y[k + 1] = min(y[k + 1], y[k] + 2.0 * hi * du[k])
    for k in range(m):
        y[k] = max(y[k], 0.0)
    return y
