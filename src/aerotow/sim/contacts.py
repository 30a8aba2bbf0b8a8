"""Contact materials and geometry of a team's model (written by ``aerotow.sim.mjcf``).

Contact, as explicit contact pairs (no broad phase): robot frames and payload feet with the ground,
robots with each other (rotor disks: cylinders of the vehicle radius, 3 cm thick) and robots with
the payload (a frame's rods: capsules of 2 cm diameter along the outline's edges; a plate: a 1 cm
slab over the outline). Friction and restitution per kind of pair are in ``CONTACTS``: MuJoCo's
soft contact is a spring-damper (solref timeconst, dampratio) whose damping ratio zeta gives the
coefficient of restitution e = exp(-pi zeta / sqrt(1 - zeta^2)); a test drops bodies and measures
e and the sliding friction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ContactMaterial:
    """What a kind of contact pair is made of.

    friction: sliding coefficient; restitution: coefficient of restitution e (normal impact);
    timeconst: s, of MuJoCo's contact spring (>= 2 timesteps)."""

    friction: float
    restitution: float
    timeconst: float = 0.005

    @property
    def dampratio(self) -> float:
        """zeta with exp(-pi zeta / sqrt(1 - zeta^2)) = e."""
        lg = np.log(max(self.restitution, 1e-9))
        return float(-lg / np.sqrt(np.pi**2 + lg * lg))


#: Friction and restitution per kind of contact pair. Floor: a hard floor (concrete, wood) under
#: plastic landing gear or an aluminium/carbon payload: sliding friction 0.5, little bounce
#: (e = 0.2). Robot on payload: plastic on aluminium/carbon, 0.4, e = 0.3. Robot on robot: rotor
#: guards and frames, 0.3, e = 0.3. These are typical handbook ranges (dry plastic-metal 0.3-0.5;
#: restitution of light frames on hard surfaces at 1-4 m/s 0.1-0.4), not measurements of the
#: paper's hardware.
CONTACTS = {
    "floor": ContactMaterial(0.5, 0.2),
    "robot_payload": ContactMaterial(0.4, 0.3),
    "robot_robot": ContactMaterial(0.3, 0.3),
}
#: Payload contact geometry: frame rod diameter and plate thickness, m.
ROD_RADIUS, SLAB_HALF_THICKNESS = 0.01, 0.005
#: Robot contact geometry for robots and payload: the rotor disk, a cylinder of the vehicle's
#: radius and this half-thickness, m.
ROTOR_DISK_HALF_THICKNESS = 0.015


def pair_line(g1: str, g2: str, kind: str) -> str:
    """The MJCF line of the contact pair of geoms ``g1`` and ``g2`` of a kind in ``CONTACTS``."""
    c = CONTACTS[kind]
    return (
        f'    <pair geom1="{g1}" geom2="{g2}" condim="3" friction="{c.friction:g} {c.friction:g} '
        f'0.005 0.0001 0.0001" solref="{c.timeconst:g} {c.dampratio:.6g}"/>'
    )
