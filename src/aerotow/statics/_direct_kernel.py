"""Compiled Newton iterations for equilibria of a payload on rigid cables (numba).

Unknowns: centre-of-mass position r, orientation R (updated multiplicatively, R <- exp([dtheta]x) R,
dtheta in world axes) and the tensions lambda_i of the taut cables i in S. Equations, scaled to be
dimensionless or in metres:

    c_i = (|d_i|^2 - l_i^2) / (2 l_i)                      i in S       (cable i at its length)
    f   = sum_S lambda_i u_i / (m g) - e3                                 (force balance)
    t   = sum_S lambda_i b_i x u_i / (m g L)                             (moments about C)

with b_i = R a_i (a_i = P_i - C in the body), p_i = r + b_i, d_i = q_i - p_i, u_i = d_i / l_i and L a
payload length scale. With dp_i = dr - [b_i]x dtheta the exact Jacobian is

    dc_i/dr = -u_i^T                 dc_i/dtheta = (u_i x b_i)^T
    df/dr   = -(1/mg) sum mu_i I     df/dtheta   = (1/mg) sum mu_i [b_i]x        df/dlambda_i = u_i/mg
    dt/dr   = -(1/mgL) sum mu_i [b_i]x
    dt/dtheta = (1/mgL) sum mu_i [q_i - r]x [b_i]x                              dt/dlambda_i = b_i x u_i/(mgL)

with mu_i = lambda_i / l_i. Tests check it against finite differences of ``residual``.
"""

from __future__ import annotations

import numpy as np
from numba import njit as _njit
from numba import prange

# exports compiled ahead of time (aerotow._aot): name -> numba signature
_NEWTON = (
    "f8[:,::1], f8[:,:,::1], f8[:,::1], f8[:,::1], f8[:,::1], f8[::1], i8[::1], f8, f8, f8, i8, "
    "f8[:,::1]"
)
AOT = {
    "jacobian": "f8[:,::1](f8[::1], f8[:,::1], f8[::1], f8[:,::1], f8[:,::1], f8[::1], i8[::1], "
    "f8, f8)",
    "newton_batch_serial": "Tuple((f8[:,::1], f8[:,:,::1], f8[:,::1], f8[::1], b1[::1]))"
    f"({_NEWTON})",
}

#: Reassociation and contraction are harmless for Newton iterations; NaN/inf semantics are kept.
_FAST = {"contract", "arcp", "reassoc", "nsz"}


def njit(*args, **kw):
    kw.setdefault("fastmath", _FAST)
    kw.setdefault("error_model", "numpy")
    return _njit(*args, **kw)


@njit(cache=True)
def skew(v):
    out = np.zeros((3, 3))
    out[0, 1] = -v[2]
    out[0, 2] = v[1]
    out[1, 0] = v[2]
    out[1, 2] = -v[0]
    out[2, 0] = -v[1]
    out[2, 1] = v[0]
    return out


@njit(cache=True)
def expm_so3(w):
    """Rodrigues: exp([w]x)."""
    th = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    K = skew(w)
    if th < 1e-12:
        return np.eye(3) + K + 0.5 * K @ K
    return np.eye(3) + np.sin(th) / th * K + (1.0 - np.cos(th)) / (th * th) * K @ K


