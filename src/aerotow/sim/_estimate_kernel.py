"""The motion-capture estimate, compiled (numba): one call per sample instead of a chain of small
numpy operations (at 100 Hz inside a ~100x real-time loop the chain costs as much as the physics).
"""

from __future__ import annotations

import math

import numpy as np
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


@njit(cache=True)
def floor_contact_possible(geom_xpos, ids, rbound, qvel, horizon, arm, margin):
    """Whether a geom in ``ids`` could reach the floor (z = 0) within ``horizon`` s.

    No point of the model moves down faster than max |qvel| (1 + sqrt(3) arm): translational
    dofs are world velocities, and a geom centre ``arm`` m from its body's origin adds at most
    |omega| arm, with |omega| <= sqrt(3) max |qvel|. A geom can touch only if its bounding sphere
    (centre height minus ``rbound``) is lower than ``margin`` plus ``horizon`` times that speed.
    geom_xpos: (ngeom, 3) m; ids: (k,) geoms; rbound: (k,) m; qvel: (nv,)."""
    v = 0.0
    for k in range(qvel.shape[0]):
        v = max(v, abs(qvel[k]))
    reach = margin + horizon * v * (1.0 + math.sqrt(3.0) * arm)
    lowest = np.inf
    for j in range(ids.shape[0]):
        lowest = min(lowest, geom_xpos[ids[j], 2] - rbound[j])
    return lowest < reach
