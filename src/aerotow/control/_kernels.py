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
    gains: (13,) kp (3), kd (3), ki (3), yaw, i_limit, max_acc, i_rate. vehicle: (5,) mass kg,
    gravity m/s^2, alpha_max rad, beta_max rad, f_max N. Returns nu (m, 4), the new integral
    (m, 3) and the commanded force F (m, 3) N.

    Anti-windup by clamping: each integral grows by at most i_rate dt per update (the error it
    integrates is clamped to +-i_rate: a large transient error, after a fault or a push, does not
    wind it up, while a steady offset of any size is still integrated away), it is bounded by
    i_limit, and while the command saturates (the feedback acceleration beyond max_acc, or a tilt or the
    thrust beyond the vehicle's limits) an axis whose error would push it further into
    saturation keeps its integral."""
    kp, kd, ki = gains[0:3], gains[3:6], gains[6:9]
    yaw_gain, i_limit, max_acc, i_rate = gains[9], gains[10], gains[11], gains[12]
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
    err = np.empty(3)
    out = np.empty(7)
    for r in range(m):
        for k in range(3):
            err[k] = target[r, k] - pos[r, k]
            s = integral[r, k]
            if integrate:
                s += min(max(err[k], -i_rate), i_rate) * dt
            new_int[r, k] = min(max(s, -i_limit), i_limit)
        saturated = _command(r, kp, kd, ki, err, vel, v_ref, a_ref, extra, ff, new_int, yaw,
                             yaw_gain, max_acc, mass, gravity, alpha_max, beta_max, f_max, acc,
                             out)  # fmt: skip
        if integrate and saturated:
            changed = False
            for k in range(3):
                old = min(max(integral[r, k], -i_limit), i_limit)
                if new_int[r, k] != old and err[k] * acc[k] > 0.0:
                    new_int[r, k] = old
                    changed = True
            if changed:
                _command(r, kp, kd, ki, err, vel, v_ref, a_ref, extra, ff, new_int, yaw,
                         yaw_gain, max_acc, mass, gravity, alpha_max, beta_max, f_max, acc,
                         out)  # fmt: skip
        for k in range(3):
            F[r, k] = out[k]
        for k in range(4):
            nu[r, k] = out[3 + k]
    return nu, new_int, F


@njit(cache=True)
def _command(r, kp, kd, ki, err, vel, v_ref, a_ref, extra, ff, integral, yaw, yaw_gain, max_acc,
             mass, gravity, alpha_max, beta_max, f_max, acc, out):  # fmt: skip
    """Robot r's force (out[0:3], N) and inputs (out[3:7]) for errors err (3,) and integrals
    integral[r]; acc (3,) receives the feedback acceleration before its bound. Returns whether
    the command saturates (feedback bound, tilt or thrust limit)."""
    norm2 = 0.0
    for k in range(3):
        acc[k] = kp[k] * err[k] + kd[k] * (v_ref[r, k] - vel[r, k]) + ki[k] * integral[r, k]
        norm2 += acc[k] * acc[k]
    # bound the feedback part only; reference and avoidance accelerations come after
    saturated = norm2 > max_acc * max_acc
    scale = max_acc / math.sqrt(norm2) if saturated else 1.0
    f0 = mass * (acc[0] * scale + a_ref[r, 0] + extra[r, 0]) + ff[r, 0]
    f1 = mass * (acc[1] * scale + a_ref[r, 1] + extra[r, 1]) + ff[r, 1]
    f2 = mass * (acc[2] * scale + a_ref[r, 2] + extra[r, 2]) + ff[r, 2]
    f2 = max(f2 + mass * gravity, 1e-3)  # thrust points up: (13) needs F_z > 0
    # closed form of (13) in the yaw-aligned frame (see aerotow.vehicle.mapping)
    c, s_ = math.cos(yaw[r]), math.sin(yaw[r])
    fx = f0 * c + f1 * s_
    fy = -f0 * s_ + f1 * c
    alpha = math.atan2(-fy, math.sqrt(fx * fx + f2 * f2))
    beta = math.atan2(fx, f2)
    thrust = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
    out[0], out[1], out[2] = f0, f1, f2
    out[3] = min(max(alpha / alpha_max, -1.0), 1.0)
    out[4] = min(max(beta / beta_max, -1.0), 1.0)
    out[5] = min(max(yaw_gain * yaw[r], -1.0), 1.0)
    out[6] = min(max(thrust / f_max, 0.0), 1.0)
    if abs(alpha) > alpha_max or abs(beta) > beta_max or thrust > f_max:
        saturated = True
    return saturated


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


@njit(cache=True)
def braked_repulsion_field(q, radii, influence, gain, v, brake_influence, damping, max_accel):
    """q, v: (n, 3); radii: (n,). The barrier within ``influence`` plus the braking of closing
    speed within ``brake_influence`` (two ``repulsion_field``), each robot's sum bounded by
    ``max_accel``: ``avoidance.repulsion``'s numpy combination in one call, the same numbers (the
    norm summed in numpy's order)."""
    barrier = repulsion_field(q, radii, influence, gain, v, False, 0.0, np.inf)
    brake = repulsion_field(q, radii, brake_influence, 0.0, v, True, damping, np.inf)
    n = q.shape[0]
    out = np.empty((n, 3))
    for i in range(n):
        s = 0.0
        for k in range(3):
            a = barrier[i, k] + brake[i, k]
            out[i, k] = a
            s += a * a
        f = min(1.0, max_accel / max(math.sqrt(s), 1e-300))
        for k in range(3):
            out[i, k] *= f
    return out


@njit(cache=True)
def repulsion_fields(q, radii, influence, gain, v, use_v, damping, max_accel):
    """q, v: (E, n, 3), E teams; radii: (n,). Returns (E, n, 3): ``repulsion_field`` of each team
    (the same compiled loop, so the same numbers as one call per team)."""
    out = np.empty(q.shape)
    for e in range(q.shape[0]):
        out[e] = repulsion_field(q[e], radii, influence, gain, v[e], use_v, damping, max_accel)
    return out