@njit(cache=True)
def _fill(r, R, lam, a, q, lengths, taut, mg, Ls, F, J, want_j):
    """Residual into F (6 + k,) and, if want_j, the exact Jacobian into J; no allocations."""
    k = taut.size
    F[:] = 0.0
    if want_j:
        J[:, :] = 0.0
    for s in range(k):
        i = taut[s]
        b0 = R[0, 0] * a[i, 0] + R[0, 1] * a[i, 1] + R[0, 2] * a[i, 2]
        b1 = R[1, 0] * a[i, 0] + R[1, 1] * a[i, 1] + R[1, 2] * a[i, 2]
        b2 = R[2, 0] * a[i, 0] + R[2, 1] * a[i, 1] + R[2, 2] * a[i, 2]
        d0 = q[i, 0] - r[0] - b0
        d1 = q[i, 1] - r[1] - b1
        d2 = q[i, 2] - r[2] - b2
        li = lengths[i]
        u0, u1, u2 = d0 / li, d1 / li, d2 / li
        # b x u
        c0 = b1 * u2 - b2 * u1
        c1 = b2 * u0 - b0 * u2
        c2 = b0 * u1 - b1 * u0
        F[6 + s] = (d0 * d0 + d1 * d1 + d2 * d2 - li * li) / (2.0 * li)
        lf = lam[s] / mg
        lm = lam[s] / (mg * Ls)
        F[0] += lf * u0
        F[1] += lf * u1
        F[2] += lf * u2
        F[3] += lm * c0
        F[4] += lm * c1
        F[5] += lm * c2
        if want_j:
            mu = lam[s] / li
            J[6 + s, 0] = -u0
            J[6 + s, 1] = -u1
            J[6 + s, 2] = -u2
            J[6 + s, 3] = -c0  # u x b = -(b x u)
            J[6 + s, 4] = -c1
            J[6 + s, 5] = -c2
            f = mu / mg
            J[0, 0] -= f
            J[1, 1] -= f
            J[2, 2] -= f
            # + f [b]x
            J[0, 4] -= f * b2
            J[0, 5] += f * b1
            J[1, 3] += f * b2
            J[1, 5] -= f * b0
            J[2, 3] -= f * b1
            J[2, 4] += f * b0
            J[0, 6 + s] = u0 / mg
            J[1, 6 + s] = u1 / mg
            J[2, 6 + s] = u2 / mg
            m = mu / (mg * Ls)
            # - m [b]x
            J[3, 1] += m * b2
            J[3, 2] -= m * b1
            J[4, 0] -= m * b2
            J[4, 2] += m * b0
            J[5, 0] += m * b1
            J[5, 1] -= m * b0
            # + m [w]x [b]x with w = q_i - r: ([w]x[b]x)_jk = b_j w_k - (w.b) delta_jk
            w0 = q[i, 0] - r[0]
            w1 = q[i, 1] - r[1]
            w2 = q[i, 2] - r[2]
            wb = w0 * b0 + w1 * b1 + w2 * b2
            bb = (b0, b1, b2)
            ww = (w0, w1, w2)
            for j in range(3):
                for kk in range(3):
                    J[3 + j, 3 + kk] += m * (bb[j] * ww[kk] - (wb if j == kk else 0.0))
            J[3, 6 + s] = c0 / (mg * Ls)
            J[4, 6 + s] = c1 / (mg * Ls)
            J[5, 6 + s] = c2 / (mg * Ls)
    F[2] -= 1.0


@njit(cache=True)
def residual(r, R, lam, a, q, lengths, taut, mg, Ls):
    """Residual (6 + k,) of the equilibrium equations for taut cables ``taut`` (k,)."""
    k = taut.size
    F = np.zeros(6 + k)
    J = np.zeros((1, 1))
    _fill(r, R, lam, a, q, lengths, taut, mg, Ls, F, J, False)
    return F


@njit(cache=True)
def jacobian(r, R, lam, a, q, lengths, taut, mg, Ls):
    """Exact Jacobian (6 + k, 6 + k) of ``residual`` w.r.t. (dr, dtheta, dlambda)."""
    k = taut.size
    F = np.zeros(6 + k)
    J = np.zeros((6 + k, 6 + k))
    _fill(r, R, lam, a, q, lengths, taut, mg, Ls, F, J, True)
    return J


@njit(cache=True)
def _deflation(r, R, known, Ls, g):
    """log of the deflation factor m = prod_k (1/d_k^2 + 1); its gradient w.r.t. (dr, dtheta)
    goes into g (6,). d_k^2 = |r - r_k|^2 + Ls^2 |R - R_k|_F^2, known[k] = (r_k, R_k.ravel()).
    Returns (log m, min_k d_k).

    With R' = exp([dtheta]x) R, d|R - R_k|^2 / dtheta = 2 sum_j R[:, j] x D[:, j], D = R - R_k.
    """
    g[:] = 0.0
    logm = 0.0
    dmin2 = np.inf
    L2 = Ls * Ls
    for k in range(known.shape[0]):
        e0 = r[0] - known[k, 0]
        e1 = r[1] - known[k, 1]
        e2 = r[2] - known[k, 2]
        d2 = e0 * e0 + e1 * e1 + e2 * e2
        t0 = 0.0
        t1 = 0.0
        t2 = 0.0
        for j in range(3):
            D0 = R[0, j] - known[k, 3 + j]
            D1 = R[1, j] - known[k, 6 + j]
            D2 = R[2, j] - known[k, 9 + j]
            d2 += L2 * (D0 * D0 + D1 * D1 + D2 * D2)
            t0 += R[1, j] * D2 - R[2, j] * D1
            t1 += R[2, j] * D0 - R[0, j] * D2
            t2 += R[0, j] * D1 - R[1, j] * D0
        dmin2 = min(dmin2, d2)
        inv = 1.0 / max(d2, 1e-300)
        logm += np.log(inv + 1.0)
        w = -(inv * inv) / (inv + 1.0)
        g[0] += w * 2.0 * e0
        g[1] += w * 2.0 * e1
        g[2] += w * 2.0 * e2
        g[3] += w * 2.0 * L2 * t0
        g[4] += w * 2.0 * L2 * t1
        g[5] += w * 2.0 * L2 * t2
    return logm, np.sqrt(dmin2)


