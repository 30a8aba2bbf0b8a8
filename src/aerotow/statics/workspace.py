"""Workspace maps: which normalized coordinates (x_hat1, y_hat1, y_hat2) give a valid configuration.

A point is valid (the set Q_M of Sect. VI, for one payload pose) when

* every tension lambda_i = mu_i |q_hat_i| lies in (lambda_min, lambda_max] (lambda_min = 0 by
  default; positivity itself is decided by the pose, see ``aerotow.statics.normalized``);
* every pair of robots is more than d_min apart;
* optionally, each robot's bounding sphere lies inside a box (the flight room).

``classify_points`` is the plain reference: vectorised numpy over any set of points, one expression
per step, processed in chunks. ``classify_grid`` is a compiled kernel for a tensor grid that gives
the same answers; tests compare the two.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aerotow.errors import check_memory, check_number, fail, human_bytes, require_finite
from aerotow.io import atomic_write
from aerotow.limits import MAX_LAMBDA, MAX_NORMALIZED, MAX_SEPARATION
from aerotow.model.pose import Pose
from aerotow.model.team import Team
from aerotow.statics.normalized import AffineNormalized, affine_normalized, paper_frame
from aerotow.statics.validity import RoomBounds

#: Points per chunk of the reference classifier (about 60 MB of temporaries each).
CHUNK = 1 << 19
#: Largest grid per axis: grid^3 points stay well inside a signed 32-bit index.
MAX_GRID = 1290
#: Bytes per grid point: the mask (kernel); mask, meshgrid and stacked points (numpy).
BYTES_PER_POINT = {"kernel": 1, "numpy": 1 + 3 * 8 + 3 * 8}


@dataclass(frozen=True)
class Limits:
    """Validity limits. lambda_max, lambda_min: N. d_min: m. box: optional room."""

    lambda_max: float
    d_min: float
    lambda_min: float = 0.0
    box: RoomBounds | None = None

    def __post_init__(self) -> None:
        lmax = check_number("lambda_max", self.lambda_max, 0.0, MAX_LAMBDA, lo_open=True, unit="N")
        lmin = float(require_finite("lambda_min", self.lambda_min))
        d = check_number("min_separation", self.d_min, 0.0, MAX_SEPARATION, unit="m")
        if lmin < 0 or lmin >= lmax:
            fail("lambda_min", lmin, f"must be in [0, lambda_max = {lmax:.6g} N)")
        object.__setattr__(self, "lambda_max", lmax)
        object.__setattr__(self, "lambda_min", lmin)
        object.__setattr__(self, "d_min", d)

    @classmethod
    def fig9(cls, team: Team) -> Limits:
        """The limits of the paper's Fig. 9(a): lambda_i < m g / 2 and |q_i - q_j| > 1 m."""
        return cls(lambda_max=0.5 * team.weight, d_min=1.0)


@dataclass(frozen=True)
class _Prepared:
    aff: AffineNormalized
    P: np.ndarray
    L: np.ndarray
    smin: np.ndarray
    smax: np.ndarray
    box_lo: np.ndarray
    box_hi: np.ndarray


def _prepare(team: Team, pose: Pose, limits: Limits) -> _Prepared:
    aff = affine_normalized(team, pose.position, pose.rotation)
    frame = paper_frame(team.payload)
    mu = aff.mu
    smin = (limits.lambda_min / mu) ** 2
    smax = (limits.lambda_max / mu) ** 2
    r = team.radii[:, None]
    if limits.box is not None:
        lo, hi = limits.box.lo[None, :] + r, limits.box.hi[None, :] - r
    else:
        lo, hi = np.full((3, 3), -np.inf), np.full((3, 3), np.inf)
    return _Prepared(aff, frame.attachments, team.cable_lengths, smin, smax, lo, hi)


def classify_points(
    team: Team, pose: Pose, points: np.ndarray, limits: Limits, chunk: int = CHUNK
) -> np.ndarray:
    """Validity of arbitrary normalized coordinates (plain numpy reference).

    points: (..., 3) rows (x_hat1, y_hat1, y_hat2). Returns (...) bool.
    """
    pts = require_finite("points", points)
    if pts.shape[-1:] != (3,):
        fail("points", pts.shape, "must have shape (..., 3): x_hat1, y_hat1, y_hat2")
    prep = _prepare(team, pose, limits)
    flat = pts.reshape(-1, 3)
    out = np.empty(flat.shape[0], dtype=bool)
    for start in range(0, flat.shape[0], chunk):
        out[start : start + chunk] = _classify_chunk(prep, flat[start : start + chunk], limits)
    return out.reshape(pts.shape[:-1])


