"""Compiled control laws (numba): one call per control update for all robots.

At 20 Hz inside a simulator that runs ~100x real time, a control update has about 50 us; a chain
of small numpy operations on (n, 3) arrays costs more than that, so the PID + mapping and the
repulsion field are loops over robots here. ``position.py`` and ``avoidance.py`` wrap them with
their documented array interfaces; tests check them against the numpy closed forms.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def pid_to_inputs(
    pos,
    vel,
    yaw,
    target,
    v_ref,
    a_ref,
    extra,
    ff,
    integral,
    gains,
    integrate,
    dt,
    vehicle,
):
    """Rows are robots: pos, vel, target, v_ref, a_ref, extra, ff, integral (m, 3); yaw (m,).
    gains: (13,) kp (3), kd (3), ki (3), yaw, i_limit, i_zone, max_acc. vehicle: (5,) mass kg,
    gravity m/s^2, alpha_max rad, beta_max rad, f_max N. Returns nu (m, 4), the new integral
    (m, 3) and the commanded force F (m, 3) N."""
    kp, kd, ki = gains[0:3], gains[3:6], gains[6:9]
    yaw_gain, i_limit, i_zone, max_acc = gains[9], gains[10], gains[11], gains[12]
    mass, gravity, alpha_max, beta_max, f_max = (
        vehicle[0],
        vehicle[1],
        vehicle[2],
        vehicle[3],
        vehicle[4],
    )
    m = pos.shape[0]
    nu = np.empty((m, 4))
    new_int = np.empty((m, 3))
    F = np.empty((m, 3))
    acc = np.empty(3)
    for r in range(m):
        norm2 = 0.0
        for k in range(3):
            e = target[r, k] - pos[r, k]
            s = integral[r, k]
            if integrate and abs(e) < i_zone:
                s += e * dt
            s = min(max(s, -i_limit), i_limit)
            new_int[r, k] = s
            acc[k] = kp[k] * e + kd[k] * (v_ref[r, k] - vel[r, k]) + ki[k] * s
            norm2 += acc[k] * acc[k]
        # bound the feedback part only; reference and avoidance accelerations come after
        scale = max_acc / math.sqrt(norm2) if norm2 > max_acc * max_acc else 1.0
        for k in range(3):
            F[r, k] = mass * (acc[k] * scale + a_ref[r, k] + extra[r, k]) + ff[r, k]
        F[r, 2] = max(F[r, 2] + mass * gravity, 1e-3)  # thrust points up: (13) needs F_z > 0
        # closed form of (13) in the yaw-aligned frame (see aerotow.vehicle.mapping)
        c, s_ = math.cos(yaw[r]), math.sin(yaw[r])
        fx = F[r, 0] * c + F[r, 1] * s_
        fy = -F[r, 0] * s_ + F[r, 1] * c
        fz = F[r, 2]
        alpha = math.atan2(-fy, math.sqrt(fx * fx + fz * fz))
        beta = math.atan2(fx, fz)
        thrust = math.sqrt(F[r, 0] ** 2 + F[r, 1] ** 2 + fz * fz)
        nu[r, 0] = min(max(alpha / alpha_max, -1.0), 1.0)
        nu[r, 1] = min(max(beta / beta_max, -1.0), 1.0)
        nu[r, 2] = min(max(yaw_gain * yaw[r], -1.0), 1.0)
        nu[r, 3] = min(max(thrust / f_max, 0.0), 1.0)
    return nu, new_int, F


@njit(cache=True)
def repulsion_field(q, radii, influence, gain, v, use_v, damping, max_accel):
    """q, v: (n, 3); radii: (n,). Returns (n, 3) accelerations (see ``avoidance.repulsion``).
    Coincident robots have no direction to push along and push each other with nothing."""
    n = q.shape[0]
    acc = np.zeros((n, 3))
    u = np.empty(3)
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            dist = 0.0
            for k in range(3):
                u[k] = q[i, k] - q[j, k]
                dist += u[k] * u[k]
            dist = math.sqrt(dist)
            clear = dist - radii[i] - radii[j]
            if clear >= influence or dist == 0.0:
                continue
            c = max(clear, 1e-3)
            mag = gain * (1.0 / c - 1.0 / influence) / (c * c)
            if use_v:
                closing = 0.0
                for k in range(3):
                    closing -= (v[i, k] - v[j, k]) * u[k] / dist
                depth = min(max(1.0 - clear / influence, 0.0), 1.0)
                mag += damping * depth * max(closing, 0.0)
            for k in range(3):
                acc[i, k] += mag * u[k] / dist
        norm = math.sqrt(acc[i, 0] ** 2 + acc[i, 1] ** 2 + acc[i, 2] ** 2)
        if norm > max_accel:
            for k in range(3):
                acc[i, k] *= max_accel / norm
    return acc
