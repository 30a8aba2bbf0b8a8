"""General-n tension allocation, cross-checked against the closed form and independent optimisers."""

import numpy as np
import pytest
from scipy.optimize import minimize

from aerotow.errors import AerotowError, InfeasibleError
from aerotow.model import Pose, team_from_dict
from aerotow.statics import (
    allocate,
    equilibrium_residual,
    normalized_from_robots,
    solve_normalized,
    tensions_from_positions,
    wrench_matrix,
)


def random_poses(seed, k, tilt=0.5):
    rng = np.random.default_rng(seed)
    for _ in range(k):
        r, p = rng.uniform(-tilt, tilt, 2)
        yield Pose.from_euler(rng.uniform(-1, 1, 3) + [0, 0, 2], r, p, rng.uniform(-np.pi, np.pi))


def check_allocation(team, pose, a, lmin, lmax, max_angle):
    assert a.residual < 1e-8
    # independent: statics from the placed robots alone
    lam, rel = tensions_from_positions(
        a.robots, a.attachments, pose.position, team.payload.mass, team.gravity
    )
    assert rel < 1e-8
    W = wrench_matrix(a.robots, a.attachments, pose.position)
    if (
        np.linalg.matrix_rank(W, tol=1e-9) == team.n
    ):  # otherwise tensions are not unique (parallel cables)
        np.testing.assert_allclose(lam, a.tensions, rtol=1e-6, atol=1e-8)
    assert (
        equilibrium_residual(
            a.robots, a.attachments, pose.position, team.payload.mass, team.gravity, a.tensions
        )
        < 1e-8
    )
    np.testing.assert_allclose(
        np.linalg.norm(a.robots - a.attachments, axis=1), team.cable_lengths, rtol=1e-12
    )
    assert np.all(a.tensions >= lmin * (1 - 1e-7))
    if lmax is not None:
        assert np.all(a.tensions <= lmax * (1 + 1e-7))
    angle = np.arccos(np.clip(a.forces[:, 2] / a.tensions, -1, 1))
    assert np.all(angle <= max_angle + 1e-6)


@pytest.mark.parametrize("which", ["team", "square", "hexagon"])
def test_allocation_holds_the_payload(request, which):
    team = request.getfixturevalue(which)
    lmin, lmax, max_angle = 0.1 * team.weight / team.n, 0.8 * team.weight, 1.0
    for pose in random_poses(hash(which) % 1000, 6):
        a = allocate(team, pose, lambda_min=lmin, lambda_max=lmax, max_angle=max_angle)
        check_allocation(team, pose, a, lmin, lmax, max_angle)
        b = allocate(
            team,
            pose,
            lambda_min=lmin,
            lambda_max=lmax,
            max_angle=max_angle,
            objective="max_tension",
        )
        check_allocation(team, pose, b, lmin, lmax, max_angle)
        assert b.tensions.max() <= a.tensions.max() + 1e-7
        assert np.sum(a.tensions**2) <= np.sum(b.tensions**2) + 1e-7


def test_unconstrained_optimum_is_the_minimum_norm_solution(hexagon):
    """With no bound active, min sum |T_i|^2 s.t. equilibrium is the pseudo-inverse solution."""
    team = hexagon
    pose = Pose.from_euler([0.2, 0.1, 2.0], 0.2, -0.1, 0.4)
    a = allocate(team, pose)
    att = pose.to_world(team.payload.attachments, team.payload.com)
    arms = att - pose.position
    A = np.zeros((6, 3 * team.n))
    for i in range(team.n):
        A[:3, 3 * i : 3 * i + 3] = np.eye(3)
        A[3:, 3 * i : 3 * i + 3] = [
            [0, -arms[i, 2], arms[i, 1]],
            [arms[i, 2], 0, -arms[i, 0]],
            [-arms[i, 1], arms[i, 0], 0],
        ]
    t = np.linalg.pinv(A) @ np.array([0, 0, team.weight, 0, 0, 0])
    np.testing.assert_allclose(a.forces.ravel(), t, atol=1e-7)


def test_three_robots_agree_with_the_closed_form(team):
    for pose in random_poses(11, 5, tilt=1.0):
        a = allocate(team, pose, lambda_max=0.45 * team.weight, max_angle=1.2)
        qh = normalized_from_robots(team, pose.position, pose.rotation, a.robots)
        c = solve_normalized(team, pose.position, pose.rotation, qh[0, 0], qh[0, 1], qh[1, 1])
        np.testing.assert_allclose(c.robots, a.robots, atol=1e-7)
        np.testing.assert_allclose(c.tensions, a.tensions, atol=1e-7)
        np.testing.assert_allclose(c.normalized, qh, atol=1e-7)


