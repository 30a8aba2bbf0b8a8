"""Payload pose: centre-of-mass position and body-to-world rotation.

Euler convention (used at every edge that takes angles): R = Rz(yaw) Ry(pitch) Rx(roll), i.e.
``scipy.spatial.transform.Rotation.from_euler('ZYX', [yaw, pitch, roll])``; roll, pitch, yaw are the
paper's alpha, beta, gamma (Tait-Bryan). Angles are radians.

This module is the one home of rotation conversions, all with one argument order: angles as
(roll, pitch, yaw) (separate arguments, or the last axis of an array in that order), quaternions
as (w, x, y, z) (the order MuJoCo and the logs use), matrices body to world, rotation vectors as
axis times angle (rad). Every function is vectorised over leading axes.

They are written here in numpy rather than taken from ``scipy.spatial.transform`` because importing
that package imports all of ``scipy.spatial`` (its share of a short run's start: the README);
the tests check each one against scipy's ``Rotation``, which follows the same formulas (quaternion
from matrix by the largest of the trace and the diagonal, rotation vectors with Taylor series below
1e-3 rad, slerp as ``q_i exp(alpha log(q_i^-1 q_i+1))``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aerotow.errors import fail, require_finite

#: Below this angle (rad) rotation vectors use Taylor series (sin(a/2)/a is 0/0 at 0).
_SMALL_ANGLE = 1e-3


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


# numpy's vectorised arctan2 differs from the C library's in the last bit for some inputs; the C
# library's (the one scipy's Rotation uses) keeps results bit-identical to the earlier code
_atan2_c = np.frompyfunc(math.atan2, 2, 1)


def _atan2(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.asarray(_atan2_c(y, x), dtype=float)


def _norm3(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    # summed in this order (not by np.linalg.norm) so that results match scipy's to the bit
    return np.sqrt((x * x + y * y) + z * z)


def normalized_quaternion(q: np.ndarray) -> np.ndarray:
    """(..., 4) q / |q| for q: (..., 4) w x y z; fails on a zero quaternion."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    norm = np.sqrt(((x * x + y * y) + z * z) + w * w)[..., None]
    if np.any(norm == 0):
        fail("quaternion", q, "must not be zero")
    return q / norm


def rotation_from_quaternion(q: np.ndarray) -> np.ndarray:
    """(..., 4) w x y z (normalised here) -> (..., 3, 3) body-to-world rotation matrices."""
    return _matrix(normalized_quaternion(q))


def _matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    R = np.stack(
        [
            x2 - y2 - z2 + w2,
            2 * (xy - zw),
            2 * (xz + yw),
            2 * (xy + zw),
            -x2 + y2 - z2 + w2,
            2 * (yz - xw),
            2 * (xz - yw),
            2 * (yz + xw),
            -x2 - y2 + z2 + w2,
        ],
        axis=-1,
    )
    return R.reshape(q.shape[:-1] + (3, 3))


def quaternion_from_rotation(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) body-to-world rotations -> (..., 4) w x y z, unit.

    A matrix further than 1e-12 from orthogonal is first replaced by the nearest rotation
    (U V^T of its SVD). Then Shepperd's method: the largest of the trace and the three diagonal
    entries picks the component computed from it, so no division is by a small number."""
    R = np.array(R, dtype=float)
    gram = R @ np.swapaxes(R, -1, -2)
    skewed = ~np.all(np.isclose(gram, np.eye(3), atol=1e-12), axis=(-2, -1))
    if np.any(skewed):
        U, _, Vt = np.linalg.svd(R[skewed])
        R[skewed] = U @ Vt
    tr = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    choice = np.argmax(np.stack([R[..., 0, 0], R[..., 1, 1], R[..., 2, 2], tr], axis=-1), axis=-1)
    q = np.empty(R.shape[:-2] + (4,))
    for i in range(3):  # component i (of x, y, z) is the largest
        sel = choice == i
        j, k = (i + 1) % 3, (i + 2) % 3
        m = R[sel]
        q[sel, 1 + i] = 1 - tr[sel] + 2 * m[:, i, i]
        q[sel, 1 + j] = m[:, j, i] + m[:, i, j]
        q[sel, 1 + k] = m[:, k, i] + m[:, i, k]
        q[sel, 0] = m[:, k, j] - m[:, j, k]
    sel = choice == 3  # w is the largest
    m = R[sel]
    q[sel, 1] = m[:, 2, 1] - m[:, 1, 2]
    q[sel, 2] = m[:, 0, 2] - m[:, 2, 0]
    q[sel, 3] = m[:, 1, 0] - m[:, 0, 1]
    q[sel, 0] = 1 + tr[sel]
    return normalized_quaternion(q)


def euler_from_quaternion(q: np.ndarray) -> np.ndarray:
    """(..., 4) w x y z (normalised here) -> (..., 3) roll, pitch, yaw (rad); roll and yaw in
    [-pi, pi], pitch in [-pi/2, pi/2].

    Bernardes and Viollet's direct method (PLoS ONE 17(11), 2022, as scipy's ``as_euler``): with
    a = w - y, b = x + z, c = y + w, d = z - x, pitch = 2 atan2(|(c, d)|, |(a, b)|) - pi/2 and
    yaw, roll = atan2(b, a) +- atan2(d, c). Within 1e-7 rad of gimbal lock (|pitch| = pi/2)
    only one angle about the vertical is defined: roll is set to 0 and yaw carries it."""
    return _euler(normalized_quaternion(q))


def _euler(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    a, b, c, d = w - y, x + z, y + w, z - x
    beta = 2 * _atan2(np.hypot(c, d), np.hypot(a, b))
    half_sum, half_diff = _atan2(b, a), _atan2(d, c)
    regular = (np.abs(beta) > 1e-7) & (np.abs(beta - np.pi) > 1e-7)
    top = np.abs(beta) <= 1e-7
    yaw = np.where(regular, half_sum + half_diff, np.where(top, 2 * half_sum, 2 * half_diff))
    roll = np.where(regular, half_sum - half_diff, 0.0)
    pitch = beta - np.pi / 2
    out = np.stack([roll, pitch, yaw], axis=-1)
    out = np.where(out < -np.pi, out + 2 * np.pi, out)
    return np.where(out > np.pi, out - 2 * np.pi, out)


def euler_from_rotation(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) body-to-world rotations -> (..., 3) roll, pitch, yaw (rad), as
    :func:`euler_from_quaternion` of :func:`quaternion_from_rotation`."""
    return _euler(quaternion_from_rotation(R))


