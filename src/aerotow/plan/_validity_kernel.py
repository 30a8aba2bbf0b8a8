"""Compiled validity of planning states (numba): one loop over states, scalar code, early exits.

A state is s = (x, y, z, roll, pitch, yaw, x_hat1, y_hat1, y_hat2) (m, rad, normalized units).
The constants (frame B, the closed form's matrix, limits, room and boxes) come packed from
``aerotow.plan.validator.Checker``; the formulas are those of ``aerotow.statics.normalized`` and
``aerotow.statics.hessian``, written out per state. ``tests/test_plan.py`` compares every code
with the numpy reference on random states.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from aerotow.plan.codes import Q3_FLIPPED as FLIPPED
from aerotow.plan.codes import Q3_OBST_CABLE as OBST_CABLE
from aerotow.plan.codes import Q3_OBST_PLATE as OBST_PLATE
from aerotow.plan.codes import Q3_OBST_ROBOT as OBST_ROBOT
from aerotow.plan.codes import Q3_OK as OK
from aerotow.plan.codes import Q3_OVERLOAD as OVERLOAD
from aerotow.plan.codes import Q3_ROOM as ROOM
from aerotow.plan.codes import Q3_SEPARATION as SEPARATION
from aerotow.plan.codes import Q3_SLACK as SLACK
from aerotow.plan.codes import Q3_UNSTABLE as UNSTABLE

SCRATCH = 49


@njit(cache=True, inline="always", error_model="numpy")
def _box_point_dist2(px, py, pz, boxes, o):
    dx = max(boxes[o, 0, 0] - px, 0.0, px - boxes[o, 1, 0])
    dy = max(boxes[o, 0, 1] - py, 0.0, py - boxes[o, 1, 1])
    dz = max(boxes[o, 0, 2] - pz, 0.0, pz - boxes[o, 1, 2])
    return dx * dx + dy * dy + dz * dz


@njit(cache=True, inline="always", error_model="numpy")
def _segment_hits_box(w, i, j, boxes, o, c):
    """Does the segment from row i to row j of w meet box o grown by c (slab test)?"""
    t0, t1 = 0.0, 1.0
    for k in range(3):
        d = w[j, k] - w[i, k]
        a, b = boxes[o, 0, k] - c, boxes[o, 1, k] + c
        if abs(d) < 1e-15:
            if w[i, k] < a or w[i, k] > b:
                return False
        else:
            u, v = (a - w[i, k]) / d, (b - w[i, k]) / d
            if u > v:
                u, v = v, u
            t0, t1 = max(t0, u), min(t1, v)
            if t0 > t1:
                return False
    return True


@njit(cache=True, error_model="numpy", inline="always")
def _triangle_hits_box(t, r0, boxes, o, c):
    """Separating-axis test of the triangle in rows r0..r0+2 of t against box o grown by c;
    rows 40..48 of t are work space (no array views: they would cost reference counting)."""
    for k in range(3):
        t[40, k] = 0.5 * (boxes[o, 0, k] + boxes[o, 1, k])
        t[41, k] = 0.5 * (boxes[o, 1, k] - boxes[o, 0, k]) + c
    for i in range(3):
        for k in range(3):
            t[42 + i, k] = t[r0 + i, k] - t[40, k]
    # box face normals
    for k in range(3):
        mn = min(t[42 + 0, k], t[42 + 1, k], t[42 + 2, k])
        mx = max(t[42 + 0, k], t[42 + 1, k], t[42 + 2, k])
        if mn > t[41, k] or mx < -t[41, k]:
            return False
    # triangle normal
    for i in range(3):
        j = (i + 1) % 3
        for k in range(3):
            t[45 + i, k] = t[42 + j, k] - t[42 + i, k]
    nx = t[45 + 0, 1] * t[45 + 1, 2] - t[45 + 0, 2] * t[45 + 1, 1]
    ny = t[45 + 0, 2] * t[45 + 1, 0] - t[45 + 0, 0] * t[45 + 1, 2]
    nz = t[45 + 0, 0] * t[45 + 1, 1] - t[45 + 0, 1] * t[45 + 1, 0]
    d = nx * t[42 + 0, 0] + ny * t[42 + 0, 1] + nz * t[42 + 0, 2]
    r = t[41, 0] * abs(nx) + t[41, 1] * abs(ny) + t[41, 2] * abs(nz)
    if abs(d) > r:
        return False
    # edge x box-axis cross products
    for i in range(3):
        for k in range(3):
            t[48, 0] = t[48, 1] = t[48, 2] = 0.0
            # axis = e_i x unit_k
            if k == 0:
                t[48, 1], t[48, 2] = t[45 + i, 2], -t[45 + i, 1]
            elif k == 1:
                t[48, 0], t[48, 2] = -t[45 + i, 2], t[45 + i, 0]
            else:
                t[48, 0], t[48, 1] = t[45 + i, 1], -t[45 + i, 0]
            p0 = t[48, 0] * t[42 + 0, 0] + t[48, 1] * t[42 + 0, 1] + t[48, 2] * t[42 + 0, 2]
            p1 = t[48, 0] * t[42 + 1, 0] + t[48, 1] * t[42 + 1, 1] + t[48, 2] * t[42 + 1, 2]
            p2 = t[48, 0] * t[42 + 2, 0] + t[48, 1] * t[42 + 2, 1] + t[48, 2] * t[42 + 2, 2]
            r = t[41, 0] * abs(t[48, 0]) + t[41, 1] * abs(t[48, 1]) + t[41, 2] * abs(t[48, 2])
            if min(p0, p1, p2) > r or max(p0, p1, p2) < -r:
                return False
    return True


@njit(cache=True, error_model="numpy", inline="always")
def state_code(S, row, Rb, PB, cB, M3inv, L, att, lim, room, boxes, scratch):
    """Validity code of state S[row] (S: (N, 9)). Rb: (3, 3) body -> B; PB: (3, 3) attachments in B;
    cB: (3,) centre of mass in B; M3inv: (3, 3); L: (3,) cable lengths; att: (3, 3) attachments
    about the centre of mass, body; lim: (weight, lambda_min, lambda_max, d_min, radius,
    clearance, stability tolerance); room: (2, 3); boxes: (k, 2, 3); scratch: (SCRATCH, 3) work
    space (no allocation per state)."""
    weight, lmin, lmax, dmin, rad, clr, stol = (
        lim[0],
        lim[1],
        lim[2],
        lim[3],
        lim[4],
        lim[5],
        lim[6],
    )
    cr, sr = math.cos(S[row, 3]), math.sin(S[row, 3])
    cp, sp = math.cos(S[row, 4]), math.sin(S[row, 4])
    cy, sy = math.cos(S[row, 5]), math.sin(S[row, 5])
    # R = Rz(yaw) Ry(pitch) Rx(roll)
    R00, R01, R02 = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
    R10, R11, R12 = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
    R20, R21, R22 = -sp, cp * sr, cp * cr
    # R_WB = R Rb, as scalars
    W00 = R00 * Rb[0, 0] + R01 * Rb[1, 0] + R02 * Rb[2, 0]
    W01 = R00 * Rb[0, 1] + R01 * Rb[1, 1] + R02 * Rb[2, 1]
    W02 = R00 * Rb[0, 2] + R01 * Rb[1, 2] + R02 * Rb[2, 2]
    W10 = R10 * Rb[0, 0] + R11 * Rb[1, 0] + R12 * Rb[2, 0]
    W11 = R10 * Rb[0, 1] + R11 * Rb[1, 1] + R12 * Rb[2, 1]
    W12 = R10 * Rb[0, 2] + R11 * Rb[1, 2] + R12 * Rb[2, 2]
    W20 = R20 * Rb[0, 0] + R21 * Rb[1, 0] + R22 * Rb[2, 0]
    W21 = R20 * Rb[0, 1] + R21 * Rb[1, 1] + R22 * Rb[2, 1]
    W22 = R20 * Rb[0, 2] + R21 * Rb[1, 2] + R22 * Rb[2, 2]
    Gx, Gy, Gz = weight * W20, weight * W21, weight * W22
    if Gz <= 0.0:
        return FLIPPED
    r1 = cB[0] * Gz - cB[2] * Gx
    r2 = cB[1] * Gz - cB[2] * Gy
    mu0 = M3inv[0, 0] * Gz + M3inv[0, 1] * r1 + M3inv[0, 2] * r2
    mu1 = M3inv[1, 0] * Gz + M3inv[1, 1] * r1 + M3inv[1, 2] * r2
    mu2 = M3inv[2, 0] * Gz + M3inv[2, 1] * r1 + M3inv[2, 2] * r2
    if mu0 <= 0.0 or mu1 <= 0.0 or mu2 <= 0.0:
        return SLACK
    a2, a3, b3 = PB[1, 0], PB[2, 0], PB[2, 1]
    xh1, yh1, yh2 = S[row, 6], S[row, 7], S[row, 8]
    yh3 = (Gy - mu0 * yh1 - mu1 * yh2) / mu2
    xh3 = (mu1 * a2 * yh2 + mu2 * a3 * yh3 - (cB[0] * Gy - cB[1] * Gx)) / (mu2 * b3)
    xh2 = (Gx - mu0 * xh1 - mu2 * xh3) / mu1
    n0 = math.sqrt(xh1 * xh1 + yh1 * yh1 + 1.0)
    n1 = math.sqrt(xh2 * xh2 + yh2 * yh2 + 1.0)
    n2 = math.sqrt(xh3 * xh3 + yh3 * yh3 + 1.0)
    l0, l1, l2 = mu0 * n0, mu1 * n1, mu2 * n2
    if l0 <= lmin or l1 <= lmin or l2 <= lmin:
        return SLACK
    if l0 > lmax or l1 > lmax or l2 > lmax:
        return OVERLOAD
    # robots in B, then world: q = P1w + W qB, P1w = r - W cB
    P1x = S[row, 0] - (W00 * cB[0] + W01 * cB[1] + W02 * cB[2])
    P1y = S[row, 1] - (W10 * cB[0] + W11 * cB[1] + W12 * cB[2])
    P1z = S[row, 2] - (W20 * cB[0] + W21 * cB[1] + W22 * cB[2])
    for i in range(3):
        if i == 0:
            f, hx, hy = L[0] / n0, xh1, yh1
        elif i == 1:
            f, hx, hy = L[1] / n1, xh2, yh2
        else:
            f, hx, hy = L[2] / n2, xh3, yh3
        bx, by, bz = PB[i, 0] + f * hx, PB[i, 1] + f * hy, PB[i, 2] + f
        scratch[3 + i, 0] = P1x + W00 * bx + W01 * by + W02 * bz
        scratch[3 + i, 1] = P1y + W10 * bx + W11 * by + W12 * bz
        scratch[3 + i, 2] = P1z + W20 * bx + W21 * by + W22 * bz
    d2 = dmin * dmin
    for i in range(3):
        for j in range(i + 1, 3):
            dx, dy, dz = (
                scratch[3 + i, 0] - scratch[3 + j, 0],
                scratch[3 + i, 1] - scratch[3 + j, 1],
                scratch[3 + i, 2] - scratch[3 + j, 2],
            )
            if not dx * dx + dy * dy + dz * dz > d2:
                return SEPARATION
    # room: robots' spheres and the plate's corners (the cables lie between them: convex room)
    ext = rad + clr
    for i in range(3):
        for k in range(3):
            if scratch[3 + i, k] - ext < room[0, k] or scratch[3 + i, k] + ext > room[1, k]:
                return ROOM
    # attachment points (world) and lever arms b_i = p_i - r
    for i in range(3):
        scratch[6 + i, 0] = R00 * att[i, 0] + R01 * att[i, 1] + R02 * att[i, 2]
        scratch[6 + i, 1] = R10 * att[i, 0] + R11 * att[i, 1] + R12 * att[i, 2]
        scratch[6 + i, 2] = R20 * att[i, 0] + R21 * att[i, 1] + R22 * att[i, 2]
        for k in range(3):
            scratch[9 + i, k] = S[row, k] + scratch[6 + i, k]
            if scratch[9 + i, k] - clr < room[0, k] or scratch[9 + i, k] + clr > room[1, k]:
                return ROOM
    # obstacles; cables and the plate only where their bounding spheres come near the box
    ext2 = ext * ext
    cx = (scratch[9, 0] + scratch[9 + 1, 0] + scratch[9 + 2, 0]) / 3.0
    cy = (scratch[9, 1] + scratch[9 + 1, 1] + scratch[9 + 2, 1]) / 3.0
    cz = (scratch[9, 2] + scratch[9 + 1, 2] + scratch[9 + 2, 2]) / 3.0
    prad = 0.0
    for i in range(3):
        dx, dy, dz = scratch[9 + i, 0] - cx, scratch[9 + i, 1] - cy, scratch[9 + i, 2] - cz
        prad = max(prad, dx * dx + dy * dy + dz * dz)
    prad = math.sqrt(prad) + clr * 1.7320508075688772
    for o in range(boxes.shape[0]):
        for i in range(3):
            if (
                not _box_point_dist2(
                    scratch[3 + i, 0], scratch[3 + i, 1], scratch[3 + i, 2], boxes, o
                )
                > ext2
            ):
                return OBST_ROBOT
        for i in range(3):
            mx, my, mz = (
                0.5 * (scratch[3 + i, 0] + scratch[9 + i, 0]),
                0.5 * (scratch[3 + i, 1] + scratch[9 + i, 1]),
                0.5 * (scratch[3 + i, 2] + scratch[9 + i, 2]),
            )
            r = 0.5 * L[i] + clr * 1.7320508075688772
            if _box_point_dist2(mx, my, mz, boxes, o) <= r * r and _segment_hits_box(
                scratch, 3 + i, 9 + i, boxes, o, clr
            ):
                return OBST_CABLE
        if _box_point_dist2(cx, cy, cz, boxes, o) <= prad * prad and _triangle_hits_box(
            scratch, 9, boxes, o, clr
        ):
            return OBST_PLATE
    # stability: reduced Hessian on the tangent space dr = K dtheta, K = -E^-1 C
    lam = (l0, l1, l2)
    for r in range(3):
        scratch[21, r] = 0.0
        for k in range(3):
            scratch[18 + r, k] = 0.0
    ssum = 0.0
    for i in range(3):
        e0, e1, e2 = (
            scratch[9 + i, 0] - scratch[3 + i, 0],
            scratch[9 + i, 1] - scratch[3 + i, 1],
            scratch[9 + i, 2] - scratch[3 + i, 2],
        )
        c0, c1, c2 = scratch[6 + i, 0], scratch[6 + i, 1], scratch[6 + i, 2]
        scratch[12 + i, 0], scratch[12 + i, 1], scratch[12 + i, 2] = e0, e1, e2
        scratch[15 + i, 0] = c1 * e2 - c2 * e1
        scratch[15 + i, 1] = c2 * e0 - c0 * e2
        scratch[15 + i, 2] = c0 * e1 - c1 * e0
        w = lam[i] / L[i]
        ssum += w
        scratch[21, 0] += w * c0
        scratch[21, 1] += w * c1
        scratch[21, 2] += w * c2
        bb = c0 * c0 + c1 * c1 + c2 * c2
        eb = e0 * c0 + e1 * c1 + e2 * c2
        ev = (e0, e1, e2)
        cv = (c0, c1, c2)
        for r in range(3):
            for k in range(3):
                v = -cv[r] * cv[k] + 0.5 * (ev[r] * cv[k] + cv[r] * ev[k])
                if r == k:
                    v += bb - eb
                scratch[18 + r, k] += w * v
    det = (
        scratch[12, 0]
        * (scratch[12 + 1, 1] * scratch[12 + 2, 2] - scratch[12 + 1, 2] * scratch[12 + 2, 1])
        - scratch[12, 1]
        * (scratch[12 + 1, 0] * scratch[12 + 2, 2] - scratch[12 + 1, 2] * scratch[12 + 2, 0])
        + scratch[12, 2]
        * (scratch[12 + 1, 0] * scratch[12 + 2, 1] - scratch[12 + 1, 1] * scratch[12 + 2, 0])
    )
    if abs(det) < 1e-9 * L[0] * L[1] * L[2]:
        return UNSTABLE
    scratch[22, 0] = (
        scratch[12 + 1, 1] * scratch[12 + 2, 2] - scratch[12 + 1, 2] * scratch[12 + 2, 1]
    ) / det
    scratch[22, 1] = (
        scratch[12, 2] * scratch[12 + 2, 1] - scratch[12, 1] * scratch[12 + 2, 2]
    ) / det
    scratch[22, 2] = (
        scratch[12, 1] * scratch[12 + 1, 2] - scratch[12, 2] * scratch[12 + 1, 1]
    ) / det
    scratch[22 + 1, 0] = (
        scratch[12 + 1, 2] * scratch[12 + 2, 0] - scratch[12 + 1, 0] * scratch[12 + 2, 2]
    ) / det
    scratch[22 + 1, 1] = (
        scratch[12, 0] * scratch[12 + 2, 2] - scratch[12, 2] * scratch[12 + 2, 0]
    ) / det
    scratch[22 + 1, 2] = (
        scratch[12, 2] * scratch[12 + 1, 0] - scratch[12, 0] * scratch[12 + 1, 2]
    ) / det
    scratch[22 + 2, 0] = (
        scratch[12 + 1, 0] * scratch[12 + 2, 1] - scratch[12 + 1, 1] * scratch[12 + 2, 0]
    ) / det
    scratch[22 + 2, 1] = (
        scratch[12, 1] * scratch[12 + 2, 0] - scratch[12, 0] * scratch[12 + 2, 1]
    ) / det
    scratch[22 + 2, 2] = (
        scratch[12, 0] * scratch[12 + 1, 1] - scratch[12, 1] * scratch[12 + 1, 0]
    ) / det
    for r in range(3):
        for k in range(3):
            scratch[25 + r, k] = -(
                scratch[22 + r, 0] * scratch[15, k]
                + scratch[22 + r, 1] * scratch[15 + 1, k]
                + scratch[22 + r, 2] * scratch[15 + 2, k]
            )
    # [beta]x
    scratch[28, 0] = scratch[28 + 1, 1] = scratch[28 + 2, 2] = 0.0
    scratch[28, 1], scratch[28, 2] = -scratch[21, 2], scratch[21, 1]
    scratch[28 + 1, 0], scratch[28 + 1, 2] = scratch[21, 2], -scratch[21, 0]
    scratch[28 + 2, 0], scratch[28 + 2, 1] = -scratch[21, 1], scratch[21, 0]
    # Hr = s K^T K - K^T [beta]x + [beta]x^T... : H_rt = -[beta]x, H_tr = [beta]x
    for r in range(3):
        for k in range(3):
            v = scratch[18 + r, k]
            for j in range(3):
                v += (
                    ssum * scratch[25 + j, r] * scratch[25 + j, k]
                    - scratch[25 + j, r] * scratch[28 + j, k]
                    + scratch[28 + r, j] * scratch[25 + j, k]
                )
            scratch[31 + r, k] = v
    h00 = scratch[31, 0]
    h01 = 0.5 * (scratch[31, 1] + scratch[31 + 1, 0])
    h02 = 0.5 * (scratch[31, 2] + scratch[31 + 2, 0])
    h11 = scratch[31 + 1, 1]
    h12 = 0.5 * (scratch[31 + 1, 2] + scratch[31 + 2, 1])
    h22 = scratch[31 + 2, 2]
    m2 = h00 * h11 - h01 * h01
    m3 = (
        h00 * (h11 * h22 - h12 * h12)
        - h01 * (h01 * h22 - h12 * h02)
        + h02 * (h01 * h12 - h11 * h02)
    )
    if not (h00 > stol and m2 > stol * stol and m3 > stol * stol * stol):
        return UNSTABLE
    return OK


@njit(cache=True, error_model="numpy")
def states_codes(S, Rb, PB, cB, M3inv, L, att, lim, room, boxes):
    """Codes (N,) of states S (N, 9), one thread."""
    out = np.empty(S.shape[0], dtype=np.int64)
    scratch = np.empty((SCRATCH, 3))
    for k in range(S.shape[0]):
        out[k] = state_code(S, k, Rb, PB, cB, M3inv, L, att, lim, room, boxes, scratch)
    return out


@njit(cache=True, parallel=True, error_model="numpy")
def states_codes_parallel(S, Rb, PB, cB, M3inv, L, att, lim, room, boxes):
    """Codes (N,) of states S (N, 9) in chunks of 4096 over numba's threads."""
    n = S.shape[0]
    out = np.empty(n, dtype=np.int64)
    chunks = (n + 4095) // 4096
    for c in prange(chunks):
        scratch = np.empty((SCRATCH, 3))
        for k in range(c * 4096, min(n, (c + 1) * 4096)):
            out[k] = state_code(S, k, Rb, PB, cB, M3inv, L, att, lim, room, boxes, scratch)
    return out


@njit(cache=True, error_model="numpy")
def edge_code(s1, s2, steps, Rb, PB, cB, M3inv, L, att, lim, room, boxes):
    """First non-zero code along s1 -> s2 checked at steps + 1 evenly spaced states (ends
    included), and the index of that state (-1 when the whole edge is valid)."""
    scratch = np.empty((SCRATCH, 3))
    s = np.empty((1, 9))
    for k in range(steps + 1):
        f = k / steps if steps > 0 else 0.0
        for j in range(9):
            s[0, j] = s1[j] + f * (s2[j] - s1[j])
        c = state_code(s, 0, Rb, PB, cB, M3inv, L, att, lim, room, boxes, scratch)
        if c != OK:
            return c, k
    return OK, -1
