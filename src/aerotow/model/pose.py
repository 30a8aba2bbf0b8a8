"""Payload pose: centre-of-mass position and body-to-world rotation.

Euler convention (used at every edge that takes angles): R = Rz(yaw) Ry(pitch) Rx(roll), i.e.
``scipy.spatial.transform.Rotation.from_euler('ZYX', [yaw, pitch, roll])``; roll, pitch, yaw are the
paper's alpha, beta, gamma (Tait-Bryan). Angles are radians.

This module is the one home of rotation conversions, all with one argument order: angles as
(roll, pitch, yaw) (separate arguments, or the last axis of an array in that order), quaternions
as (w, x, y, z) (the order MuJoCo and the logs use), matrices body to world.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from aerotow.errors import fail, require_finite


def rotation_from_euler(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), vectorised.

    roll, pitch, yaw: (...) radians. Returns (..., 3, 3) body-to-world rotation matrices.
    """
    roll, pitch, yaw = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (roll, pitch, yaw))
    )
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    R = np.empty(roll.shape + (3, 3))
    R[..., 0, 0] = cy * cp
    R[..., 0, 1] = cy * sp * sr - sy * cr
    R[..., 0, 2] = cy * sp * cr + sy * sr
    R[..., 1, 0] = sy * cp
    R[..., 1, 1] = sy * sp * sr + cy * cr
    R[..., 1, 2] = sy * sp * cr - cy * sr
    R[..., 2, 0] = -sp
    R[..., 2, 1] = cp * sr
    R[..., 2, 2] = cp * cr
    return R


def skew(v: np.ndarray) -> np.ndarray:
    """(3, 3) matrix [v]x with [v]x w = v x w; v: (3,)."""
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def quaternion_from_euler(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(..., 4) w, x, y, z of R = Rz(yaw) Ry(pitch) Rx(roll); roll, pitch, yaw: (...) rad."""
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=-1,
    )


def euler_from_quaternion(q: np.ndarray) -> np.ndarray:
    """(..., 4) w x y z -> (..., 3) roll, pitch, yaw (rad)."""
    q = np.asarray(q, dtype=float)
    return Rotation.from_quat(q[..., [1, 2, 3, 0]]).as_euler("ZYX")[..., ::-1]


def euler_from_rotation(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) body-to-world rotations -> (..., 3) roll, pitch, yaw (rad)."""
    return Rotation.from_matrix(R).as_euler("ZYX")[..., ::-1]


def quaternion_from_rotation(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) body-to-world rotations -> (..., 4) w x y z."""
    return Rotation.from_matrix(R).as_quat()[..., [3, 0, 1, 2]]


def check_no_flip(roll: np.ndarray, pitch: np.ndarray, field: str = "pose") -> None:
    """Fail unless |roll| < pi/2 and |pitch| < pi/2 everywhere (the paper's assumption 3)."""
    roll = np.asarray(roll, dtype=float)
    pitch = np.asarray(pitch, dtype=float)
    bad_r = np.abs(roll) >= np.pi / 2
    if np.any(bad_r):
        fail(
            f"{field}.roll",
            roll[bad_r].flat[0],
            "|roll| must be < pi/2 (the payload must not flip)",
        )
    bad_p = np.abs(pitch) >= np.pi / 2
    if np.any(bad_p):
        fail(
            f"{field}.pitch",
            pitch[bad_p].flat[0],
            "|pitch| must be < pi/2 (the payload must not flip)",
        )


@dataclass(frozen=True)
class Pose:
    """position: (3,) world position of the centre of mass, m. rotation: (3, 3) body to world."""

    position: np.ndarray
    rotation: np.ndarray

    def __post_init__(self) -> None:
        p = require_finite("pose.position", self.position)
        if p.shape != (3,):
            fail("pose.position", p, "must be [x, y, z]")
        R = require_finite("pose.rotation", self.rotation)
        if (
            R.shape != (3, 3)
            or not np.allclose(R @ R.T, np.eye(3), atol=1e-9)
            or np.linalg.det(R) <= 0
        ):
            fail("pose.rotation", R, "must be a proper rotation matrix")
        p = p.copy()
        R = R.copy()
        p.setflags(write=False)
        R.setflags(write=False)
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "rotation", R)

    @classmethod
    def from_euler(cls, position: np.ndarray, roll: float, pitch: float, yaw: float) -> Pose:
        """Pose from centre-of-mass position (m) and roll, pitch, yaw (rad); rejects a flipped payload."""
        angles = require_finite("pose.angles", [roll, pitch, yaw])
        check_no_flip(angles[0], angles[1])
        return cls(np.asarray(position, dtype=float), rotation_from_euler(*angles))

    @classmethod
    def from_vector(cls, v: np.ndarray) -> Pose:
        """Pose from [x, y, z, roll, pitch, yaw] (m, rad)."""
        v = require_finite("pose", v)
        if v.shape != (6,):
            fail("pose", v, "must be 6 numbers: x y z roll pitch yaw")
        return cls.from_euler(v[:3], v[3], v[4], v[5])

    def euler(self) -> np.ndarray:
        """(3,) roll, pitch, yaw in radians (ZYX convention)."""
        return euler_from_rotation(self.rotation)

    def to_world(self, body_points: np.ndarray, com: np.ndarray) -> np.ndarray:
        """World coordinates of body-frame points: r + R (x - c). body_points: (..., 3), m."""
        return self.position + (np.asarray(body_points) - com) @ self.rotation.T
