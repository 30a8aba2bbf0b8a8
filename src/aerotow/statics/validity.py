"""Checks of a configuration against the tension bounds and collision limits (Sect. VI, (c)-(d))."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aerotow.errors import fail, require_finite
from aerotow.model.scene import PAPER_ROOM_MAX, PAPER_ROOM_MIN


@dataclass(frozen=True)
class RoomBounds:
    """Axis-aligned room the robots (spheres of their radius) must stay inside. lo, hi: (3,) m."""

    lo: np.ndarray
    hi: np.ndarray

    def __post_init__(self) -> None:
        lo = require_finite("box.lo", self.lo)
        hi = require_finite("box.hi", self.hi)
        if lo.shape != (3,) or hi.shape != (3,) or np.any(hi <= lo):
            fail(
                "box", np.concatenate([lo.ravel(), hi.ravel()]), "needs lo < hi on each of x, y, z"
            )
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)

    @classmethod
    def paper_room(cls) -> RoomBounds:
        """The paper's 6.7 m x 4.4 m x 2.75 m flight volume (``model.scene.PAPER_ROOM_MIN/MAX``)."""
        return cls(np.array(PAPER_ROOM_MIN), np.array(PAPER_ROOM_MAX))


def pairwise_distances(points: np.ndarray) -> np.ndarray:
    """points: (..., n, 3) m. Returns (..., n, n) distances, m."""
    p = np.asarray(points, dtype=float)
    return np.linalg.norm(p[..., :, None, :] - p[..., None, :, :], axis=-1)


def min_separation(points: np.ndarray) -> np.ndarray:
    """Smallest distance between two of the points. points: (..., n, 3) m. Returns (...) m."""
    d = pairwise_distances(points)
    n = d.shape[-1]
    iu = np.triu_indices(n, 1)
    return d[..., iu[0], iu[1]].min(axis=-1)


def violations(
    robots: np.ndarray,
    tensions: np.ndarray,
    *,
    lambda_min: float = 0.0,
    lambda_max: float | None = None,
    d_min: float | None = None,
    radii: np.ndarray | None = None,
    box: RoomBounds | None = None,
) -> list[str]:
    """Human-readable list of what a single configuration breaks; empty when it is valid.

    robots: (n, 3) world, m. tensions: (n,) N. A tension must be > lambda_min and <= lambda_max;
    every pair of robots must be more than d_min apart; each robot's sphere (radii, m) inside box.
    """
    out: list[str] = []
    for i, lam in enumerate(np.asarray(tensions, dtype=float)):
        if not lam > lambda_min:
            out.append(f"tension {i} = {lam:.6g} N is not above lambda_min = {lambda_min:.6g} N")
        if lambda_max is not None and lam > lambda_max:
            out.append(f"tension {i} = {lam:.6g} N exceeds lambda_max = {lambda_max:.6g} N")
    q = np.asarray(robots, dtype=float)
    if d_min is not None:
        d = pairwise_distances(q)
        for i in range(len(q)):
            for j in range(i + 1, len(q)):
                if not d[i, j] > d_min:
                    out.append(
                        f"robots {i} and {j} are {d[i, j]:.6g} m apart, not more than "
                        f"d_min = {d_min:.6g} m"
                    )
    if box is not None:
        r = np.zeros(len(q)) if radii is None else np.asarray(radii, dtype=float)
        for i in range(len(q)):
            if np.any(q[i] - r[i] < box.lo) or np.any(q[i] + r[i] > box.hi):
                out.append(
                    f"robot {i} at {np.round(q[i], 4).tolist()} m (radius {r[i]:.3g} m) "
                    "leaves the box"
                )
    return out