@njit(cache=True)
def _rot_update(w, R, out):
    """out = exp([w]x) R (Rodrigues), no allocations."""
    th2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    th = np.sqrt(th2)
    if th < 1e-8:
        A = 1.0 - th2 / 6.0
        B = 0.5 - th2 / 24.0
    else:
        A = np.sin(th) / th
        B = (1.0 - np.cos(th)) / th2
    K00, K01, K02 = 0.0, -w[2], w[1]
    K10, K11, K12 = w[2], 0.0, -w[0]
    K20, K21, K22 = -w[1], w[0], 0.0
    # E = I + A K + B K^2
    E = (
        (
            1.0 + B * (K00 * K00 + K01 * K10 + K02 * K20),
            A * K01 + B * (K00 * K01 + K01 * K11 + K02 * K21),
            A * K02 + B * (K00 * K02 + K01 * K12 + K02 * K22),
        ),
        (
            A * K10 + B * (K10 * K00 + K11 * K10 + K12 * K20),
            1.0 + B * (K10 * K01 + K11 * K11 + K12 * K21),
            A * K12 + B * (K10 * K02 + K11 * K12 + K12 * K22),
        ),
        (
            A * K20 + B * (K20 * K00 + K21 * K10 + K22 * K20),
            A * K21 + B * (K20 * K01 + K21 * K11 + K22 * K21),
            1.0 + B * (K20 * K02 + K21 * K12 + K22 * K22),
        ),
    )
    for i in range(3):
        for j in range(3):
            out[i, j] = E[i][0] * R[0, j] + E[i][1] * R[1, j] + E[i][2] * R[2, j]


@njit(cache=True)
def _solve_inplace(J, F, x):
    """x = -J^{-1} F by Gaussian elimination with partial pivoting; J is overwritten."""
    m = F.size
    big = 0.0
    for i in range(m):
        for j in range(m):
            big = max(big, abs(J[i, j]))
    for j in range(m):
        x[j] = -F[j]
    for c in range(m):
        p = c
        best = abs(J[c, c])
        for i in range(c + 1, m):
            if abs(J[i, c]) > best:
                best = abs(J[i, c])
                p = i
        if best <= 1e-12 * big:
            return False
        if p != c:
            for j in range(m):
                J[c, j], J[p, j] = J[p, j], J[c, j]
            x[c], x[p] = x[p], x[c]
        inv = 1.0 / J[c, c]
        for i in range(c + 1, m):
            f = J[i, c] * inv
            if f != 0.0:
                for j in range(c, m):
                    J[i, j] -= f * J[c, j]
                x[i] -= f * x[c]
    for c in range(m - 1, -1, -1):
        acc = x[c]
        for j in range(c + 1, m):
            acc -= J[c, j] * x[j]
        x[c] = acc / J[c, c]
    return True


@njit(cache=True)
def _lstsq_step(J, F, x):
    """x = -(J^T J + mu 1)^{-1} J^T F with a tiny mu (J unchanged)."""
    m = F.size
    A = J.T @ J
    scale = 0.0
    for i in range(m):
        scale = max(scale, A[i, i])
    for i in range(m):
        A[i, i] += 1e-13 * scale + 1e-300
    rhs = J.T @ F
    _solve_inplace(A, rhs, x)


