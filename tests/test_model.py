import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from aerotow.errors import AerotowError
from aerotow.model import (
    Payload,
    Pose,
    Robot,
    Team,
    paper_payload,
    regular_polygon_payload,
    rotation_from_euler,
    team_from_dict,
)
from aerotow.model.payload import plate_mass_properties


def monte_carlo_plate_inertia(tri, mass, n=2_000_000, seed=1):
    """Independent route: sample the triangle uniformly and sum m/N * (|x|^2 I - x x^T)."""
    rng = np.random.default_rng(seed)
    u, v = rng.random((2, n))
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    pts = tri[0] + u[:, None] * (tri[1] - tri[0]) + v[:, None] * (tri[2] - tri[0])
    c = pts.mean(axis=0)
    d = pts - c
    cov = mass / n * d.T @ d
    return c, np.trace(cov) * np.eye(3) - cov


def test_paper_payload_mass_properties():
    p = paper_payload()
    np.testing.assert_allclose(p.com, [0.5, 0.29, 0.0], atol=1e-15)
    assert p.mass == 0.25
    c, inertia = monte_carlo_plate_inertia(p.attachments, p.mass)
    np.testing.assert_allclose(p.com, c, atol=2e-3)
    np.testing.assert_allclose(p.inertia, inertia, atol=5e-5)
    # perpendicular axes theorem for a plate
    assert p.inertia[2, 2] == pytest.approx(p.inertia[0, 0] + p.inertia[1, 1], rel=1e-12)


def test_plate_inertia_closed_forms():
    s = 0.7
    eq = np.array([[0, 0, 0], [s, 0, 0], [s / 2, s * np.sqrt(3) / 2, 0]])
    _, inertia = plate_mass_properties(eq, 2.0)
    assert inertia[2, 2] == pytest.approx(2.0 * s**2 / 12, rel=1e-12)
    sq = regular_polygon_payload(4, 1 / np.sqrt(2), 1.0)  # unit square, rotated 45 degrees
    assert sq.inertia[2, 2] == pytest.approx(1.0 / 6, rel=1e-12)
    hexa = regular_polygon_payload(6, 0.8, 0.6)
    assert hexa.inertia[2, 2] == pytest.approx(5 / 12 * 0.6 * 0.8**2, rel=1e-12)
    np.testing.assert_allclose(hexa.com, 0, atol=1e-15)


def test_plate_com_shift_uses_parallel_axes():
    base = paper_payload()
    moved = Payload.plate(base.attachments, base.mass, com=base.com + [0.05, 0.02, 0.0])
    d = np.array([0.05, 0.02, 0.0])
    expected = base.inertia + base.mass * (d @ d * np.eye(3) - np.outer(d, d))
    np.testing.assert_allclose(moved.inertia, expected, atol=1e-15)


def test_euler_convention_matches_scipy():
    rng = np.random.default_rng(3)
    ang = rng.uniform(-np.pi, np.pi, (100, 3))
    R = rotation_from_euler(ang[:, 0], ang[:, 1], ang[:, 2])
    ref = Rotation.from_euler("ZYX", ang[:, ::-1]).as_matrix()
    np.testing.assert_allclose(R, ref, atol=1e-14)
    pose = Pose.from_euler([1, 2, 3], 0.3, -0.4, 2.0)
    np.testing.assert_allclose(pose.euler(), [0.3, -0.4, 2.0], atol=1e-14)


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: Payload.plate(np.eye(3), -1.0), "payload.mass"),
        (lambda: Payload.plate(np.eye(3), np.nan), "payload.mass"),
        (lambda: Payload.plate([[0, 0, 0], [1, 0, 0], [2, 0, 0]], 1.0), "collinear"),
        (
            lambda: Payload.plate([[0, 0, 0], [1, 0, 0], [0, 1, 0]], 1.0, com=[2, 2, 0]),
            "payload.com",
        ),
        (lambda: Payload.plate([[0, 0, 0], [1, 0, 0], [0, np.inf, 0]], 1.0), "NaN or inf"),
        (lambda: Payload(np.eye(3), 1.0, [0.3, 0.3, 0.3], np.diag([1.0, 1.0, 3.0])), "triangle"),
        (lambda: Team(paper_payload(), np.array([1.0, -1.0, 1.0]), (Robot(),)), "cables.length"),
        (lambda: Team(paper_payload(), np.ones(3), (Robot(), Robot())), "robots"),
        (lambda: Robot(mass=0.0), "robot.mass"),
        (lambda: Pose.from_euler([0, 0, 1], np.pi / 2, 0, 0), "pose.roll"),
        (lambda: Pose.from_euler([0, 0, 1], 0, -2.0, 0), "pose.pitch"),
        (lambda: Pose.from_euler([0, np.nan, 1], 0, 0, 0), "pose.position"),
    ],
)
def test_bad_model_input_names_the_field(make, field):
    with pytest.raises(AerotowError) as err:
        make()
    msg = str(err.value)
    assert field in msg
    assert "\n" not in msg


def test_yaml_team_and_errors(tmp_path, square):
    assert square.n == 4 and square.payload.mass == 0.4
    np.testing.assert_allclose(square.payload.inertia.diagonal(), [0.4 / 12, 0.4 / 12, 0.4 / 6])
    cases = {
        "payload: [1, 2": "malformed YAML at line",
        "payload:\n  mass: 1\n": "payload.attachments",
        "payload:\n  mass: x\n  attachments: [[0,0,0],[1,0,0],[0,1,0]]\n": "payload.mass",
        "payload:\n  mass: 1\n  attachments: [[0,0,0],[1,0,0],[0,1,0]]\n  colour: red\n": "colour",
        "payload:\n  mass: 1\n  attachments: [[0,0,0],[1,0],[0,1,0]]\n": "payload.attachments.1",
        "payload:\n  mass: 1\n  attachments: [[0,0,0],[1,0,0],[0,1,0]]\ncables:\n  length: [1, 1]\n": "cables.length",
        "- 1\n- 2\n": "top level",
    }
    for text, needle in cases.items():
        f = tmp_path / "t.yaml"
        f.write_text(text)
        from aerotow.model import load_team

        with pytest.raises(AerotowError) as err:
            load_team(f)
        assert needle in str(err.value), (text, str(err.value))
        assert "\n" not in str(err.value)


def test_team_from_dict_custom_com_and_inertia():
    t = team_from_dict(
        {
            "payload": {
                "mass": 0.3,
                "attachments": [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
                "com": [0.3, 0.3, -0.1],
                "inertia": np.diag([1e-2, 1e-2, 2e-2]).tolist(),
            },
            "cables": {"length": [1, 2, 3]},
        }
    )
    np.testing.assert_allclose(t.cable_lengths, [1, 2, 3])
    np.testing.assert_allclose(t.payload.com, [0.3, 0.3, -0.1])
