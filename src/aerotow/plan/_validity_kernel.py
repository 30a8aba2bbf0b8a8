"""Compiled validity of planning states (numba): one loop over states, scalar code, early exits.

A state is s = (x, y, z, roll, pitch, yaw, x_hat1, y_hat1, y_hat2) (m, rad, normalized units).
The constants (frame B, the closed form's matrix, limits, room and boxes) come packed from
``aerotow.plan.validity.Checker``; the formulas are those of ``aerotow.statics.normalized`` and
``aerotow.statics.hessian``, written out per state. ``tests/test_plan.py`` compares every code
with the numpy reference on random states.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

SCRATCH = 49
OK, FLIPPED, SLACK, OVERLOAD, SEPARATION, UNSTABLE, ROOM, OBST_ROBOT, OBST_CABLE, OBST_PLATE = (
    range(10)
)


@njit(cache=True, inline="always", error_model="numpy")
def _box_point_dist2(px, py, pz, lo, hi):
    dx = max(lo[0] - px, 0.0, px - hi[0])
    dy = max(lo[1] - py, 0.0, py - hi[1])
    dz = max(lo[2] - pz, 0.0, pz - hi[2])
    return dx * dx + dy * dy + dz * dz


@njit(cache=True, inline="always", error_model="numpy")
def _segment_hits_box(p, q, lo, hi, c):
    """Does the segment p -> q meet the box [lo - c, hi + c] (slab test)?"""
    t0, t1 = 0.0, 1.0
    for k in range(3):
        d = q[k] - p[k]
        a, b = lo[k] - c, hi[k] + c
        if abs(d) < 1e-15:
            if p[k] < a or p[k] > b:
                return False
        else:
            u, v = (a - p[k]) / d, (b - p[k]) / d
            if u > v:
                u, v = v, u
            t0, t1 = max(t0, u), min(t1, v)
            if t0 > t1:
                return False
    return True


@njit(cache=True, error_model="numpy")
def _triangle_hits_box(v, lo, hi, c, tmp):
    """Separating-axis test of the triangle v (3, 3) against the box [lo - c, hi + c]; tmp:
    (9, 3) work space."""
    ctr = tmp[0]
    h = tmp[1]
    for k in range(3):
        ctr[k] = 0.5 * (lo[k] + hi[k])
        h[k] = 0.5 * (hi[k] - lo[k]) + c
    w = tmp[2:5]
    for i in range(3):
        for k in range(3):
            w[i, k] = v[i, k] - ctr[k]
    # box face normals
    for k in range(3):
        mn = min(w[0, k], w[1, k], w[2, k])
        mx = max(w[0, k], w[1, k], w[2, k])
        if mn > h[k] or mx < -h[k]:
            return False
    # triangle normal
    e = tmp[5:8]
    for i in range(3):
        j = (i + 1) % 3
        for k in range(3):
            e[i, k] = w[j, k] - w[i, k]
    nx = e[0, 1] * e[1, 2] - e[0, 2] * e[1, 1]
    ny = e[0, 2] * e[1, 0] - e[0, 0] * e[1, 2]
    nz = e[0, 0] * e[1, 1] - e[0, 1] * e[1, 0]
    d = nx * w[0, 0] + ny * w[0, 1] + nz * w[0, 2]
    r = h[0] * abs(nx) + h[1] * abs(ny) + h[2] * abs(nz)
    if abs(d) > r:
        return False
    # edge x box-axis cross products
    for i in range(3):
        for k in range(3):
            ax = tmp[8]
            ax[0] = ax[1] = ax[2] = 0.0
            # axis = e_i x unit_k
            if k == 0:
                ax[1], ax[2] = e[i, 2], -e[i, 1]
            elif k == 1:
                ax[0], ax[2] = -e[i, 2], e[i, 0]
            else:
                ax[0], ax[1] = e[i, 1], -e[i, 0]
            p0 = ax[0] * w[0, 0] + ax[1] * w[0, 1] + ax[2] * w[0, 2]
            p1 = ax[0] * w[1, 0] + ax[1] * w[1, 1] + ax[2] * w[1, 2]
            p2 = ax[0] * w[2, 0] + ax[1] * w[2, 1] + ax[2] * w[2, 2]
            r = h[0] * abs(ax[0]) + h[1] * abs(ax[1]) + h[2] * abs(ax[2])
            if min(p0, p1, p2) > r or max(p0, p1, p2) < -r:
                return False
    return True


@njit(cache=True, error_model="numpy", inline="always")
def state_code(s, Rb, PB, cB, M3inv, L, att, lim, room, boxes, scratch):
    """Validity code of one state s (9,). Rb: (3, 3) body -> B; PB: (3, 3) attachments in B;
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
    cr, sr = math.cos(s[3]), math.sin(s[3])
    cp, sp = math.cos(s[4]), math.sin(s[4])
    cy, sy = math.cos(s[5]), math.sin(s[5])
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
    xh1, yh1, yh2 = s[6], s[7], s[8]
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
    q = scratch[3:6]
    P1x = s[0] - (W00 * cB[0] + W01 * cB[1] + W02 * cB[2])
    P1y = s[1] - (W10 * cB[0] + W11 * cB[1] + W12 * cB[2])
    P1z = s[2] - (W20 * cB[0] + W21 * cB[1] + W22 * cB[2])
    for i in range(3):
        if i == 0:
            f, hx, hy = L[0] / n0, xh1, yh1
        elif i == 1:
            f, hx, hy = L[1] / n1, xh2, yh2
        else:
            f, hx, hy = L[2] / n2, xh3, yh3
        bx, by, bz = PB[i, 0] + f * hx, PB[i, 1] + f * hy, PB[i, 2] + f
        q[i, 0] = P1x + W00 * bx + W01 * by + W02 * bz
        q[i, 1] = P1y + W10 * bx + W11 * by + W12 * bz
        q[i, 2] = P1z + W20 * bx + W21 * by + W22 * bz
    d2 = dmin * dmin
    for i in range(3):
        for j in range(i + 1, 3):
            dx, dy, dz = q[i, 0] - q[j, 0], q[i, 1] - q[j, 1], q[i, 2] - q[j, 2]
            if not dx * dx + dy * dy + dz * dz > d2:
                return SEPARATION
    # room: robots' spheres and the plate's corners (the cables lie between them: convex room)
    ext = rad + clr
    for i in range(3):
        for k in range(3):
            if q[i, k] - ext < room[0, k] or q[i, k] + ext > room[1, k]:
                return ROOM
    # attachment points (world) and lever arms b_i = p_i - r
    b = scratch[6:9]
    p = scratch[9:12]
    for i in range(3):
        b[i, 0] = R00 * att[i, 0] + R01 * att[i, 1] + R02 * att[i, 2]
        b[i, 1] = R10 * att[i, 0] + R11 * att[i, 1] + R12 * att[i, 2]
        b[i, 2] = R20 * att[i, 0] + R21 * att[i, 1] + R22 * att[i, 2]
        for k in range(3):
            p[i, k] = s[k] + b[i, k]
            if p[i, k] - clr < room[0, k] or p[i, k] + clr > room[1, k]:
                return ROOM
    # obstacles; cables and the plate only where their bounding spheres come near the box
    ext2 = ext * ext
    cx = (p[0, 0] + p[1, 0] + p[2, 0]) / 3.0
    cy = (p[0, 1] + p[1, 1] + p[2, 1]) / 3.0
    cz = (p[0, 2] + p[1, 2] + p[2, 2]) / 3.0
    prad = 0.0
    for i in range(3):
        dx, dy, dz = p[i, 0] - cx, p[i, 1] - cy, p[i, 2] - cz
        prad = max(prad, dx * dx + dy * dy + dz * dz)
    prad = math.sqrt(prad) + clr * 1.7320508075688772
    for o in range(boxes.shape[0]):
        lo, hi = boxes[o, 0], boxes[o, 1]
        for i in range(3):
            if not _box_point_dist2(q[i, 0], q[i, 1], q[i, 2], lo, hi) > ext2:
                return OBST_ROBOT
        for i in range(3):
            mx, my, mz = (
                0.5 * (q[i, 0] + p[i, 0]),
                0.5 * (q[i, 1] + p[i, 1]),
                0.5 * (q[i, 2] + p[i, 2]),
            )
            r = 0.5 * L[i] + clr * 1.7320508075688772
            if _box_point_dist2(mx, my, mz, lo, hi) <= r * r and _segment_hits_box(
                q[i], p[i], lo, hi, clr
            ):
                return OBST_CABLE
        if _box_point_dist2(cx, cy, cz, lo, hi) <= prad * prad and _triangle_hits_box(
            p, lo, hi, clr, scratch[40:49]
        ):
            return OBST_PLATE
    # stability: reduced Hessian on the tangent space dr = K dtheta, K = -E^-1 C
    lam = (l0, l1, l2)
    E = scratch[12:15]
    C = scratch[15:18]
    Htt = scratch[18:21]
    beta = scratch[21]
    for r in range(3):
        beta[r] = 0.0
        for k in range(3):
            Htt[r, k] = 0.0
    ssum = 0.0
    for i in range(3):
        e0, e1, e2 = p[i, 0] - q[i, 0], p[i, 1] - q[i, 1], p[i, 2] - q[i, 2]
        c0, c1, c2 = b[i, 0], b[i, 1], b[i, 2]
        E[i, 0], E[i, 1], E[i, 2] = e0, e1, e2
        C[i, 0] = c1 * e2 - c2 * e1
        C[i, 1] = c2 * e0 - c0 * e2
        C[i, 2] = c0 * e1 - c1 * e0
        w = lam[i] / L[i]
        ssum += w
        beta[0] += w * c0
        beta[1] += w * c1
        beta[2] += w * c2
        bb = c0 * c0 + c1 * c1 + c2 * c2
        eb = e0 * c0 + e1 * c1 + e2 * c2
        ev = (e0, e1, e2)
        cv = (c0, c1, c2)
        for r in range(3):
            for k in range(3):
                v = -cv[r] * cv[k] + 0.5 * (ev[r] * cv[k] + cv[r] * ev[k])
                if r == k:
                    v += bb - eb
                Htt[r, k] += w * v
    det = (
        E[0, 0] * (E[1, 1] * E[2, 2] - E[1, 2] * E[2, 1])
        - E[0, 1] * (E[1, 0] * E[2, 2] - E[1, 2] * E[2, 0])
        + E[0, 2] * (E[1, 0] * E[2, 1] - E[1, 1] * E[2, 0])
    )
    if abs(det) < 1e-9 * L[0] * L[1] * L[2]:
        return UNSTABLE
    inv = scratch[22:25]
    inv[0, 0] = (E[1, 1] * E[2, 2] - E[1, 2] * E[2, 1]) / det
    inv[0, 1] = (E[0, 2] * E[2, 1] - E[0, 1] * E[2, 2]) / det
    inv[0, 2] = (E[0, 1] * E[1, 2] - E[0, 2] * E[1, 1]) / det
    inv[1, 0] = (E[1, 2] * E[2, 0] - E[1, 0] * E[2, 2]) / det
    inv[1, 1] = (E[0, 0] * E[2, 2] - E[0, 2] * E[2, 0]) / det
    inv[1, 2] = (E[0, 2] * E[1, 0] - E[0, 0] * E[1, 2]) / det
    inv[2, 0] = (E[1, 0] * E[2, 1] - E[1, 1] * E[2, 0]) / det
    inv[2, 1] = (E[0, 1] * E[2, 0] - E[0, 0] * E[2, 1]) / det
    inv[2, 2] = (E[0, 0] * E[1, 1] - E[0, 1] * E[1, 0]) / det
    K = scratch[25:28]
    for r in range(3):
        for k in range(3):
            K[r, k] = -(inv[r, 0] * C[0, k] + inv[r, 1] * C[1, k] + inv[r, 2] * C[2, k])
    # [beta]x
    Bx = scratch[28:31]
    Bx[0, 0] = Bx[1, 1] = Bx[2, 2] = 0.0
    Bx[0, 1], Bx[0, 2] = -beta[2], beta[1]
    Bx[1, 0], Bx[1, 2] = beta[2], -beta[0]
    Bx[2, 0], Bx[2, 1] = -beta[1], beta[0]
    # Hr = s K^T K - K^T [beta]x + [beta]x^T... : H_rt = -[beta]x, H_tr = [beta]x
    Hr = scratch[31:34]
    for r in range(3):
        for k in range(3):
            v = Htt[r, k]
            for j in range(3):
                v += ssum * K[j, r] * K[j, k] - K[j, r] * Bx[j, k] + Bx[r, j] * K[j, k]
            Hr[r, k] = v
    h00 = Hr[0, 0]
    h01 = 0.5 * (Hr[0, 1] + Hr[1, 0])
    h02 = 0.5 * (Hr[0, 2] + Hr[2, 0])
    h11 = Hr[1, 1]
    h12 = 0.5 * (Hr[1, 2] + Hr[2, 1])
    h22 = Hr[2, 2]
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
        out[k] = state_code(S[k], Rb, PB, cB, M3inv, L, att, lim, room, boxes, scratch)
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
            out[k] = state_code(S[k], Rb, PB, cB, M3inv, L, att, lim, room, boxes, scratch)
    return out


@njit(cache=True, error_model="numpy")
def edge_code(s1, s2, steps, Rb, PB, cB, M3inv, L, att, lim, room, boxes):
    """First non-zero code along s1 -> s2 checked at steps + 1 evenly spaced states (ends
    included), and the index of that state (-1 when the whole edge is valid)."""
    scratch = np.empty((SCRATCH, 3))
    s = np.empty(9)
    for k in range(steps + 1):
        f = k / steps if steps > 0 else 0.0
        for j in range(9):
            s[j] = s1[j] + f * (s2[j] - s1[j])
        c = state_code(s, Rb, PB, cB, M3inv, L, att, lim, room, boxes, scratch)
        if c != OK:
            return c, k
    return OK, -1
