"""Pure-Python twins of the compiled control laws (``_kernels``), for runs too short to repay
loading numba.

Loading any compiled kernel loads numba's whole registry (and, through it, ``scipy.linalg``):
about a third of a second, as long as ``aerotow simulate hover --duration 10`` takes without
it. A short run calls these instead: the same operations in the same order on Python floats,
with the same libm functions (``math.sqrt``, ``math.atan2``, ``math.sin``, ``math.cos``), and no
fused multiply-adds on either side, so they give the same numbers bit for bit
(tests/test_twins.py checks them against the kernels on random inputs, saturations included).
Per call they cost a few tens of microseconds for a team of three, against about two for the
kernels; ``aerotow.sim.kernels`` chooses.
"""

from __future__ import annotations

import math

import numpy as np


def pid_to_inputs(pos, vel, yaw, target, v_ref, a_ref, extra, ff, integral, gains, integrate,
                  dt, vehicle):  # fmt: skip
    """``_kernels.pid_to_inputs`` in Python: the same arguments, the same (nu (m, 4), the new
    integral (m, 3), F (m, 3)), bit for bit."""
    g = gains.tolist()
    kp, kd, ki = g[0:3], g[3:6], g[6:9]
    yaw_gain, i_limit, max_acc, i_rate = g[9], g[10], g[11], g[12]
    mass, gravity, alpha_max, beta_max, f_max = vehicle.tolist()
    P, V, Y, T = pos.tolist(), vel.tolist(), yaw.tolist(), target.tolist()
    VR, AR, EX, FF, I0 = (
        v_ref.tolist(),
        a_ref.tolist(),
        extra.tolist(),
        ff.tolist(),
        integral.tolist(),
    )
    integrate = bool(integrate)
    nu, new_int, F = [], [], []
    for r in range(len(P)):
        p, t, i0 = P[r], T[r], I0[r]
        err = [t[0] - p[0], t[1] - p[1], t[2] - p[2]]
        s_new = []
        for k in range(3):
            s = i0[k]
            if integrate:
                s += min(max(err[k], -i_rate), i_rate) * dt
            s_new.append(min(max(s, -i_limit), i_limit))
        args = (V[r], VR[r], AR[r], EX[r], FF[r], Y[r], kp, kd, ki, yaw_gain, max_acc, mass,
                gravity, alpha_max, beta_max, f_max)  # fmt: skip
        saturated, acc, out = _command(err, s_new, *args)
        if integrate and saturated:
            changed = False
            for k in range(3):
                old = min(max(i0[k], -i_limit), i_limit)
                if s_new[k] != old and err[k] * acc[k] > 0.0:
                    s_new[k] = old
                    changed = True
            if changed:
                _, _, out = _command(err, s_new, *args)
        F.append(out[:3])
        nu.append(out[3:])
        new_int.append(s_new)
    m = len(P)
    return (
        np.array(nu, dtype=float).reshape(m, 4),
        np.array(new_int, dtype=float).reshape(m, 3),
        np.array(F, dtype=float).reshape(m, 3),
    )


def _command(err, integral, vel, v_ref, a_ref, extra, ff, yaw, kp, kd, ki, yaw_gain, max_acc,
             mass, gravity, alpha_max, beta_max, f_max):  # fmt: skip
    """``_kernels._command`` for one robot: (saturated, the feedback acceleration (3,) before its
    bound, [F (3), nu (4)])."""
    acc = [kp[k] * err[k] + kd[k] * (v_ref[k] - vel[k]) + ki[k] * integral[k] for k in range(3)]
    norm2 = 0.0
    for k in range(3):
        norm2 += acc[k] * acc[k]
    saturated = norm2 > max_acc * max_acc
    scale = max_acc / math.sqrt(norm2) if saturated else 1.0
    f0 = mass * (acc[0] * scale + a_ref[0] + extra[0]) + ff[0]
    f1 = mass * (acc[1] * scale + a_ref[1] + extra[1]) + ff[1]
    f2 = mass * (acc[2] * scale + a_ref[2] + extra[2]) + ff[2]
    f2 = max(f2 + mass * gravity, 1e-3)
    c, s_ = math.cos(yaw), math.sin(yaw)
    fx = f0 * c + f1 * s_
    fy = -f0 * s_ + f1 * c
    alpha = math.atan2(-fy, math.sqrt(fx * fx + f2 * f2))
    beta = math.atan2(fx, f2)
    thrust = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
    out = [
        f0,
        f1,
        f2,
        min(max(alpha / alpha_max, -1.0), 1.0),
        min(max(beta / beta_max, -1.0), 1.0),
        min(max(yaw_gain * yaw, -1.0), 1.0),
        min(max(thrust / f_max, 0.0), 1.0),
    ]
    if abs(alpha) > alpha_max or abs(beta) > beta_max or thrust > f_max:
        saturated = True
    return saturated, acc, out


def repulsion_field(q, radii, influence, gain, v, use_v, damping, max_accel):
    """``_kernels.repulsion_field`` in Python: (n, 3) accelerations, bit for bit."""
    Q, R, W = q.tolist(), radii.tolist(), v.tolist()
    n = len(Q)
    out = []
    for i in range(n):
        acc = [0.0, 0.0, 0.0]
        for j in range(n):
            if i == j:
                continue
            u = [Q[i][0] - Q[j][0], Q[i][1] - Q[j][1], Q[i][2] - Q[j][2]]
            dist = 0.0
            for k in range(3):
                dist += u[k] * u[k]
            dist = math.sqrt(dist)
            clear = dist - R[i] - R[j]
            if clear >= influence or dist == 0.0:
                continue
            c = max(clear, 1e-3)
            mag = gain * (1.0 / c - 1.0 / influence) / (c * c)
            if use_v:
                closing = 0.0
                for k in range(3):
                    closing -= (W[i][k] - W[j][k]) * u[k] / dist
                depth = min(max(1.0 - clear / influence, 0.0), 1.0)
                mag += damping * depth * max(closing, 0.0)
            for k in range(3):
                acc[k] += mag * u[k] / dist
        # (numba computes x ** 2 with an integer exponent as x * x)
        norm = math.sqrt(acc[0] * acc[0] + acc[1] * acc[1] + acc[2] * acc[2])
        if norm > max_accel:
            for k in range(3):
                acc[k] *= max_accel / norm
        out.append(acc)
    return np.array(out, dtype=float).reshape(n, 3)