def _classify_chunk(prep: _Prepared, pts: np.ndarray, limits: Limits) -> np.ndarray:
    A, b, P, L = prep.aff.A, prep.aff.b, prep.P, prep.L
    x1, y1, y2 = pts[:, 0], pts[:, 1], pts[:, 2]
    x2 = A[0, 0] * x1 + A[0, 1] * y1 + A[0, 2] * y2 + b[0]
    x3 = A[1, 1] * y1 + A[1, 2] * y2 + b[1]
    y3 = A[2, 1] * y1 + A[2, 2] * y2 + b[2]
    s1 = x1 * x1 + y1 * y1 + 1.0
    s2 = x2 * x2 + y2 * y2 + 1.0
    s3 = x3 * x3 + y3 * y3 + 1.0
    ok = (s1 > prep.smin[0]) & (s1 <= prep.smax[0])
    ok &= (s2 > prep.smin[1]) & (s2 <= prep.smax[1])
    ok &= (s3 > prep.smin[2]) & (s3 <= prep.smax[2])
    inv1 = L[0] / np.sqrt(s1)
    inv2 = L[1] / np.sqrt(s2)
    inv3 = L[2] / np.sqrt(s3)
    q = np.empty((3, 3) + x1.shape)
    q[0] = (P[0, 0] + x1 * inv1, P[0, 1] + y1 * inv1, inv1)
    q[1] = (P[1, 0] + x2 * inv2, P[1, 1] + y2 * inv2, inv2)
    q[2] = (P[2, 0] + x3 * inv3, P[2, 1] + y3 * inv3, inv3)
    d2 = limits.d_min * limits.d_min
    for i, j in ((0, 2), (0, 1), (1, 2)):
        diff = q[i] - q[j]
        ok &= (diff[0] * diff[0] + diff[1] * diff[1] + diff[2] * diff[2]) > d2
    if limits.box is not None:
        R, P1w = prep.aff.R_WB, prep.aff.P1_world
        for i in range(3):
            w = P1w[:, None] + R @ q[i]
            ok &= np.all((w >= prep.box_lo[i][:, None]) & (w <= prep.box_hi[i][:, None]), axis=0)
    return ok


def _check_axis(name: str, axis: np.ndarray) -> np.ndarray:
    a = require_finite(name, axis)
    if a.ndim != 1 or a.size < 1 or (a.size > 1 and np.any(np.diff(a) <= 0)):
        fail(name, a, "must be a strictly increasing 1-D array")
    return np.ascontiguousarray(a)


def classify_grid(
    team: Team, pose: Pose, axes: tuple[np.ndarray, np.ndarray, np.ndarray], limits: Limits
) -> np.ndarray:
    """Validity on the tensor grid axes[0] x axes[1] x axes[2] of (x_hat1, y_hat1, y_hat2).

    Returns (N1, N2, N3) bool with mask[i, j, k] for (axes[0][i], axes[1][j], axes[2][k]).
    Compiled and parallel; equal to ``classify_points`` on the same points.
    """
    from aerotow.statics._workspace_kernel import classify_grid_kernel

    ax = [_check_axis(f"axes[{i}]", a) for i, a in enumerate(axes)]
    prep = _prepare(team, pose, limits)
    out = np.empty((ax[0].size, ax[1].size, ax[2].size), dtype=np.bool_)
    classify_grid_kernel(
        ax[0],
        ax[1],
        ax[2],
        prep.aff.A,
        prep.aff.b,
        prep.P,
        prep.L,
        prep.smin,
        prep.smax,
        limits.d_min**2,
        limits.box is not None,
        prep.aff.P1_world,
        prep.aff.R_WB,
        prep.box_lo,
        prep.box_hi,
        out,
    )
    return out


