"""Robots, cables and the team that carries one payload."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aerotow.errors import fail, require_finite
from aerotow.model.payload import Payload, paper_payload

#: Standard gravity used unless a team says otherwise, m/s^2 (along -z of the world).
GRAVITY = 9.81


@dataclass(frozen=True)
class Robot:
    """A point-model robot: mass (kg) and the radius R of the sphere that bounds it (m)."""

    mass: float = 0.5
    radius: float = 0.3

    def __post_init__(self) -> None:
        m = float(require_finite("robot.mass", self.mass))
        r = float(require_finite("robot.radius", self.radius))
        if m <= 0:
            fail("robot.mass", m, "must be positive (kg)")
        if r < 0:
            fail("robot.radius", r, "must be non-negative (m)")
        object.__setattr__(self, "mass", m)
        object.__setattr__(self, "radius", r)


@dataclass(frozen=True)
class Team:
    """A payload, one cable per attachment point, and one robot per cable.

    cable_lengths: (n,) m, cable i joins robot i to attachment point P_i. gravity: m/s^2.
    """

    payload: Payload
    cable_lengths: np.ndarray
    robots: tuple[Robot, ...]
    gravity: float = GRAVITY

    def __post_init__(self) -> None:
        n = self.payload.n
        lengths = require_finite("cables.length", self.cable_lengths)
        lengths = np.broadcast_to(lengths, (n,)).copy() if lengths.ndim == 0 else lengths
        if lengths.shape != (n,):
            fail("cables.length", lengths, f"needs one length per attachment point ({n})")
        if np.any(lengths <= 0):
            fail("cables.length", lengths, "every cable length must be positive (m)")
        lengths.setflags(write=False)
        robots = tuple(self.robots)
        if len(robots) == 1 and n > 1:
            robots = robots * n
        if len(robots) != n:
            fail("robots", len(robots), f"needs one robot per attachment point ({n})")
        g = float(require_finite("gravity", self.gravity))
        if g <= 0:
            fail("gravity", g, "must be positive (m/s^2, acting along -z)")
        object.__setattr__(self, "cable_lengths", lengths)
        object.__setattr__(self, "robots", robots)
        object.__setattr__(self, "gravity", g)

    @property
    def n(self) -> int:
        """Number of robots (= cables = attachment points)."""
        return self.payload.n

    @property
    def weight(self) -> float:
        """Payload weight m g, N."""
        return self.payload.mass * self.gravity

    @property
    def radii(self) -> np.ndarray:
        """(n,) robot radii, m."""
        return np.array([r.radius for r in self.robots])


def paper_team() -> Team:
    """The paper's system: triangular 0.25 kg payload, 1 m cables, Hummingbird-like robots (R = 0.3 m)."""
    payload = paper_payload()
    return Team(payload, np.ones(payload.n), (Robot(mass=0.5, radius=0.3),))
