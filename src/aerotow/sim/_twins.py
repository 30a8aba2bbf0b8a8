"""Pure-Python (and numpy) twins of the event loop's compiled kernels, for runs too short to
repay loading numba (``aerotow.sim.kernels`` chooses).

Each takes the arguments of its kernel and does the same operations in the same order
(elementwise numpy operations are IEEE-exact, as the kernels' loops are; no fused multiply-adds
on either side; ``math.sqrt`` is correctly rounded), so the results are the same bit for bit:
tests/test_twins.py checks each against its kernel on random inputs, and a whole run's log with
the twins against the log with the kernels.
"""

from __future__ import annotations

import math

import numpy as np

_SQRT3 = math.sqrt(3.0)


def mocap_update(truth, noise, est_pos, est_vel, est_yaw, a, c):
    """``_estimate_kernel.mocap_update``: in place, measurement = truth[:, :3] + noise[:, :3];
    est_vel = a est_vel + c (measurement - est_pos); est_pos = measurement; est_yaw = truth[:, 3]
    + noise[:, 3] where noise has a fourth column."""
    meas = truth[:, :3] + noise[:, :3]
    np.add(a * est_vel, c * (meas - est_pos), out=est_vel)
    est_pos[...] = meas
    if noise.shape[1] > 3:
        np.add(truth[:, 3], noise[:, 3], out=est_yaw)


class PairContactCheck:
    """``_contact_kernel.pair_contact_possible`` with the model's part bound once: called with
    the state's arrays, True if some pair could be in contact within ``horizon`` s (the same
    bounds as the kernel, pair by pair, in the same operations).

    The pairs are grouped once: ground-plane pairs, and the others, each measured from the first
    capsule of (g1, g2), (g2, g1) along its segment, or centre to centre where neither is a
    capsule (there the segment's axis is zero, so the same operations give the kernel's centre
    distance exactly: t = 0 and e = dx).

    Args:
        geom_type, geom_size, rbound: the model's geom types, sizes (ngeom, 3) and bounding
            radii, m.
        g1, g2: (k,) the pairs' geom ids; plane: (k,) whether g1 is the ground plane.
        arm: m, the farthest geom centre from its body's origin; margin: m.
    """

    def __init__(self, geom_type, geom_size, g1, g2, rbound, plane, arm: float, margin: float):
        plane = np.asarray(plane, dtype=bool)
        self.arm, self.margin = float(arm), float(margin)
        b = g2[plane]
        self._pz = 3 * b + 2  # flat index of the height of g2's centre
        self._p_r = rbound[b]
        a, b = g1[~plane], g2[~plane]
        cap_a = geom_type[a] == 3
        cap_b = ~cap_a & (geom_type[b] == 3)
        cap = cap_a | cap_b
        c = np.where(cap_b, b, a)  # the capsule (or, for two non-capsules, g1)
        o = np.where(cap_b, a, b)
        self._c3 = (3 * c[:, None] + np.arange(3)).ravel()
        self._o3 = (3 * o[:, None] + np.arange(3)).ravel()
        self._z = (9 * c[:, None] + np.array([2, 5, 8])).ravel()  # column 2, row-major
        self._cap = cap.astype(float)[:, None]
        self._h = np.where(cap, geom_size[c, 1], 0.0)
        self._r1 = np.where(cap, geom_size[c, 0], rbound[c])
        self._r2 = rbound[o]
        self._k = len(c)

    def __call__(self, geom_xpos, geom_xmat, qvel, horizon: float) -> bool:
        # (the kernel's running max from 0 passes over NaN: fmax does too)
        v = float(np.fmax.reduce(np.abs(qvel), initial=0.0))
        speed = v * (1.0 + _SQRT3 * self.arm)
        if self._pz.size:
            gap = geom_xpos.ravel().take(self._pz) - self._p_r
            if (gap < self.margin + horizon * speed).any():
                return True
        if not self._k:
            return False
        pos = geom_xpos.ravel()
        dx = (pos.take(self._o3) - pos.take(self._c3)).reshape(self._k, 3)
        z = geom_xmat.ravel().take(self._z).reshape(self._k, 3) * self._cap
        p = dx * z
        t = p[:, 0] + p[:, 1] + p[:, 2]
        t = np.minimum(np.maximum(t, -self._h), self._h)
        e = dx - t[:, None] * z
        e *= e
        d2 = e[:, 0] + e[:, 1] + e[:, 2]
        gap = np.sqrt(d2) - self._r1 - self._r2
        return bool((gap < self.margin + 2.0 * horizon * speed).any())


def add_quadratic_drag(
    xfrc, qpos, qvel, q0, v0, payload_body, robot_body, robot_dof, c_robot, c_pay, c_rot
):
    """``_drag_kernel.add_quadratic_drag``: in place, the payload's drag (along its body axes,
    rotated to the world) and the robots' (world axes) added to ``xfrc``, bit for bit."""
    w, x, y, z = qpos[q0 + 3 : q0 + 7].tolist()
    R = (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )
    vel = qvel[v0 : v0 + 6].tolist()
    cp, cr = c_pay.tolist(), c_rot.tolist()
    row = xfrc[payload_body].tolist()
    for k in range(3):
        vb = R[0][k] * vel[0] + R[1][k] * vel[1] + R[2][k] * vel[2]
        f = -cp[k] * abs(vb) * vb
        wb = vel[3 + k]
        t = -cr[k] * abs(wb) * wb
        for r in range(3):
            row[r] += R[r][k] * f
            row[3 + r] += R[r][k] * t
    xfrc[payload_body] = row
    if robot_body.shape[0]:
        # -c |v| v per axis, added: elementwise, as the kernel's loop
        v = qvel[robot_dof[:, :3]]
        xfrc[robot_body, :3] += -c_robot * np.abs(v) * v