def quaternion_multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(..., 4) w x y z (unit) of the rotation p q (q first, then p); p, q: (..., 4) w x y z."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    pw, px, py, pz = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    qw, qx, qy, qz = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    # normalised like scipy's composition, so rounding does not drift over repeated products
    return normalized_quaternion(
        np.stack(
            [
                pw * qw - px * qx - py * qy - pz * qz,
                pw * qx + qw * px + (py * qz - pz * qy),
                pw * qy + qw * py + (pz * qx - px * qz),
                pw * qz + qw * pz + (px * qy - py * qx),
            ],
            axis=-1,
        )
    )


def quaternion_inverse(q: np.ndarray) -> np.ndarray:
    """(..., 4) the inverse (conjugate) of unit quaternions q: (..., 4) w x y z."""
    q = np.array(q, dtype=float, copy=True)
    q[..., 1:] *= -1
    return q


def quaternion_from_rotvec(v: np.ndarray) -> np.ndarray:
    """(..., 3) rotation vectors (axis times angle, rad) -> (..., 4) w x y z."""
    v = np.asarray(v, dtype=float)
    angle = _norm3(v[..., 0], v[..., 1], v[..., 2])[..., None]
    small = angle <= _SMALL_ANGLE
    a2 = angle * angle
    # sin(a/2)/a: its Taylor series below the threshold, the division elsewhere
    scale = np.where(
        small, 0.5 - a2 / 48 + a2 * a2 / 3840, np.sin(angle / 2) / np.where(small, 1.0, angle)
    )
    return np.concatenate([np.cos(angle / 2), scale * v], axis=-1)


def rotvec_from_quaternion(q: np.ndarray) -> np.ndarray:
    """(..., 4) w x y z (unit) -> (..., 3) rotation vectors, angle in [0, pi]."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    # the representative with w >= 0 (w = 0: first nonzero of x, y, z positive) has angle <= pi
    flip = (w < 0) | ((w == 0) & ((x < 0) | ((x == 0) & ((y < 0) | ((y == 0) & (z < 0))))))
    q = np.where(flip[..., None], -q, q)
    angle = (2 * _atan2(_norm3(q[..., 1], q[..., 2], q[..., 3]), q[..., 0]))[..., None]
    small = angle <= _SMALL_ANGLE
    a2 = angle * angle
    scale = np.where(
        small, 2 + a2 / 12 + 7 * a2 * a2 / 2880, angle / np.where(small, 1.0, np.sin(angle / 2))
    )
    return scale * q[..., 1:]


def rotation_from_rotvec(v: np.ndarray) -> np.ndarray:
    """(..., 3) rotation vectors (rad) -> (..., 3, 3) rotation matrices."""
    return _matrix(quaternion_from_rotvec(v))  # unit by construction: not normalised again


def rotation_angle(q: np.ndarray) -> np.ndarray:
    """(...) rad in [0, pi]: the angle of unit quaternions q: (..., 4) w x y z."""
    q = np.asarray(q, dtype=float)
    return 2 * _atan2(_norm3(q[..., 1], q[..., 2], q[..., 3]), np.abs(q[..., 0]))


def slerp(times: np.ndarray, quats: np.ndarray, at: np.ndarray) -> np.ndarray:
    """(k, 4) w x y z: the key rotations ``quats`` (m, 4) at increasing ``times`` (m,) s,
    interpolated at ``at`` (k,) s within [times[0], times[-1]] along the shortest arc of each
    interval: q_i exp(alpha log(q_i^-1 q_i+1)), alpha the fraction of the interval passed."""
    times = np.asarray(times, dtype=float)
    at = np.asarray(at, dtype=float)
    quats = normalized_quaternion(quats)
    if at.size and (at.min() < times[0] or at.max() > times[-1]):
        fail("slerp.at", at, f"must lie within [{times[0]}, {times[-1]}]")
    steps = rotvec_from_quaternion(quaternion_multiply(quaternion_inverse(quats[:-1]), quats[1:]))
    i = np.clip(np.searchsorted(times, at) - 1, 0, len(times) - 2)
    alpha = (at - times[i]) / (times[i + 1] - times[i])
    return quaternion_multiply(quats[i], quaternion_from_rotvec(steps[i] * alpha[:, None]))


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
