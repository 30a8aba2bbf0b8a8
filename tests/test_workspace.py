"""Workspace maps: the compiled kernel against the plain numpy reference, and both against the
inverse solution checked point by point."""

import json

import numpy as np
import pytest

from aerotow.errors import AerotowError
from aerotow.model import Pose
from aerotow.statics import (
    Limits,
    RoomBounds,
    classify_grid,
    classify_points,
    solve_normalized,
    violations,
    workspace_map,
)
from aerotow.statics.workspace import _prepare

FIG9 = np.array([(-0.2724, -0.3054, -0.3054), (0.0, 0.0, -0.9), (0.6, 0.45, -0.9)])


def margins(team, pose, pts, limits):
    """Smallest distance of each point's tests from their thresholds (relative), for tie handling."""
    prep = _prepare(team, pose, limits)
    sol = solve_normalized(
        team, pose.position, pose.rotation, pts[..., 0], pts[..., 1], pts[..., 2]
    )
    s = np.sum(sol.normalized**2, axis=-1)
    m = np.minimum(
        np.abs(s - prep.smax) / prep.smax, np.abs(s - prep.smin) / np.maximum(prep.smin, 1)
    )
    q = sol.robots_B
    d2 = np.sum((q[..., :, None, :] - q[..., None, :, :]) ** 2, axis=-1)
    dm = np.abs(d2 - limits.d_min**2)[..., [0, 0, 1], [1, 2, 2]] / max(limits.d_min**2, 1e-300)
    return np.minimum(m.min(axis=-1), dm.min(axis=-1))


@pytest.mark.parametrize("case", range(6))
def test_kernel_equals_reference(team, offset_triangle, case):
    rng = np.random.default_rng(100 + case)
    t = team if case % 2 == 0 else offset_triangle
    pose = Pose.from_euler(
        rng.uniform(-1, 1, 3) + [0, 0, 1.5], *rng.uniform(-0.5, 0.5, 2), rng.uniform(-np.pi, np.pi)
    )
    box = RoomBounds(np.array([-2.0, -1.5, 0.0]), np.array([2.5, 2.0, 2.8])) if case >= 3 else None
    limits = Limits(
        lambda_max=rng.uniform(0.4, 0.7) * t.weight,
        d_min=rng.uniform(0.5, 1.2),
        lambda_min=0.3 * t.weight / 3 if case == 5 else 0.0,
        box=box,
    )
    axes = tuple(np.sort(rng.uniform(-1.6, 1.6, n)) for n in (37, 41, 43))  # uneven, non-uniform
    mask = classify_grid(t, pose, axes, limits)
    g = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    ref = classify_points(t, pose, g, limits, chunk=5000)
    assert 0.002 < ref.mean() < 0.9, "test case should have both valid and invalid points"
    diff = mask != ref
    if diff.any():  # only ties at a threshold may differ by rounding
        assert np.all(margins(t, pose, g[diff], limits) < 1e-12)


def test_reference_equals_pointwise_inverse_and_violations(team):
    """Each point checked through the full inverse solution in world coordinates."""
    rng = np.random.default_rng(5)
    pose = Pose.from_euler([0.3, -0.2, 1.4], 0.2, -0.15, 0.7)
    box = RoomBounds.paper_room()
    limits = Limits(lambda_max=0.55 * team.weight, d_min=0.9, box=box)
    pts = rng.uniform(-1.5, 1.5, (3000, 3))
    ok = classify_points(team, pose, pts, limits)
    sol = solve_normalized(team, pose.position, pose.rotation, pts[:, 0], pts[:, 1], pts[:, 2])
    for k in range(len(pts)):
        v = violations(
            sol.robots[k],
            sol.tensions[k],
            lambda_max=limits.lambda_max,
            d_min=0.9,
            radii=team.radii,
            box=box,
        )
        assert ok[k] == (not v), (pts[k], v)
    assert 0.01 < ok.mean() < 0.5


def test_paper_fig9_points_are_inside_qm(team, level):
    limits = Limits.fig9(team)
    assert classify_points(team, level, FIG9, limits).all()
    # and the fast map agrees on a grid containing them
    axes = tuple(
        np.unique(np.concatenate([np.linspace(-1.5, 1.5, 31), FIG9[:, d]])) for d in range(3)
    )
    mask = classify_grid(team, level, axes, limits)
    for p in FIG9:
        idx = tuple(int(np.searchsorted(axes[d], p[d])) for d in range(3))
        assert mask[idx]


def test_tighter_limits_shrink_the_valid_set(team, level):
    wide = workspace_map(team, level, Limits(0.6 * team.weight, 0.8), grid=61)
    fig9 = workspace_map(team, level, Limits.fig9(team), grid=61)
    assert np.all(fig9.mask <= wide.mask)
    assert fig9.valid_fraction < wide.valid_fraction
    room = workspace_map(
        team,
        Pose.from_euler([3.0, 0, 0.6], 0, 0, 0),
        Limits(0.5 * team.weight, 1.0, box=RoomBounds.paper_room()),
        grid=61,
    )
    free = workspace_map(team, Pose.from_euler([3.0, 0, 0.6], 0, 0, 0), Limits.fig9(team), grid=61)
    assert np.all(room.mask <= free.mask) and room.valid_points < free.valid_points


def test_volume_converges_with_the_grid(team, level):
    fr = [workspace_map(team, level, Limits.fig9(team), grid=g).valid_volume for g in (101, 201)]
    assert fr[0] == pytest.approx(fr[1], rel=0.03)


def test_large_grid_fits(team, level):
    """A 401^3 grid (64 million points) runs in bounded memory: only the boolean mask is stored."""
    m = workspace_map(team, level, Limits.fig9(team), grid=401)
    assert m.mask.shape == (401, 401, 401) and m.mask.dtype == bool
    small = workspace_map(team, level, Limits.fig9(team), grid=101)
    assert m.valid_fraction == pytest.approx(small.valid_fraction, rel=0.05)


def test_save_is_atomic_and_loadable(team, level, tmp_path):
    m = workspace_map(team, level, Limits.fig9(team), grid=21)
    path = m.save(tmp_path / "map.npz")
    assert [p.name for p in tmp_path.iterdir()] == ["map.npz"]
    with np.load(path) as z:
        np.testing.assert_array_equal(z["mask"], m.mask)
        info = json.loads(str(z["info"]))
    assert info["valid_fraction"] == pytest.approx(m.valid_fraction)


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"lambda_max": -1, "d_min": 1}, "lambda_max"),
        ({"lambda_max": 1, "d_min": -1}, "min_separation"),
        ({"lambda_max": 1, "d_min": 1, "lambda_min": 2}, "lambda_min"),
    ],
)
def test_bad_limits(kw, field):
    with pytest.raises(AerotowError, match=field):
        Limits(**kw)


def test_bad_grid(team, level):
    with pytest.raises(AerotowError, match="grid"):
        workspace_map(team, level, Limits.fig9(team), grid=1)
    with pytest.raises(AerotowError, match="range"):
        workspace_map(team, level, Limits.fig9(team), lo=1, hi=-1)
    with pytest.raises(AerotowError, match="strictly increasing"):
        classify_grid(
            team, level, (np.array([0.0, 0.0]), np.zeros(1), np.zeros(1)), Limits.fig9(team)
        )
