"""Compiled validity of planning states for any team (numba): payload pose + free force
coordinates, one loop over states, early exits.

A state is s = (x, y, z, roll, pitch, yaw, z_1 .. z_{3n-6}) (m, rad, units of m g). The cable
forces in the body frame are f = A^+ w + m g N z (``aerotow.statics.nullspace``), w the static
body wrench (R^T m g e3, 0) or, for timed samples, a given one per state (``W``, (N, 6); an
empty (0, 6) array means static). The constants come packed from
``aerotow.plan.forces.ForceChecker``; ``tests/test_plan_any_n.py`` compares every code with a
numpy route through the statics modules on random states.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from aerotow.plan._validity_kernel import _box_point_dist2, _segment_hits_box, _triangle_hits_box
from aerotow.plan.codes import (
    BELOW,
    OBST_CABLE,
    OBST_PLATE,
    OBST_ROBOT,
    OK,
    OVERLOAD,
    ROOM,
    SEPARATION,
    SLACK,
    THRUST,
    UNSTABLE,
)

# exports compiled ahead of time (aerotow._aot): name -> numba signature
_CONSTS = "f8[:,::1], f8[:,::1], f8[:,::1], f8[::1], f8[::1], f8[::1], i8[:,::1], f8[::1], f8[:,::1], f8[:,:,::1]"
AOT = {
    "states_codes": f"i8[::1](f8[:,::1], f8[:,::1], {_CONSTS})",
    "edge_code": f"UniTuple(i8, 2)(f8[::1], f8[::1], i8, {_CONSTS})",
}
SQRT3 = 1.7320508075688772


@njit(cache=True, error_model="numpy")
def _work(n):
    """Work arrays for one thread: F (n, 3) body forces, QP (2n, 3) robots then attachments,
    BW (n, 3) world lever arms, T (n,) tensions, tri (49, 3), H (18, 6: the Hessian and work
    space), J (n, 6)."""
    return (
        np.empty((n, 3)),
        np.empty((2 * n, 3)),
        np.empty((n, 3)),
        np.empty(n),
        np.empty((49, 3)),
        np.empty((18, 6)),
        np.empty((n, 6)),
    )


@njit(cache=True, error_model="numpy", inline="always")
def state_code(S, row, W, Ap, Nb, arms, nrm, L, mrg, tri, lim, room, boxes, F, QP, BW, T, tw, H, J):
    """Validity code of state S[row]. Ap: (3n, 6) A^+; Nb: (3n, m) null basis; arms: (n, 3) body
    lever arms; nrm: (3,) body normal of the attachment plane; L: (n,) cable lengths; mrg: (n,)
    robot weights, N; tri: (k, 3) attachment indices of the plate's triangles; lim: (weight,
    lambda_min, lambda_max, d_min, radius, clearance, stability tolerance, f_max, unused);
    room: (2, 3); boxes: (k, 2, 3); the rest: work arrays of ``_work``."""
    n = arms.shape[0]
    m = Nb.shape[1]
    weight, lmin, lmax, dmin, rad, clr, stol, fmax = (
        lim[0], lim[1], lim[2], lim[3], lim[4], lim[5], lim[6], lim[7],
    )  # fmt: skip
    cr, sr = math.cos(S[row, 3]), math.sin(S[row, 3])
    cp, sp = math.cos(S[row, 4]), math.sin(S[row, 4])
    cy, sy = math.cos(S[row, 5]), math.sin(S[row, 5])
    R00, R01, R02 = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
    R10, R11, R12 = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
    R20, R21, R22 = -sp, cp * sr, cp * cr
    if W.shape[0] == 0:
        w0, w1, w2, w3, w4, w5 = weight * R20, weight * R21, weight * R22, 0.0, 0.0, 0.0
    else:
        w0, w1, w2 = W[row, 0], W[row, 1], W[row, 2]
        w3, w4, w5 = W[row, 3], W[row, 4], W[row, 5]
    # forces, tensions, the side of the attachment plane, thrust
    for i in range(n):
        for k in range(3):
            r = 3 * i + k
            v = (
                Ap[r, 0] * w0 + Ap[r, 1] * w1 + Ap[r, 2] * w2
                + Ap[r, 3] * w3 + Ap[r, 4] * w4 + Ap[r, 5] * w5
            )  # fmt: skip
            for j in range(m):
                v += weight * Nb[r, j] * S[row, 6 + j]
            F[i, k] = v
    for i in range(n):
        if F[i, 0] * nrm[0] + F[i, 1] * nrm[1] + F[i, 2] * nrm[2] <= 0.0:
            return BELOW
    for i in range(n):
        T[i] = math.sqrt(F[i, 0] * F[i, 0] + F[i, 1] * F[i, 1] + F[i, 2] * F[i, 2])
        if T[i] <= lmin:
            return SLACK
    for i in range(n):
        if T[i] > lmax:
            return OVERLOAD
    for i in range(n):
        fx = R00 * F[i, 0] + R01 * F[i, 1] + R02 * F[i, 2]
        fy = R10 * F[i, 0] + R11 * F[i, 1] + R12 * F[i, 2]
        fz = R20 * F[i, 0] + R21 * F[i, 1] + R22 * F[i, 2] + mrg[i]
        if fx * fx + fy * fy + fz * fz > fmax * fmax:
            return THRUST
    # attachment points, lever arms and robots in the world
    for i in range(n):
        bx = R00 * arms[i, 0] + R01 * arms[i, 1] + R02 * arms[i, 2]
        by = R10 * arms[i, 0] + R11 * arms[i, 1] + R12 * arms[i, 2]
        bz = R20 * arms[i, 0] + R21 * arms[i, 1] + R22 * arms[i, 2]
        BW[i, 0], BW[i, 1], BW[i, 2] = bx, by, bz
        QP[n + i, 0], QP[n + i, 1], QP[n + i, 2] = S[row, 0] + bx, S[row, 1] + by, S[row, 2] + bz
        f = L[i] / T[i]
        ux = R00 * F[i, 0] + R01 * F[i, 1] + R02 * F[i, 2]
        uy = R10 * F[i, 0] + R11 * F[i, 1] + R12 * F[i, 2]
        uz = R20 * F[i, 0] + R21 * F[i, 1] + R22 * F[i, 2]
        QP[i, 0] = QP[n + i, 0] + f * ux
        QP[i, 1] = QP[n + i, 1] + f * uy
        QP[i, 2] = QP[n + i, 2] + f * uz
    d2 = dmin * dmin
    for i in range(n):
        for j in range(i + 1, n):
            dx, dy, dz = QP[i, 0] - QP[j, 0], QP[i, 1] - QP[j, 1], QP[i, 2] - QP[j, 2]
            if not dx * dx + dy * dy + dz * dz > d2:
                return SEPARATION
    ext = rad + clr
    for i in range(n):
        for k in range(3):
            if QP[i, k] - ext < room[0, k] or QP[i, k] + ext > room[1, k]:
                return ROOM
            if QP[n + i, k] - clr < room[0, k] or QP[n + i, k] + clr > room[1, k]:
                return ROOM
    if boxes.shape[0] > 0:
        ext2 = ext * ext
        cx = cy_ = cz = 0.0
        for i in range(n):
            cx += QP[n + i, 0] / n
            cy_ += QP[n + i, 1] / n
            cz += QP[n + i, 2] / n
        prad = 0.0
        for i in range(n):
            dx, dy, dz = QP[n + i, 0] - cx, QP[n + i, 1] - cy_, QP[n + i, 2] - cz
            prad = max(prad, dx * dx + dy * dy + dz * dz)
        prad = math.sqrt(prad) + clr * SQRT3
        for o in range(boxes.shape[0]):
            for i in range(n):
                if not _box_point_dist2(QP[i, 0], QP[i, 1], QP[i, 2], boxes, o) > ext2:
                    return OBST_ROBOT
            for i in range(n):
                mx = 0.5 * (QP[i, 0] + QP[n + i, 0])
                my = 0.5 * (QP[i, 1] + QP[n + i, 1])
                mz = 0.5 * (QP[i, 2] + QP[n + i, 2])
                r = 0.5 * L[i] + clr * SQRT3
                if _box_point_dist2(mx, my, mz, boxes, o) <= r * r and _segment_hits_box(
                    QP, i, n + i, boxes, o, clr
                ):
                    return OBST_CABLE
            if _box_point_dist2(cx, cy_, cz, boxes, o) <= prad * prad:
                for t in range(tri.shape[0]):
                    for a in range(3):
                        for k in range(3):
                            tw[a, k] = QP[n + tri[t, a], k]
                    if _triangle_hits_box(tw, 0, boxes, o, clr):
                        return OBST_PLATE
    # stability of the all-taut rest: the Lagrangian Hessian (aerotow.statics.hessian) on the
    # tangent space of the taut cables (rigid for n >= 6 when the constraints have rank 6)
    for a in range(6):
        for b in range(6):
            H[a, b] = 0.0
    for i in range(n):
        e0, e1, e2 = QP[n + i, 0] - QP[i, 0], QP[n + i, 1] - QP[i, 1], QP[n + i, 2] - QP[i, 2]
        b0, b1, b2 = BW[i, 0], BW[i, 1], BW[i, 2]
        J[i, 0], J[i, 1], J[i, 2] = e0, e1, e2
        J[i, 3] = b1 * e2 - b2 * e1
        J[i, 4] = b2 * e0 - b0 * e2
        J[i, 5] = b0 * e1 - b1 * e0
        w = T[i] / L[i]
        bb = b0 * b0 + b1 * b1 + b2 * b2
        eb = e0 * b0 + e1 * b1 + e2 * b2
        H[0, 0] += w
        H[1, 1] += w
        H[2, 2] += w
        # H_rt = -w [b]x, H_tr = w [b]x
        H[0, 4] += -w * (-b2)
        H[0, 5] += -w * b1
        H[1, 3] += -w * b2
        H[1, 5] += -w * (-b0)
        H[2, 3] += -w * (-b1)
        H[2, 4] += -w * b0
        ev = (e0, e1, e2)
        bv = (b0, b1, b2)
        for r in range(3):
            for k in range(3):
                v = -bv[r] * bv[k] + 0.5 * (ev[r] * bv[k] + bv[r] * ev[k])
                if r == k:
                    v += bb - eb
                H[3 + r, 3 + k] += w * v
    for r in range(3):
        for k in range(3):
            H[3 + k, r] = H[r, 3 + k]  # H_tr = H_rt^T
    return OK if _taut_stable(J, H, n, stol) else UNSTABLE


@njit(cache=True, error_model="numpy", inline="always")
def _taut_stable(J, H, n, stol):
    """Is the Lagrangian Hessian H (rows 0-5 of an (18, 6) array; rows 6-17 are work space)
    positive definite (smallest eigenvalue above stol) on the null space of the taut-cable
    rows J (n, 6, overwritten)? The null space by Gauss-Jordan elimination with partial
    pivoting (pivots below 1e-7 of the largest entry count as zero), orthonormalised by
    Gram-Schmidt, the reduced Hessian tested by a Cholesky factorisation of Hr - stol 1; no
    allocation, no LAPACK call. No null space (six or more independent cables): rigid, stable."""
    scale = 0.0
    for i in range(n):
        for c in range(6):
            scale = max(scale, abs(J[i, c]))
    tol = 1e-7 * scale
    r = 0
    for c in range(6):
        H[17, c] = -1.0  # pivot row of column c (-1: free)
    for c in range(6):
        if r == n:
            break
        p, best = r, abs(J[r, c])
        for i in range(r + 1, n):
            if abs(J[i, c]) > best:
                p, best = i, abs(J[i, c])
        if best <= tol:
            continue
        for k in range(6):
            J[r, k], J[p, k] = J[p, k], J[r, k]
        piv = J[r, c]
        for k in range(6):
            J[r, k] /= piv
        for i in range(n):
            if i != r and J[i, c] != 0.0:
                f = J[i, c]
                for k in range(6):
                    J[i, k] -= f * J[r, k]
        H[17, c] = r
        r += 1
    d = 0
    for f in range(6):  # one null vector per free column, in rows 6.. of H
        if H[17, f] >= 0.0:
            continue
        row = 6 + d
        for k in range(6):
            H[row, k] = 0.0
        H[row, f] = 1.0
        for c in range(6):
            if H[17, c] >= 0.0:
                H[row, c] = -J[int(H[17, c]), f]
        for q in range(6, row):  # Gram-Schmidt against the earlier ones
            dot = 0.0
            for k in range(6):
                dot += H[row, k] * H[q, k]
            for k in range(6):
                H[row, k] -= dot * H[q, k]
        nn = 0.0
        for k in range(6):
            nn += H[row, k] * H[row, k]
        nn = math.sqrt(nn)
        for k in range(6):
            H[row, k] /= nn
        d += 1
    if d == 0:
        return True
    # Hr = K H K^T - stol 1 in rows 12..12+d (columns 0..d), then Cholesky in place
    for a in range(d):
        for b in range(d):
            v = 0.0
            for i in range(6):
                hv = 0.0
                for j in range(6):
                    hv += 0.5 * (H[i, j] + H[j, i]) * H[6 + b, j]
                v += H[6 + a, i] * hv
            H[12 + a, b] = v - (stol if a == b else 0.0)
    for j in range(d):
        v = H[12 + j, j]
        for k in range(j):
            v -= H[12 + j, k] * H[12 + j, k]
        if not v > 0.0:
            return False
        v = math.sqrt(v)
        H[12 + j, j] = v
        for i in range(j + 1, d):
            w = H[12 + i, j]
            for k in range(j):
                w -= H[12 + i, k] * H[12 + j, k]
            H[12 + i, j] = w / v
    return True


@njit(cache=True, error_model="numpy")
def states_codes(S, W, Ap, Nb, arms, nrm, L, mrg, tri, lim, room, boxes):
    """Codes (N,) of states S (N, 6 + m), one thread; W: (N, 6) body wrenches or (0, 6)."""
    out = np.empty(S.shape[0], dtype=np.int64)
    F, QP, BW, T, tw, H, J = _work(arms.shape[0])
    for k in range(S.shape[0]):
        out[k] = state_code(
            S, k, W, Ap, Nb, arms, nrm, L, mrg, tri, lim, room, boxes, F, QP, BW, T, tw, H, J
        )
    return out


@njit(cache=True, parallel=True, error_model="numpy")
def states_codes_parallel(S, W, Ap, Nb, arms, nrm, L, mrg, tri, lim, room, boxes):
    """Codes (N,) of states S in chunks of 4096 over numba's threads."""
    n = S.shape[0]
    out = np.empty(n, dtype=np.int64)
    chunks = (n + 4095) // 4096
    for c in prange(chunks):
        F, QP, BW, T, tw, H, J = _work(arms.shape[0])
        for k in range(c * 4096, min(n, (c + 1) * 4096)):
            out[k] = state_code(
                S, k, W, Ap, Nb, arms, nrm, L, mrg, tri, lim, room, boxes, F, QP, BW, T, tw, H, J
            )
    return out


@njit(cache=True, error_model="numpy")
def edge_code(s1, s2, steps, Ap, Nb, arms, nrm, L, mrg, tri, lim, room, boxes):
    """First non-zero code along s1 -> s2 at steps + 1 evenly spaced states (ends included) and
    the index of that state (-1 when the whole edge is valid); static wrenches."""
    F, QP, BW, T, tw, H, J = _work(arms.shape[0])
    d = s1.shape[0]
    s = np.empty((1, d))
    W = np.empty((0, 6))
    for k in range(steps + 1):
        f = k / steps if steps > 0 else 0.0
        for j in range(d):
            s[0, j] = s1[j] + f * (s2[j] - s1[j])
        c = state_code(
            s, 0, W, Ap, Nb, arms, nrm, L, mrg, tri, lim, room, boxes, F, QP, BW, T, tw, H, J
        )
        if c != OK:
            return c, k
    return OK, -1
