"""Validity of planning states and edges in Q_M (the paper's Sect. VI, (a)-(d)), plus the room.

A state is s = (x, y, z, roll, pitch, yaw, x_hat1, y_hat1, y_hat2): the payload pose and the free
normalized coordinates of the three-robot closed form (``aerotow.statics.normalized``). It is
valid when, for the robots the closed form places:

- the attachment plane faces up and every tension is in (lambda_min, lambda_max] (c);
- the robots are more than d_min apart (d); they are above the attachment plane by construction
  (q_hat_i has unit height), which is (a);
- the all-taut rest is stable: the reduced Hessian of ``aerotow.statics.hessian`` on the tangent
  space of the taut cables is positive definite (b);
- every robot's sphere (radius + clearance), every attachment point (clearance) is inside the room
  (the floor is its lower face), and no robot sphere, cable segment or payload plate comes within
  the clearance of an obstacle box. Cables and the plate are tested against the box grown by the
  clearance along each axis (exact separating-axis tests), which is conservative: it demands at
  least the clearance and at most sqrt(3) times it near a box's corners.

``Checker.codes`` runs the compiled kernel on a batch; ``Checker.edge`` checks a straight edge
at 1 cm, 0.01 rad and 0.01 / l normalized units (a robot moves at most l per normalized unit) in
one call. ``reference_codes`` is a plain numpy route through the statics modules, used by tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aerotow._aot import Lazy
from aerotow.model.team import Team
from aerotow.plan import codes as vc
from aerotow.plan.mission import Mission, Scene
from aerotow.statics.normalized import paper_frame

# the kernels on first use (the forces checker, which the planner uses, imports this module)
vk = Lazy("aerotow.plan._validity_kernel", ahead=False)

REASONS = {
    vc.Q3_FLIPPED: "the attachment plane faces down (the payload would be flipped)",
    vc.Q3_SLACK: "a cable tension is not above lambda_min (the line of gravity misses the attachment "
    "triangle or a cable would go slack)",
    vc.Q3_OVERLOAD: "a cable tension exceeds lambda_max",
    vc.Q3_SEPARATION: "two robots are closer than the minimum separation",
    vc.Q3_UNSTABLE: "the all-taut rest is not stable (reduced Hessian not positive definite)",
    vc.Q3_ROOM: "a robot, cable or the payload leaves the room (walls, floor or ceiling, with clearance)",
    vc.Q3_OBST_ROBOT: "a robot comes within the clearance of an obstacle",
    vc.Q3_OBST_CABLE: "a cable comes within the clearance of an obstacle",
    vc.Q3_OBST_PLATE: "the payload plate comes within the clearance of an obstacle",
}
NAMES = {
    vc.Q3_OK: "valid",
    vc.Q3_FLIPPED: "flipped",
    vc.Q3_SLACK: "tension_min",
    vc.Q3_OVERLOAD: "tension_max",
    vc.Q3_SEPARATION: "separation",
    vc.Q3_UNSTABLE: "stability",
    vc.Q3_ROOM: "room",
    vc.Q3_OBST_ROBOT: "obstacle_robot",
    vc.Q3_OBST_CABLE: "obstacle_cable",
    vc.Q3_OBST_PLATE: "obstacle_plate",
}

POSITION_RESOLUTION_M = 0.01
ANGLE_RESOLUTION_RAD = 0.01


def edge_steps(s1: np.ndarray, s2: np.ndarray, resolution: np.ndarray) -> int:
    """Number of check intervals along the straight edge s1 -> s2 so that no state coordinate
    moves more than its resolution between two checked states (every checker's edge rule)."""
    return max(1, math.ceil(float(np.max(np.abs(np.subtract(s2, s1)) / resolution))))


def smallest_clearance(c: dict) -> np.ndarray:
    """(N,) the smallest of a clearances mapping (robots, cables, plate: (N, m, k); room: (N,)),
    m: the nearest approach of anything to an obstacle or the room's walls."""
    parts = [c["room"]]
    for key in ("robots", "cables", "plate"):
        if c[key].shape[-1]:
            parts.append(c[key].min(axis=(1, 2)))
    return np.min(np.stack(parts), axis=0)


@dataclass(frozen=True)
class Checker:
    """Packed constants of the kernel for one team and mission (immutable)."""

    team: Team
    scene: Scene
    lambda_min: float
    lambda_max: float
    d_min: float
    radius: float
    clearance: float
    consts: tuple
    resolution: np.ndarray  # (9,) state units per check step

    @classmethod
    def of(cls, team: Team, mission: Mission) -> Checker:
        lim = mission.limits
        return cls.build(
            team,
            Scene.of(mission),
            lim.lambda_min_n,
            lim.lambda_max_frac * team.weight,
            lim.min_separation_m,
            lim.clearance_m,
        )

    @classmethod
    def build(
        cls,
        team: Team,
        scene: Scene,
        lambda_min: float,
        lambda_max: float,
        d_min: float,
        clearance: float,
    ) -> Checker:
        fr = paper_frame(team.payload)
        (a1, b1), (a2, _), (a3, b3) = fr.attachments[:, :2]
        M3 = np.array([[1.0, 1.0, 1.0], [a1, a2, a3], [b1, 0.0, b3]])
        att = team.payload.attachments - team.payload.com
        Ls = max(float(np.linalg.norm(att, axis=1).max()), 1e-3)
        radius = float(team.radii.max())
        lim = np.array(
            [team.weight, lambda_min, lambda_max, d_min, radius, clearance, 1e-9 * team.weight * Ls]
        )
        consts = (
            np.ascontiguousarray(fr.rotation),
            np.ascontiguousarray(fr.attachments),
            np.ascontiguousarray(fr.com),
            np.linalg.inv(M3),
            np.ascontiguousarray(team.cable_lengths, dtype=float),
            np.ascontiguousarray(att),
            lim,
            np.ascontiguousarray(scene.room),
            np.ascontiguousarray(scene.boxes).reshape(-1, 2, 3),
        )
        lmax = float(team.cable_lengths.max())
        res = np.array([POSITION_RESOLUTION_M] * 3 + [ANGLE_RESOLUTION_RAD] * 3 + [0.01 / lmax] * 3)
        return cls(team, scene, lambda_min, lambda_max, d_min, radius, clearance, consts, res)

    def codes(self, states: np.ndarray) -> np.ndarray:
        """states: (N, 9). Returns (N,) int codes (0 valid; see ``REASONS``). Batches of more
        than 2^18 states run on numba's threads (a separate kernel, compiled on first use:
        about 40 s, so smaller batches do not pay for it)."""
        S = np.ascontiguousarray(np.asarray(states, dtype=float).reshape(-1, 9))
        if len(S) > 1 << 18:
            return vk.states_codes_parallel(S, *self.consts)
        return vk.states_codes(S, *self.consts)

    def valid(self, states: np.ndarray) -> np.ndarray:
        return self.codes(states) == vc.Q3_OK

    def steps(self, s1: np.ndarray, s2: np.ndarray) -> int:
        """Number of check intervals along s1 -> s2 at the resolution."""
        return edge_steps(s1, s2, self.resolution)

    def edge(self, s1: np.ndarray, s2: np.ndarray, refine: int = 1) -> tuple[int, int]:
        """(code, index of the first invalid state or -1) along the straight edge s1 -> s2,
        checked at the resolution divided by ``refine``."""
        a = np.ascontiguousarray(s1, dtype=float)
        b = np.ascontiguousarray(s2, dtype=float)
        return vk.edge_code(a, b, self.steps(a, b) * int(refine), *self.consts)


def reason(code: int) -> str:
    return REASONS.get(int(code), "valid")


def load_kernels(checker: Checker) -> None:
    """Compile or load the kernels (numba cache) before anything is timed."""
    s = np.zeros((1, 9))
    s[0, 2] = 1.5
    checker.codes(s)
    checker.edge(s[0], s[0])
