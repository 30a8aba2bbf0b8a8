"""Addresses into a team's MuJoCo model (``ModelIndex``), and what reads and writes through them:
cable tensions, contact kinds, the quadratic drag, robot states.

``aerotow.sim.mjcf.build_model`` builds the index with the model; the functions here take it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import mujoco
import numpy as np


class ContactKind(IntEnum):
    """What a geom is when contacts are counted (``contact_kinds``); ``ModelIndex.contact_kind``
    holds these values per geom, as the part of the MJCF that wrote the geom declares it."""

    #: an obstacle or a wall box: counted apart (``obstacle_contact_samples``)
    OBSTACLE = -1
    #: the ground, and geoms that are not counted (the robots' obstacle spheres)
    OTHER = 0
    #: a robot's frame: robot-floor contact with the ground
    ROBOT_FRAME = 1
    #: a payload's foot (at an attachment point): payload-floor contact with the ground
    PAYLOAD_FOOT = 2
    #: the payload's contact body (rods, slab, obstacle plate): robot-payload contact
    PAYLOAD = 3
    #: a robot's rotor disk: robot-robot contact with another disk, robot-payload with the payload
    ROTOR_DISK = 4


@dataclass(frozen=True, kw_only=True)
class ModelIndex:
    """Addresses into MjModel/MjData for the team (built with keywords by ``mjcf.build_model``).

    Attributes:
        payload_qpos, payload_qvel: the payload's free joint's first address in qpos (position,
            then quaternion w x y z) and in qvel (world velocity, then body angular velocity).
        payload_body: the payload's body id.
        robot_qpos, robot_qvel: (n, 6) each robot's joints x y z yaw pitch roll in qpos and qvel
            ((0, 6) for robots held still).
        robot_body: (n,) the robots' body ids.
        robot_mocap: (n,) the robots' mocap ids when held still (else empty).
        tendon: (n,) the cables' tendon ids.
        fixed: whether the robots are held still (mocap bodies, no actuators).
        tension_sensor: (n,) addresses in sensordata of the cable tensions.
        robot_drag: (3,) quadratic drag of the robots per world axis, N s^2/m^2 (zeros: none).
        payload_drag, payload_rot_drag: (3,) the payload's quadratic drag per body axis,
            translation (N s^2/m^2) and rotation (N m s^2).
        contact_kind: (ngeom,) each geom's ``ContactKind`` (its int value).
    """

    payload_qpos: int
    payload_qvel: int
    payload_body: int
    robot_qpos: np.ndarray
    robot_qvel: np.ndarray
    robot_body: np.ndarray
    robot_mocap: np.ndarray
    tendon: np.ndarray
    fixed: bool
    tension_sensor: np.ndarray
    robot_drag: np.ndarray = field(default_factory=lambda: np.zeros(3))
    payload_drag: np.ndarray = field(default_factory=lambda: np.zeros(3))
    payload_rot_drag: np.ndarray = field(default_factory=lambda: np.zeros(3))
    contact_kind: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    @property
    def has_quadratic_drag(self) -> bool:
        """Whether any quadratic drag acts (robots or payload)."""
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
    from aerotow.sim._drag_kernel import add_quadratic_drag

    add_quadratic_drag(d.xfrc_applied, d.qpos, d.qvel, *drag_kernel_args(index))


def drag_kernel_args(index: ModelIndex) -> tuple:
    """The model's arguments of ``_drag_kernel.add_quadratic_drag`` after the state's (bodies,
    their velocity addresses, drag coefficients; held robots carry none): what a caller that
    adds the drag at every sample binds once."""
    return (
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
    """(4,) bool: robot-floor, payload-floor, robot-payload, robot-robot contact at this step
    (boxes left out: they are counted apart)."""
    out = np.zeros(4, dtype=bool)
    for c in range(d.ncon):
        k1 = index.contact_kind[d.contact.geom1[c]]
        k2 = index.contact_kind[d.contact.geom2[c]]
        if d.contact.dist[c] > 0 or k1 == _OBSTACLE or k2 == _OBSTACLE:
            continue
        if k1 == _DISK and k2 == _DISK:
            out[3] = True
        elif k1 == _DISK or k2 == _DISK:
            out[2] = True
        elif max(k1, k2) in _ON_GROUND:  # a frame or a foot with the ground (OTHER)
            out[max(k1, k2) - 1] = True
    return out


_OBSTACLE, _DISK = int(ContactKind.OBSTACLE), int(ContactKind.ROTOR_DISK)
# robot-floor is column 0 and payload-floor column 1: the kind's value minus 1
_ON_GROUND = (int(ContactKind.ROBOT_FRAME), int(ContactKind.PAYLOAD_FOOT))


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
