"""Test helper: time integration of a rigid payload hanging from fixed points by rigid rods.

An independent route to the natural frequencies: Newton-Euler equations with Lagrange multipliers
for the rod constraints (index reduced to accelerations, with Baumgarte stabilisation), integrated
by scipy's DOP853. Nothing here uses the Hessian of ``aerotow.statics.stability``.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation


def _quat_mul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def simulate(team, robots, taut, r0, R0, v0, w0, t_end, n_out=4000):
    """Integrate from (r0, R0, v0, w0) (world frame); rods on cables ``taut``. Returns (t, r, R)."""
    m = team.payload.mass
    Ib = team.payload.inertia
    a_body = team.payload.attachments - team.payload.com
    idx = np.flatnonzero(taut)
    L = team.cable_lengths
    g = team.gravity
    kd, kp = 20.0, 100.0

    def rhs(_, y):
        r, v, qwxyz, w = y[:3], y[3:6], y[6:10], y[10:13]
        qwxyz = qwxyz / np.linalg.norm(qwxyz)
        R = Rotation.from_quat(qwxyz[[1, 2, 3, 0]]).as_matrix()
        Iw = R @ Ib @ R.T
        Iinv = np.linalg.inv(Iw)
        b = a_body[idx] @ R.T
        e = r + b - robots[idx]
        pdot = v + np.cross(w, b)
        gyro = -np.cross(w, Iw @ w)
        # accelerations as affine functions of the multipliers nu (force nu_i e_i on the payload)
        a0 = np.array([0.0, 0.0, -g])
        al0 = Iinv @ gyro
        A = np.zeros((len(idx), len(idx)))
        rhs_c = np.zeros(len(idx))
        for row in range(len(idx)):
            acc0 = a0 + np.cross(al0, b[row]) + np.cross(w, np.cross(w, b[row]))
            gdot = e[row] @ pdot[row]
            gval = 0.5 * (e[row] @ e[row] - L[idx[row]] ** 2)
            rhs_c[row] = -(pdot[row] @ pdot[row] + e[row] @ acc0) - 2 * kd * gdot - kp * gval
            for col in range(len(idx)):
                da = e[col] / m
                dal = Iinv @ np.cross(b[col], e[col])
                A[row, col] = e[row] @ (da + np.cross(dal, b[row]))
        nu = np.linalg.solve(A, rhs_c)
        acc = a0 + (nu[:, None] * e).sum(axis=0) / m
        alpha = al0 + Iinv @ np.cross(b, nu[:, None] * e).sum(axis=0)
        qdot = 0.5 * _quat_mul(np.concatenate([[0.0], w]), qwxyz)
        return np.concatenate([v, acc, qdot, alpha])

    q0 = Rotation.from_matrix(R0).as_quat()[[3, 0, 1, 2]]
    y0 = np.concatenate([r0, v0, q0, w0])
    t = np.linspace(0, t_end, n_out)
    sol = solve_ivp(rhs, (0, t_end), y0, method="DOP853", t_eval=t, rtol=1e-11, atol=1e-13)
    assert sol.success, sol.message
    quats = sol.y[6:10].T
    R = Rotation.from_quat(
        quats[:, [1, 2, 3, 0]] / np.linalg.norm(quats, axis=1, keepdims=True)
    ).as_matrix()
    return sol.t, sol.y[:3].T, R


def dominant_frequency(t, x):
    """Frequency (Hz) of a sampled near-sinusoid from its interpolated zero crossings."""
    x = x - x.mean()
    s = np.sign(x)
    k = np.flatnonzero(s[:-1] * s[1:] < 0)
    tz = t[k] - x[k] * (t[k + 1] - t[k]) / (x[k + 1] - x[k])
    return 0.5 * (len(tz) - 1) / (tz[-1] - tz[0])
