"""Compiled kernel for workspace maps on a grid of normalized coordinates (numba, parallel).

It evaluates exactly the tests of ``workspace.classify_points`` (same formulas, same order of
operations) but exploits the structure of (6): robot 1 depends on (x_hat1, y_hat1) only, robot 3 on
(y_hat1, y_hat2) only (tabulated once), and robot 2's tension bound is a disc in the plane of
(x_hat2, y_hat2), so along the y_hat2 axis it admits one interval that is found in closed form and
widened by a cell, after which every candidate point is tested exactly. Points outside are skipped.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, inline="always")
def _unit_robot(px, py, length, xh, yh, s):
    inv = length / np.sqrt(s)
    return px + xh * inv, py + yh * inv, inv


@njit(cache=True, inline="always")
def _in_box(P1w, R, qx, qy, qz, lo, hi):
    wx = P1w[0] + R[0, 0] * qx + R[0, 1] * qy + R[0, 2] * qz
    wy = P1w[1] + R[1, 0] * qx + R[1, 1] * qy + R[1, 2] * qz
    wz = P1w[2] + R[2, 0] * qx + R[2, 1] * qy + R[2, 2] * qz
    return lo[0] <= wx <= hi[0] and lo[1] <= wy <= hi[1] and lo[2] <= wz <= hi[2]


@njit(cache=True)
def _lower_index(axis, value):
    # first index with axis[idx] >= value (axis strictly increasing)
    lo, hi = 0, axis.size
    while lo < hi:
        mid = (lo + hi) // 2
        if axis[mid] < value:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True, parallel=True)
def classify_grid_kernel(ax1, ay1, ay2, A, b, P, L, smin, smax, d2, use_box, P1w, R, blo, bhi, out):
    """out[i, j, k] = validity of (ax1[i], ay1[j], ay2[k]).

    smin, smax: (3,) bounds on |q_hat_i|^2 from the tension bounds (lambda/mu)^2. d2: d_min^2.
    blo, bhi: box shrunk by each robot's radius, per robot (3, 3).
    """
    n1, n2, n3 = ax1.size, ay1.size, ay2.size
    ok3 = np.zeros((n2, n3), dtype=np.bool_)
    q3 = np.empty((n2, n3, 3))
    for j in prange(n2):
        y1 = ay1[j]
        for k in range(n3):
            y2 = ay2[k]
            x3 = A[1, 1] * y1 + A[1, 2] * y2 + b[1]
            y3 = A[2, 1] * y1 + A[2, 2] * y2 + b[2]
            s3 = x3 * x3 + y3 * y3 + 1.0
            if s3 > smin[2] and s3 <= smax[2]:
                qx, qy, inv = _unit_robot(P[2, 0], P[2, 1], L[2], x3, y3, s3)
                qz = inv
                if use_box and not _in_box(P1w, R, qx, qy, qz, blo[2], bhi[2]):
                    continue
                ok3[j, k] = True
                q3[j, k, 0] = qx
                q3[j, k, 1] = qy
                q3[j, k, 2] = qz
    # robot 2's tension: (c + a y2)^2 + y2^2 + 1 <= smax[1], a quadratic in y2
    a = A[0, 2]
    qa = a * a + 1.0
    for i in prange(n1):
        x1 = ax1[i]
        for j in range(n2):
            y1 = ay1[j]
            row = out[i, j]
            row[:] = False
            s1 = x1 * x1 + y1 * y1 + 1.0
            if not (s1 > smin[0] and s1 <= smax[0]):
                continue
            q1x, q1y, inv1 = _unit_robot(P[0, 0], P[0, 1], L[0], x1, y1, s1)
            q1z = inv1
            if use_box and not _in_box(P1w, R, q1x, q1y, q1z, blo[0], bhi[0]):
                continue
            c = A[0, 0] * x1 + A[0, 1] * y1 + b[0]
            qb = 2.0 * a * c
            qc = c * c + 1.0 - smax[1]
            disc = qb * qb - 4.0 * qa * qc
            if disc < 0.0:
                continue
            sq = np.sqrt(disc)
            k0 = max(_lower_index(ay2, (-qb - sq) / (2.0 * qa)) - 1, 0)
            k1 = min(_lower_index(ay2, (-qb + sq) / (2.0 * qa)) + 1, n3)
            for k in range(k0, k1):
                if not ok3[j, k]:
                    continue
                y2 = ay2[k]
                x2 = A[0, 0] * x1 + A[0, 1] * y1 + A[0, 2] * y2 + b[0]
                s2 = x2 * x2 + y2 * y2 + 1.0
                if not (s2 > smin[1] and s2 <= smax[1]):
                    continue
                dx = q1x - q3[j, k, 0]
                dy = q1y - q3[j, k, 1]
                dz = q1z - q3[j, k, 2]
                if not dx * dx + dy * dy + dz * dz > d2:
                    continue
                q2x, q2y, inv2 = _unit_robot(P[1, 0], P[1, 1], L[1], x2, y2, s2)
                q2z = inv2
                dx = q1x - q2x
                dy = q1y - q2y
                dz = q1z - q2z
                if not dx * dx + dy * dy + dz * dz > d2:
                    continue
                dx = q2x - q3[j, k, 0]
                dy = q2y - q3[j, k, 1]
                dz = q2z - q3[j, k, 2]
                if not dx * dx + dy * dy + dz * dz > d2:
                    continue
                if use_box and not _in_box(P1w, R, q2x, q2y, q2z, blo[1], bhi[1]):
                    continue
                row[k] = True
