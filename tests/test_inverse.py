"""Closed-form inverse problem (three robots, normalized coordinates)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import least_squares

from aerotow.errors import AerotowError
from aerotow.model import Pose, rotation_from_euler
from aerotow.statics import (
    equilibrium_residual,
    min_separation,
    normalized_from_robots,
    paper_frame,
    solve_normalized,
    tensions_from_positions,
    violations,
)

FIG9 = {"b": (-0.2724, -0.3054, -0.3054), "c": (0.0, 0.0, -0.9), "d": (0.6, 0.45, -0.9)}

angle = st.floats(-1.4, 1.4)
coord = st.floats(-2.0, 2.0)


def about_origin_residual(robots, attachments, com, mass, g, lam):
    """Independent route: the paper's eq. (2) as printed, moments about the world origin."""
    u = robots - attachments
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    w = np.concatenate([u, np.cross(attachments, u)], axis=-1)  # (n, 6)
    e3 = np.array([0.0, 0.0, 1.0])
    grav = -mass * g * np.concatenate([e3, np.cross(com, e3)])
    return np.linalg.norm(lam @ w + grav) / (mass * g)


@settings(max_examples=300, deadline=None)
@given(
    roll=angle,
    pitch=angle,
    yaw=st.floats(-np.pi, np.pi),
    x1=coord,
    y1=coord,
    y2=coord,
    pos=st.tuples(*[st.floats(-3, 3)] * 3),
)
def test_inverse_solution_is_an_equilibrium(team, roll, pitch, yaw, x1, y1, y2, pos):
    pose = Pose.from_euler(np.array(pos), roll, pitch, yaw)
    sol = solve_normalized(team, pose.position, pose.rotation, x1, y1, y2)
    m, g = team.payload.mass, team.gravity
    res = about_origin_residual(sol.robots, sol.attachments, pose.position, m, g, sol.tensions)
    assert res < 1e-9
    assert (
        equilibrium_residual(sol.robots, sol.attachments, pose.position, m, g, sol.tensions) < 1e-9
    )
    lengths = np.linalg.norm(sol.robots - sol.attachments, axis=-1)
    np.testing.assert_allclose(lengths, team.cable_lengths, rtol=1e-12)
    assert np.all(sol.tensions > 0)
    # attachments really are the payload's points at this pose
    np.testing.assert_allclose(
        sol.attachments, pose.to_world(team.payload.attachments, team.payload.com), atol=1e-12
    )


@settings(max_examples=100, deadline=None)
@given(
    roll=st.floats(-0.5, 0.5),
    pitch=st.floats(-0.5, 0.5),
    yaw=st.floats(-np.pi, np.pi),
    x1=st.floats(-1, 1),
    y1=st.floats(-1, 1),
    y2=st.floats(-1, 1),
)
def test_inverse_on_a_general_three_point_payload(offset_triangle, roll, pitch, yaw, x1, y1, y2):
    """Clockwise attachments, off-centroid and off-plane centre of mass, unequal cables."""
    t = offset_triangle
    pose = Pose.from_euler(np.array([0.3, -0.2, 2.0]), roll, pitch, yaw)
    sol = solve_normalized(t, pose.position, pose.rotation, x1, y1, y2)
    res = about_origin_residual(
        sol.robots, sol.attachments, pose.position, t.payload.mass, t.gravity, sol.tensions
    )
    assert res < 1e-9
    np.testing.assert_allclose(
        np.linalg.norm(sol.robots - sol.attachments, axis=-1), t.cable_lengths, rtol=1e-12
    )
    assert np.all(sol.tensions > 0)
    # least squares on the positions alone finds the same tensions (second route)
    lam, rel = tensions_from_positions(
        sol.robots, sol.attachments, pose.position, t.payload.mass, t.gravity
    )
    assert rel < 1e-9
    np.testing.assert_allclose(lam, sol.tensions, rtol=1e-8, atol=1e-10)


def test_batched_inverse_equals_one_by_one(team):
    rng = np.random.default_rng(7)
    ang = rng.uniform(-1.2, 1.2, (50, 3))
    R = rotation_from_euler(ang[:, 0], ang[:, 1], ang[:, 2])
    pos = rng.uniform(-1, 1, (50, 3))
    free = rng.uniform(-1, 1, (50, 3))
    batch = solve_normalized(team, pos, R, free[:, 0], free[:, 1], free[:, 2])
    for k in range(0, 50, 7):
        one = solve_normalized(team, pos[k], R[k], *free[k])
        np.testing.assert_allclose(batch.robots[k], one.robots, atol=1e-14)
        np.testing.assert_allclose(batch.tensions[k], one.tensions, atol=1e-14)


def test_normalized_round_trip(team):
    pose = Pose.from_euler([0.5, 0.1, 1.2], 0.4, -0.3, 1.0)
    sol = solve_normalized(team, pose.position, pose.rotation, 0.3, -0.2, 0.7)
    qh = normalized_from_robots(team, pose.position, pose.rotation, sol.robots)
    np.testing.assert_allclose(qh, sol.normalized, atol=1e-12)


def equilibrium_by_root_finding(team, free):
    """Second route for the level pose: solve all six equations of (3) numerically for
    (x_hat2, x_hat3, y_hat3, lambda_1..3), without the closed form."""
    frame = paper_frame(team.payload)
    P, c = frame.attachments, frame.com
    mg = team.weight

    def eqs(z):
        qh = np.array([[free[0], free[1], 1], [z[0], free[2], 1], [z[1], z[2], 1]])
        u = qh / np.linalg.norm(qh, axis=1, keepdims=True)
        lam = z[3:]
        force = lam @ u - [0, 0, mg]
        moment = lam @ np.cross(P, u) - np.cross(c, [0, 0, mg])
        return np.concatenate([force, moment])

    sol = least_squares(eqs, x0=np.array([0, 0, 0, 1, 1, 1.0]), xtol=1e-15, ftol=1e-15, gtol=1e-15)
    assert np.abs(sol.fun).max() < 1e-12
    return sol.x