def test_three_robot_optimum_matches_a_search_over_normalized_coordinates(team):
    """Second optimiser: SLSQP over the paper's free coordinates with the closed form inside."""
    pose = Pose.from_euler([0, 0, 2], 0.3, -0.2, 0.5)

    def tens(z):
        return solve_normalized(team, pose.position, pose.rotation, *z).tensions

    # an off-centre C makes one cable heavy; a bound between the smallest achievable largest
    # tension and the least-squares optimum's largest tension binds
    off = team_from_dict(
        {
            "payload": {
                "mass": 0.25,
                "attachments": team.payload.attachments.tolist(),
                "com": [0.55, 0.35, 0.0],
            }
        }
    )

    def tens_off(z):
        return solve_normalized(off, pose.position, pose.rotation, *z).tensions

    lo = allocate(
        off, pose, lambda_min=1e-3, max_angle=1.45, objective="max_tension"
    ).tensions.max()
    hi = allocate(off, pose, lambda_min=1e-3, max_angle=1.45).tensions.max()
    assert hi > lo * 1.001
    lmax = 0.5 * (lo + hi)
    for t, f in ((team, tens), (off, tens_off)):
        a = allocate(t, pose, lambda_min=1e-3, lambda_max=lmax, max_angle=1.45)
        res = minimize(
            lambda z, f=f: np.sum(f(z) ** 2),
            x0=[0.1, 0.1, 0.1],
            method="SLSQP",
            constraints=[{"type": "ineq", "fun": lambda z, f=f: lmax - f(z)}],
            options={"ftol": 1e-14, "maxiter": 500},
        )
        assert res.success
        assert np.sum(a.tensions**2) == pytest.approx(res.fun, rel=1e-6)
    assert allocate(
        off, pose, lambda_min=1e-3, lambda_max=lmax, max_angle=1.45
    ).tensions.max() == pytest.approx(lmax, rel=1e-6)


def test_infeasible_requests_name_the_binding_bound(square):
    level = Pose.from_euler([0, 0, 1.5], 0, 0, 0)
    off = team_from_dict(
        {
            "payload": {
                "mass": 0.4,
                "attachments": square.payload.attachments.tolist(),
                "com": [0.3, 0.3, 0.0],
            }
        }
    )
    with pytest.raises(
        InfeasibleError, match=r"lambda_max = 2 N cannot be met: .*cable 2 needs at least 2\.39"
    ):
        allocate(off, level, lambda_max=2.0)
    with pytest.raises(InfeasibleError, match=r"lambda_min = 0\.5 N cannot be met"):
        allocate(off, level, lambda_min=0.5)
    with pytest.raises(AerotowError, match="cannot carry the weight"):
        allocate(square, level, lambda_max=0.9)
    # A mast payload (C 0.8 m above the attachments, points not coplanar) tilted: cables must lean.
    mast = team_from_dict(
        {
            "payload": {
                "mass": 0.4,
                "attachments": [[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0.05], [-0.5, 0.5, 0]],
                "com": [0, 0, 0.8],
                "inertia": np.diag([0.03, 0.03, 0.06]).tolist(),
            }
        }
    )
    tilted = Pose.from_euler([0, 0, 1.5], 0.6, 0, 0)
    a = allocate(mast, tilted)
    assert np.degrees(np.arccos(a.forces[:, 2] / a.tensions)).max() > 10
    with pytest.raises(InfeasibleError, match=r"max_angle = 0\.2 rad cannot be met"):
        allocate(mast, tilted, max_angle=0.2)
    # The same on a flat plate would need a cable pulling from below the plate.
    flat_mast = team_from_dict(
        {
            "payload": {
                "mass": 0.4,
                "attachments": square.payload.attachments.tolist(),
                "com": [0, 0, 0.8],
                "inertia": np.diag([0.03, 0.03, 0.06]).tolist(),
            }
        }
    )
    with pytest.raises(InfeasibleError, match="below the attachment plane"):
        allocate(flat_mast, tilted)


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"lambda_min": -1.0}, "lambda_min"),
        ({"lambda_max": np.nan}, "lambda_max"),
        ({"max_angle": 2.0}, "max_angle"),
        ({"objective": "fastest"}, "objective"),
    ],
)
def test_bad_allocation_arguments(team, kw, field):
    with pytest.raises(AerotowError, match=field):
        allocate(team, Pose.from_euler([0, 0, 1], 0, 0, 0), **kw)