@njit(cache=True)
def _newton_one(r, R, lam, a, q, lengths, taut, mg, Ls, tol, maxit, known):
    k = taut.size
    m = 6 + k
    F = np.zeros(m)
    J = np.zeros((m, m))
    F1 = np.zeros(m)
    g = np.zeros(6)
    g1 = np.zeros(6)
    r1 = np.zeros(3)
    R1 = np.zeros((3, 3))
    lam1 = np.zeros(k)
    st = np.zeros(m)
    step = np.zeros(m)
    deflate = known.shape[0] > 0
    _fill(r, R, lam, a, q, lengths, taut, mg, Ls, F, J, False)
    logm, dmin = _deflation(r, R, known, Ls, g) if deflate else (0.0, np.inf)
    fn = np.sqrt(F @ F)
    f0 = fn * np.exp(logm)
    for _ in range(maxit):
        if fn < tol:
            return fn, dmin > 1e-6
        _fill(r, R, lam, a, q, lengths, taut, mg, Ls, F, J, True)
        Jc = J.copy()
        if not _solve_inplace(J, F, step):
            # singular: statically indeterminate tensions (e.g. concurrent or parallel cables of
            # n > 3 robots); take the regularised least-squares step, minimal in the null space
            _lstsq_step(Jc, F, step)
        if deflate:
            # deflated Newton step (Farrell et al.): the undeflated step scaled by 1/(1 - g.step)
            den = 1.0 - (
                g[0] * step[0]
                + g[1] * step[1]
                + g[2] * step[2]
                + g[3] * step[3]
                + g[4] * step[4]
                + g[5] * step[5]
            )
            if abs(den) < 1e-12:
                return fn, False
            for j in range(m):
                step[j] /= den
        scale = 1.0
        nrm = np.sqrt(step[3] ** 2 + step[4] ** 2 + step[5] ** 2)
        if nrm > 0.5:
            scale = 0.5 / nrm
        accepted = False
        for _ls in range(10):
            for j in range(m):
                st[j] = step[j] * scale
            for j in range(3):
                r1[j] = r[j] + st[j]
            _rot_update(st[3:6], R, R1)
            for s in range(k):
                lam1[s] = lam[s] + st[6 + s]
            _fill(r1, R1, lam1, a, q, lengths, taut, mg, Ls, F1, J, False)
            fn1 = np.sqrt(F1 @ F1)
            if deflate:
                logm1, dmin1 = _deflation(r1, R1, known, Ls, g1)
            else:
                logm1, dmin1 = 0.0, np.inf
            f1 = fn1 * np.exp(logm1)
            if f1 < f0 * (1.0 - 1e-4 * scale) or fn1 < tol:
                r[:] = r1
                R[:, :] = R1
                lam[:] = lam1
                F[:] = F1
                g[:] = g1
                f0, fn, dmin = f1, fn1, dmin1
                accepted = True
                break
            scale *= 0.5
        if not accepted:
            return fn, False
    return fn, fn < tol and dmin > 1e-6


@njit(cache=True, inline="always")
def _newton_start(s, r0, R0, lam0, a, q, lengths, taut, mg, Ls, tol, maxit, known, r_out, R_out,
                  lam_out, res, ok):  # fmt: skip
    """Newton from start s into row s of the outputs (r, R, lam, residual norm, converged)."""
    r = r0[s].copy()
    R = R0[s].copy()
    lam = lam0[s].copy()
    f, c = _newton_one(r, R, lam, a, q, lengths, taut, mg, Ls, tol, maxit, known)
    # re-orthonormalise: many small multiplicative updates drift off SO(3) by rounding;
    # two Newton-Schulz steps R <- R (3 - R^T R) / 2 take a 1e-12 drift to rounding level
    for _ in range(2):
        R = 0.5 * R @ (3.0 * np.eye(3) - R.T @ R)
    r_out[s] = r
    R_out[s] = R
    lam_out[s] = lam
    res[s] = f
    ok[s] = c


@njit(cache=True)
def _outputs(r0, R0, lam0):
    """The outputs of a Newton batch from the starts: r, R, lam, residual norms, converged."""
    n = r0.shape[0]
    return (
        np.empty_like(r0),
        np.empty_like(R0),
        np.empty_like(lam0),
        np.empty(n),
        np.zeros(n, np.bool_),
    )


@njit(cache=True, parallel=True)
def newton_batch(r0, R0, lam0, a, q, lengths, taut, mg, Ls, tol, maxit, known):
    """Damped (and, with ``known`` solutions, deflated) Newton from every start, over numba's
    threads.

    known: (K, 12) poses (r, R.ravel()) to steer away from; K may be 0.
    Returns (r, R, lam, residual norm, converged to a new point).
    """
    r_out, R_out, lam_out, res, ok = _outputs(r0, R0, lam0)
    for s in prange(r0.shape[0]):
        _newton_start(s, r0, R0, lam0, a, q, lengths, taut, mg, Ls, tol, maxit, known, r_out,
                      R_out, lam_out, res, ok)  # fmt: skip
    return r_out, R_out, lam_out, res, ok


@njit(cache=True)
def newton_batch_serial(r0, R0, lam0, a, q, lengths, taut, mg, Ls, tol, maxit, known):
    """``newton_batch`` on one thread (the same starts and the same steps, compiled ahead of
    time: ``aerotow._aot`` compiles no parallel kernel)."""
    r_out, R_out, lam_out, res, ok = _outputs(r0, R0, lam0)
    for s in range(r0.shape[0]):
        _newton_start(s, r0, R0, lam0, a, q, lengths, taut, mg, Ls, tol, maxit, known, r_out,
                      R_out, lam_out, res, ok)  # fmt: skip
    return r_out, R_out, lam_out, res, ok
