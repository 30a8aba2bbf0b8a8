"""Rotation conversions of ``aerotow.model.pose`` against scipy's ``Rotation`` (an independent
implementation of the same conventions), and the convex hull of ``aerotow.model.payload`` against
scipy's Qhull."""

import numpy as np
import pytest
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation, Slerp

from aerotow.errors import AerotowError
from aerotow.model import pose as rot
from aerotow.model.payload import convex_hull_2d

RNG = np.random.default_rng(7)
RAW = RNG.normal(size=(2000, 4))  # unnormalised w x y z
RAW2 = RNG.normal(size=(2000, 4))
# rotation vectors across the Taylor-series threshold (1e-3 rad) and up to pi
ROTVEC = RNG.normal(size=(2000, 3)) * RNG.choice([1e-6, 9e-4, 1.1e-3, 0.5, 3.0], size=(2000, 1))


def _scipy(q: np.ndarray) -> Rotation:
    return Rotation.from_quat(q[..., [1, 2, 3, 0]])


def _wxyz(r: Rotation) -> np.ndarray:
    return r.as_quat()[..., [3, 0, 1, 2]]


def _same(a: np.ndarray, b: np.ndarray) -> None:
    # the same formulas in the same order: equal to rounding (bit-equal on the development
    # machine, where numpy's and the C library's trigonometry agree)
    np.testing.assert_allclose(a, b, rtol=0, atol=4e-16)


def _same_rotation(qa: np.ndarray, qb: np.ndarray) -> None:
    # q and -q are one rotation
    sign = np.where((qa * qb).sum(axis=-1) < 0, -1.0, 1.0)[..., None]
    _same(qa, sign * qb)


def test_quaternion_and_matrix_conversions_match_scipy():
    R = _scipy(RAW).as_matrix()
    _same(rot.rotation_from_quaternion(RAW), R)
    _same(rot.quaternion_from_rotation(R), _wxyz(Rotation.from_matrix(R)))
    # round trip, and every branch of Shepperd's method (trace, then each diagonal entry largest)
    q = rot.quaternion_from_rotation(R)
    _same_rotation(q, rot.normalized_quaternion(RAW))
    tr = np.trace(R, axis1=1, axis2=2)
    choice = np.argmax(np.stack([R[:, 0, 0], R[:, 1, 1], R[:, 2, 2], tr], 1), axis=1)
    assert set(choice) == {0, 1, 2, 3}


def test_quaternion_from_a_skewed_matrix_uses_the_nearest_rotation():
    R = _scipy(RAW[:50]).as_matrix() + 1e-6 * RNG.normal(size=(50, 3, 3))
    np.testing.assert_allclose(
        rot.quaternion_from_rotation(R), _wxyz(Rotation.from_matrix(R)), rtol=0, atol=1e-15
    )


def test_euler_angles_match_scipy_and_round_trip():
    _same(rot.euler_from_quaternion(RAW), _scipy(RAW).as_euler("ZYX")[:, ::-1])
    angles = RNG.uniform([-np.pi, -1.5, -np.pi], [np.pi, 1.5, np.pi], size=(2000, 3))
    R = rot.rotation_from_euler(*angles.T)
    _same(rot.euler_from_rotation(R), Rotation.from_matrix(R).as_euler("ZYX")[:, ::-1])
    np.testing.assert_allclose(rot.euler_from_rotation(R), angles, atol=1e-12)
    # gimbal lock: pitch is +-pi/2 and the rotation about the vertical lands in yaw
    for pitch in (np.pi / 2, -np.pi / 2):
        R = rot.rotation_from_euler(0.3, pitch, -0.2)
        roll, p, yaw = rot.euler_from_rotation(R)
        assert roll == 0.0 and p == pytest.approx(pitch)
        np.testing.assert_allclose(rot.rotation_from_euler(roll, p, yaw), R, atol=1e-7)


def test_rotation_vectors_match_scipy():
    _same(rot.quaternion_from_rotvec(ROTVEC), _wxyz(Rotation.from_rotvec(ROTVEC)))
    _same(rot.rotation_from_rotvec(ROTVEC), Rotation.from_rotvec(ROTVEC).as_matrix())
    unit = rot.normalized_quaternion(RAW)
    _same(rot.rotvec_from_quaternion(unit), _scipy(RAW).as_rotvec())
    # the representative returned has angle <= pi, also for w < 0 and w == 0
    assert np.all(np.linalg.norm(rot.rotvec_from_quaternion(-unit), axis=1) <= np.pi + 1e-15)
    _same(rot.rotvec_from_quaternion(np.array([0.0, 0.0, -1.0, 0.0])), [0.0, np.pi, 0.0])


def test_products_inverses_angles_and_slerp_match_scipy():
    a, b = rot.normalized_quaternion(RAW), rot.normalized_quaternion(RAW2)
    ab = rot.quaternion_multiply(a, rot.quaternion_inverse(b))
    _same(ab, _wxyz(_scipy(RAW) * _scipy(RAW2).inv()))
    _same(rot.rotation_angle(ab), (_scipy(RAW) * _scipy(RAW2).inv()).magnitude())
    _same(
        rot.quaternion_multiply(rot.quaternion_from_rotvec(ROTVEC), b),
        _wxyz(Rotation.from_rotvec(ROTVEC) * _scipy(RAW2)),
    )
    # composition order: p q applies q first
    np.testing.assert_allclose(
        rot.rotation_from_quaternion(rot.quaternion_multiply(a, b)),
        rot.rotation_from_quaternion(a) @ rot.rotation_from_quaternion(b),
        atol=1e-14,
    )
    times = np.concatenate([[0.0], np.sort(RNG.uniform(0, 10, 18)), [10.0]])
    keys = RNG.normal(size=(20, 4))
    at = np.linspace(0.0, 10.0, 777)
    _same(rot.slerp(times, keys, at), _wxyz(Slerp(times, _scipy(keys))(at)))
    with pytest.raises(AerotowError, match=r"slerp\.at"):
        rot.slerp(times, keys, np.array([10.5]))
    with pytest.raises(AerotowError, match="quaternion"):
        rot.normalized_quaternion(np.zeros(4))


@pytest.mark.parametrize("n", [3, 4, 7, 30])
def test_convex_hull_matches_qhull(n):
    for _ in range(20):
        pts = RNG.normal(size=(n, 2)) * RNG.uniform(0.01, 100)
        ring = convex_hull_2d(pts)
        assert set(ring) == set(ConvexHull(pts).vertices)
        assert ring[0] == ring.min()
        # counter-clockwise: every turn is to the left
        a, b, c = pts[ring], pts[np.roll(ring, -1)], pts[np.roll(ring, -2)]
        turn = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
        assert np.all(turn > 0)


def test_convex_hull_leaves_out_points_on_edges_and_refuses_a_line():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0], [0.5, 0.5]], float)
    assert convex_hull_2d(square).tolist() == [0, 1, 2, 3]
    for bad in ([[0, 0], [1, 1], [2, 2]], [[0, 0], [0, 0], [0, 0]], [[0, 0], [1, 0]]):
        with pytest.raises(ValueError, match="enclose"):
            convex_hull_2d(np.array(bad, float))
