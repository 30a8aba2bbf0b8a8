"""The motion-capture estimate, compiled (numba): one call per sample instead of a chain of small
numpy operations (at 100 Hz inside a ~100x real-time loop the chain costs as much as the physics).
"""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def mocap_update(truth, noise, est_pos, est_vel, est_yaw, a, c):
    """In place, for each row i: measurement = truth[i, :3] + noise[i, :3]; est_vel = a est_vel +
    c (measurement - est_pos) (a first-order filter of the finite difference, c = (1 - a) / period);
    est_pos = measurement; and, where noise has a fourth column, est_yaw = truth[i, 3] + noise[i, 3].

    truth: (m, >= 3) true positions (and yaw); noise: (m, 3 or 4); est_pos, est_vel: (m, 3);
    est_yaw: (m,) or empty."""
    for i in range(truth.shape[0]):
        for k in range(3):
            meas = truth[i, k] + noise[i, k]
            est_vel[i, k] = a * est_vel[i, k] + c * (meas - est_pos[i, k])
            est_pos[i, k] = meas
        if noise.shape[1] > 3:
            est_yaw[i] = truth[i, 3] + noise[i, 3]
