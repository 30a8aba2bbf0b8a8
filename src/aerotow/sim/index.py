"""Addresses into a team's MuJoCo model (``ModelIndex``), and what reads and writes through them:
cable tensions, contact kinds, the quadratic drag, robot states.

``aerotow.sim.mjcf.build_model`` builds the index with the model; the functions here take it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from aerotow.sim._drag_kernel import add_quadratic_drag


@dataclass(frozen=True)
class ModelIndex:
    """Addresses into MjModel/MjData for the team."""

    payload_qpos: int
    payload_qvel: int
    payload_body: int
    robot_qpos: np.ndarray  # (n, 6) x y z yaw pitch roll, or empty for fixed robots
    robot_qvel: np.ndarray
    robot_body: np.ndarray
    robot_mocap: np.ndarray
    tendon: np.ndarray
    fixed: bool
    tension_sensor: np.ndarray  # (n,) addresses in sensordata of the cable tensions
    # quadratic drag (zeros: none): robots (3,) world axes; payload (3,) body axes, translation
    # and rotation
    robot_drag: np.ndarray = field(default_factory=lambda: np.zeros(3))
    payload_drag: np.ndarray = field(default_factory=lambda: np.zeros(3))
    payload_rot_drag: np.ndarray = field(default_factory=lambda: np.zeros(3))
    # geom id -> contact kind (-1 obstacle or wall, 0 none, 1 robot-floor, 2 payload-floor, 3 robot-payload,
    # 4 robot-robot), for counting contacts
    contact_kind: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    @property
    def has_quadratic_drag(self) -> bool:
        return bool(self.robot_drag.any() or self.payload_drag.any() or self.payload_rot_drag.any())


def quadratic_drag_wrench(qpos: np.ndarray, qvel: np.ndarray, index: ModelIndex) -> np.ndarray:
    """(..., 1 + n, 6) world force and torque (N, N m) of the quadratic drag on the payload (row 0)
    and the robots (rows 1..n) at the state qpos (..., nq), qvel (..., nv): robots -c |v_k| v_k per
    world axis; the payload the same in its body axes for translation and rotation (its free
    joint's angular velocity is in body axes). A leading batch axis is allowed."""
    q0, v0 = index.payload_qpos, index.payload_qvel
    w, x, y, z = (qpos[..., q0 + 3 + k] for k in range(4))
    R = np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )
    v_b = np.einsum("...ji,...j->...i", R, qvel[..., v0 : v0 + 3])
    w_b = qvel[..., v0 + 3 : v0 + 6]
    n = len(index.robot_body)
    out = np.zeros((*qpos.shape[:-1], 1 + n, 6))
    out[..., 0, :3] = -np.einsum("...ij,...j->...i", R, index.payload_drag * np.abs(v_b) * v_b)
    out[..., 0, 3:] = -np.einsum("...ij,...j->...i", R, index.payload_rot_drag * np.abs(w_b) * w_b)
    if not index.fixed:
        v = qvel[..., index.robot_qvel[:, :3]]
        out[..., 1:, :3] = -index.robot_drag * np.abs(v) * v
    return out


def apply_quadratic_drag(d: mujoco.MjData, index: ModelIndex) -> None:
    """Add the quadratic drag at the current velocities (``quadratic_drag_wrench``, compiled:
    ``_drag_kernel``) to ``d.xfrc_applied`` (world force and torque at each body's centre of
    mass)."""
    add_quadratic_drag(
        d.xfrc_applied,
        d.qpos,
        d.qvel,
        index.payload_qpos,
        index.payload_qvel,
        index.payload_body,
        index.robot_body if not index.fixed else index.robot_body[:0],
        index.robot_qvel if not index.fixed else np.zeros((0, 3), dtype=np.int64),
        index.robot_drag,
        index.payload_drag,
        index.payload_rot_drag,
    )


def contact_kinds(model: mujoco.MjModel, d: mujoco.MjData, index: ModelIndex) -> np.ndarray:
    """(4,) bool: robot-floor, payload-floor, robot-payload, robot-robot contact at this step."""
    out = np.zeros(4, dtype=bool)
    for c in range(d.ncon):
        k1 = index.contact_kind[d.contact.geom1[c]]
        k2 = index.contact_kind[d.contact.geom2[c]]
        if d.contact.dist[c] > 0 or k1 < 0 or k2 < 0:
            continue
        if k1 == 4 and k2 == 4:
            out[3] = True
        elif k1 == 4 or k2 == 4:
            out[2] = True
        elif max(k1, k2) in (1, 2):  # with the ground (kind 0)
            out[max(k1, k2) - 1] = True
    return out


def cable_tensions(data: mujoco.MjData, index: ModelIndex) -> np.ndarray:
    """(n,) cable tensions, N, from the tension sensors (zero while slack)."""
    return data.sensordata[index.tension_sensor]


def cable_tensions_from_constraints(
    model: mujoco.MjModel, data: mujoco.MjData, index: ModelIndex
) -> np.ndarray:
    """(n,) cable tensions, N: the sums of the tendon-limit rows of ``efc_force`` (the route the
    sensors take inside MuJoCo, kept as an independent check)."""
    nefc = data.nefc
    rows = data.efc_type[:nefc] == mujoco.mjtConstraint.mjCNSTR_LIMIT_TENDON
    per_tendon = np.bincount(
        data.efc_id[:nefc][rows], weights=data.efc_force[:nefc][rows], minlength=model.ntendon
    )
    return per_tendon[index.tendon]


def set_robot_state(data: mujoco.MjData, index: ModelIndex, robots: np.ndarray) -> None:
    """Place robots (n, 3) level, at rest."""
    if index.fixed:
        data.mocap_pos[index.robot_mocap] = robots
        return
    for i in range(len(robots)):
        data.qpos[index.robot_qpos[i, :3]] = robots[i]
        data.qpos[index.robot_qpos[i, 3:]] = 0.0
        data.qvel[index.robot_qvel[i]] = 0.0