@pytest.mark.parametrize("name", sorted(FIG9))
def test_paper_fig9_configurations_are_valid(team, level, name):
    free = FIG9[name]
    sol = solve_normalized(team, level.position, level.rotation, *free)
    z = equilibrium_by_root_finding(team, free)
    np.testing.assert_allclose(
        [sol.normalized[1, 0], sol.normalized[2, 0], sol.normalized[2, 1]], z[:3], atol=1e-10
    )
    np.testing.assert_allclose(sol.tensions, z[3:], atol=1e-10)
    # the paper's claim: lambda_i < m g / 2 and pairwise separations > 1 m
    assert np.all(sol.tensions < team.weight / 2)
    assert min_separation(sol.robots) > 1.0
    assert violations(sol.robots, sol.tensions, lambda_max=team.weight / 2, d_min=1.0) == []


def test_fig9c_by_hand(team, level):
    """{0, 0, -0.9}: level payload, centroid CoM gives mu_i = m g / 3; then by (6) y_hat3 = 0.9,
    x_hat3 = (a2 y_hat2 + a3 y_hat3) / b3 = (-0.9 + 0.45) / 0.87 and x_hat2 = -x_hat3."""
    sol = solve_normalized(team, level.position, level.rotation, 0.0, 0.0, -0.9)
    mu = team.weight / 3
    x3 = (-0.9 + 0.5 * 0.9) / 0.87
    np.testing.assert_allclose(sol.normalized[:, :2], [[0, 0], [-x3, -0.9], [x3, 0.9]], atol=1e-14)
    expected = mu * np.sqrt([1.0, 1 + x3**2 + 0.81, 1 + x3**2 + 0.81])
    np.testing.assert_allclose(sol.tensions, expected, rtol=1e-14)
    np.testing.assert_allclose(sol.tensions, [0.8175, 1.17831747, 1.17831747], atol=1e-8)
    # robot 1 straight above P1 at one cable length
    np.testing.assert_allclose(sol.robots[0], sol.attachments[0] + [0, 0, 1.0], atol=1e-14)
    np.testing.assert_allclose(min_separation(sol.robots), 1.5264788862, atol=1e-9)


def test_tensions_are_barycentric(team):
    """For any pose, mu = m g cos(tilt) * barycentric(C): check tensions / |q_hat| directly."""
    pose = Pose.from_euler([0, 0, 1], 0.5, 0.3, -0.2)
    sol = solve_normalized(team, pose.position, pose.rotation, 0.1, 0.2, 0.3)
    mu = sol.tensions / np.linalg.norm(sol.normalized, axis=-1)
    np.testing.assert_allclose(mu, team.weight * pose.rotation[2, 2] / 3, rtol=1e-13)


def test_impossible_pose_is_rejected(offset_triangle):
    # Centre of mass 5 cm below the plane: a strong tilt moves the gravity line out of the triangle.
    pose = Pose.from_euler([0, 0, 1], 1.45, 0.0, 0.0)
    with pytest.raises(AerotowError, match="line of gravity"):
        solve_normalized(offset_triangle, pose.position, pose.rotation, 0, 0, 0)


def test_closed_form_needs_three_points(square):
    with pytest.raises(AerotowError, match="exactly 3"):
        solve_normalized(square, np.zeros(3), np.eye(3), 0, 0, 0)


def test_nan_normalized_rejected(team):
    # the public function refuses it at its boundary, naming its argument (yh1)
    with pytest.raises(AerotowError, match=r"normalized\.y_hat1|yh1 = nan"):
        solve_normalized(team, np.zeros(3), np.eye(3), 0, np.nan, 0)


def test_solve_inverse_is_what_the_cli_prints(capsys):
    """statics.inverse.solve_inverse (the library) gives the inverse command's --json object, and
    its residual and violations are the statics' own: the closed form holds the payload (residual
    at rounding), a 0.5 N tension bound is broken by every cable (0.88-0.96 N), and the
    allocation's tensions agree with the least-squares tensions of the positions it returns."""
    import json

    from aerotow.cli.main import main
    from aerotow.model import Pose, paper_team
    from aerotow.statics.inverse import solve_inverse

    team = paper_team()
    pose = Pose.from_vector(np.array([0.0, 0.0, 1.5, 0.0, 0.0, 0.0]))
    free = (-0.2724, -0.3054, -0.3054)
    r = solve_inverse(team, pose, normalized=free, lambda_max=team.weight / 2, d_min=1.0)
    assert r.method == "closed-form" and r.valid and r.residual < 1e-12
    assert (
        main(
            ["inverse", "--pose", "0", "0", "1.5", "0", "0", "0", "--normalized", *map(str, free)]
            + ["--json"]
        )
        == 0
    )
    assert json.loads(capsys.readouterr().out) == json.loads(json.dumps(r.to_dict()))
    tight = solve_inverse(team, pose, normalized=free, lambda_max=0.5, d_min=1.0)
    assert len(tight.violations) == 3 and all("exceeds lambda_max" in v for v in tight.violations)
    alloc = solve_inverse(team, pose, lambda_max=team.weight, d_min=0.5)
    assert alloc.method == "allocation" and alloc.normalized is not None and alloc.residual < 1e-9
    lam, _ = tensions_from_positions(
        alloc.robots, alloc.attachments, pose.position, team.payload.mass, team.gravity
    )
    np.testing.assert_allclose(lam, alloc.tensions, atol=1e-7)
