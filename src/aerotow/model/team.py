"""Robots, cables and the team that carries one payload."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aerotow.errors import fail, require_finite
from aerotow.model.drag import Drag, payload_drag
from aerotow.model.payload import Payload, paper_payload

#: Standard gravity used unless a team says otherwise, m/s^2 (along -z of the world).
GRAVITY = 9.81
"""Standard gravity used unless a team says otherwise, m/s^2 (acting along -z of the world)."""

#: Axial stiffness EA of a cable, N (stiffness EA / l per cable): a light line of the kind used to
#: hang a 0.25 kg payload, 0.3 mm nylon monofilament (E about 2.5 GPa over 0.07 mm^2: 180 N; it
#: stretches 0.5% under the paper's 0.9 N hold tension). A 1 mm braided polyester line is about
#: ten times stiffer (2 kN), Dyneema of that size about a hundred times (20-30 kN).
CABLE_AXIAL_STIFFNESS = 200.0
#: Damping ratio of a cable's axial vibration (the robot-payload spring): polymer lines have loss
#: factors of about 0.1-0.3 at these frequencies (5-15 Hz), i.e. damping ratios of 0.05-0.15.
CABLE_DAMPING_RATIO = 0.1


@dataclass(frozen=True)
class Robot:
    """A point-model robot: its mass and the sphere that bounds it.

    The statics and the planner treat a robot as a point at the cable's end with a keep-out
    sphere of radius R (collision limits between robots); the simulator gives it the mass.

    Attributes:
        mass: robot mass, kg (> 0).
        radius: radius R of the bounding sphere, m (>= 0).

    Raises:
        AerotowError: ``robot.mass`` <= 0, ``robot.radius`` < 0, or either not finite.
    """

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

    The object every layer above ``model`` takes: validated once on construction (a scalar cable
    length is broadcast to every cable, one robot to every attachment point).

    Attributes:
        payload: the payload; its n attachment points fix the team's size.
        cable_lengths: (n,) cable lengths l_i, m (> 0); cable i joins robot i to attachment
            point P_i.
        robots: (n,) one ``Robot`` per cable (a single robot is repeated n times).
        gravity: gravitational acceleration g along -z of the world, m/s^2 (> 0).
        cable_stiffness: axial stiffness EA of every cable, N (each cable is a spring of
            EA / l_i N/m while taut, and exerts no force while slack).
        cable_damping_ratio: damping ratio of that spring with the masses it joins, in (0, 2].
        payload_drag: the payload's drag (default: from its shape, ``aerotow.model.drag``).

    Raises:
        AerotowError: a cable length is not positive or there is not one per attachment point
            (``cables.length``), the number of robots is neither 1 nor n (``robots``), or
            ``gravity``, ``cables.axial_stiffness`` or ``cables.damping_ratio`` is out of range.
    """

    payload: Payload
    cable_lengths: np.ndarray
    robots: tuple[Robot, ...]
    gravity: float = GRAVITY
    cable_stiffness: float = CABLE_AXIAL_STIFFNESS
    cable_damping_ratio: float = CABLE_DAMPING_RATIO
    payload_drag: Drag | None = None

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
        ea = float(require_finite("cables.axial_stiffness", self.cable_stiffness))
        if ea <= 0:
            fail("cables.axial_stiffness", ea, "must be positive (N, EA)")
        zeta = float(require_finite("cables.damping_ratio", self.cable_damping_ratio))
        if not 0 < zeta <= 2:
            fail("cables.damping_ratio", zeta, "must be in (0, 2]")
        object.__setattr__(self, "cable_stiffness", ea)
        object.__setattr__(self, "cable_damping_ratio", zeta)
        if self.payload_drag is None:
            object.__setattr__(self, "payload_drag", payload_drag(self.payload))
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


def paper_team(inertia_model: str = "plate") -> Team:
    """The paper's system: triangular 0.25 kg payload, 1 m cables, Hummingbird-like robots.

    Three robots of 0.5 kg with bounding spheres of R = 0.3 m, the payload of
    ``paper_payload``, g = 9.81 m/s^2 and the default cable stiffness and damping.

    Args:
        inertia_model: "plate" (default) or "frame" (the paper's rigid frame; see
            ``paper_payload``).

    Returns:
        The team.

    Raises:
        AerotowError: ``inertia_model`` is neither "plate" nor "frame".
    """
    payload = paper_payload(inertia_model)
    return Team(payload, np.ones(payload.n), (Robot(mass=0.5, radius=0.3),))