@dataclass(frozen=True)
class WorkspaceMap:
    """A classified grid. axes: three (N,) arrays; mask: (N1, N2, N3) bool; seconds: wall time."""

    pose: Pose
    limits: Limits
    axes: tuple[np.ndarray, np.ndarray, np.ndarray]
    mask: np.ndarray
    seconds: float
    meta: dict = field(default_factory=dict)

    @property
    def points(self) -> int:
        return int(self.mask.size)

    @property
    def valid_points(self) -> int:
        return int(np.count_nonzero(self.mask))

    @property
    def valid_fraction(self) -> float:
        return self.valid_points / self.points

    @property
    def valid_volume(self) -> float:
        """Volume of the valid set in normalized coordinates (dimensionless), by cell counting."""
        spans = [a[-1] - a[0] if a.size > 1 else 0.0 for a in self.axes]
        return self.valid_fraction * float(np.prod(spans))

    def to_dict(self) -> dict:
        """The map's counts, volume, speed and limits (the ``aerotow workspace --json`` object)."""
        return {
            "points": self.points,
            "valid_points": self.valid_points,
            "valid_fraction": self.valid_fraction,
            "valid_volume": self.valid_volume,
            "seconds": self.seconds,
            "points_per_second": self.points / max(self.seconds, 1e-12),
            "lambda_max": self.limits.lambda_max,
            "d_min": self.limits.d_min,
        }

    def save(self, path: str | Path) -> Path:
        """Write an .npz (mask, axes, pose, limits) atomically: temporary file, then rename."""
        path = Path(path)
        info = {
            "pose_position": self.pose.position.tolist(),
            "pose_rotation": self.pose.rotation.tolist(),
            "lambda_max": self.limits.lambda_max,
            "lambda_min": self.limits.lambda_min,
            "d_min": self.limits.d_min,
            "valid_fraction": self.valid_fraction,
            **self.meta,
        }

        def write(f):
            np.savez_compressed(
                f,
                mask=self.mask,
                x_hat1=self.axes[0],
                y_hat1=self.axes[1],
                y_hat2=self.axes[2],
                info=json.dumps(info),
            )

        return atomic_write(path, write)


def check_grid(grid: int, method: str = "kernel", field: str = "grid") -> int:
    """Refuse a grid that is not an integer in [2, MAX_GRID] or whose map would not fit in memory,
    before anything is allocated; returns the grid."""
    if isinstance(grid, bool) or int(grid) != grid or grid < 2:
        fail(field, grid, "must be an integer >= 2")
    n = int(grid)
    if n > MAX_GRID:
        fail(
            field,
            n,
            f"{n}^3 = {float(n) ** 3:.3g} points exceed the limit of {MAX_GRID} per axis "
            f"({MAX_GRID**3:.3g} points); the map would need "
            f"{human_bytes(float(n) ** 3 * BYTES_PER_POINT.get(method, 1))}",
        )
    check_memory(
        field, n, float(n) ** 3 * BYTES_PER_POINT.get(method, 1), f"a {n}^3 map ({method})"
    )
    return n


def workspace_map(
    team: Team,
    pose: Pose,
    limits: Limits,
    grid: int = 101,
    lo: float = -1.5,
    hi: float = 1.5,
    method: str = "kernel",
) -> WorkspaceMap:
    """Classify a grid^3 cube [lo, hi]^3 of normalized coordinates at ``pose``.

    method: "kernel" (compiled) or "numpy" (the plain reference, chunked).
    """
    if method not in ("kernel", "numpy"):
        fail("method", method, "must be 'kernel' or 'numpy'")
    check_grid(grid, method)
    # beyond 1e3 a cable lies within 0.06 degrees of the horizontal; the bound keeps squares finite
    lo_f = check_number("range.lo", lo, -MAX_NORMALIZED, MAX_NORMALIZED)
    hi_f = check_number("range.hi", hi, -MAX_NORMALIZED, MAX_NORMALIZED)
    if not hi_f > lo_f:
        fail("range", [lo_f, hi_f], "needs LO < HI")
    axis = np.linspace(lo_f, hi_f, int(grid))
    if method == "kernel":
        # load (or compile) the kernel outside the timed region: ``seconds`` measures the map
        classify_grid(team, pose, (axis[:1], axis[:1], axis[:1]), limits)
    t0 = time.perf_counter()
    if method == "kernel":
        mask = classify_grid(team, pose, (axis, axis, axis), limits)
    elif method == "numpy":
        g1, g2, g3 = np.meshgrid(axis, axis, axis, indexing="ij")
        mask = classify_points(team, pose, np.stack([g1, g2, g3], axis=-1), limits)
    else:
        fail("method", method, "must be 'kernel' or 'numpy'")
    return WorkspaceMap(pose, limits, (axis, axis, axis), mask, time.perf_counter() - t0)
