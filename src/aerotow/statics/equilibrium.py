"""One rest of the payload for robots held still, as a record (``Equilibrium``), and how the
direct problem makes one from a pose and the taut cables' tensions (tensions, validity,
residuals, a load shared by dependent cables); the robots' positions checked once."""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from aerotow.errors import fail, require_finite
from aerotow.model.pose import Pose
from aerotow.model.team import Team

if TYPE_CHECKING:
    from aerotow.statics.hanging import HangingFamily


@dataclass(frozen=True)
class Equilibrium:
    """One rest of the payload for robots held still (a solution of the direct problem).

    Every rest is reported, valid for cables or not, so that a count can be checked (Morse
    count, a denser search); filter on ``valid`` for the physical ones, and see ``analyze`` for
    their stability.

    Attributes:
        position: (3,) centre of mass, world frame, m.
        rotation: (3, 3) body-to-world rotation.
        attachments: (n, 3) attachment points at this pose, world frame, m.
        tensions: (n,) cable tensions, N (negative: the rod would be in compression; 0 on slack
            cables).
        taut: (n,) bool, the cables acting as rigid rods.
        valid: tensions >= 0 on taut cables (within 1e-9 m g) and slack cables no longer than
            their length.
        force_residual: |net force| / (m g), dimensionless.
        moment_residual: |net moment about C| / (m g), m.
        constraint_error: largest | |p_i - q_i| - l_i | over taut cables, m.
        family: for a single taut cable, the one-parameter family this rest is a member of
            (free yaw about the vertical: ``hanging.HangingFamily``); None otherwise.
        indeterminate: the taut cables' wrenches are dependent (parallel or concurrent cables of
            n > 3 robots), so rigid rods share the load in many ways; ``tensions`` is the
            least-squares distribution when it is non-negative, else a non-negative one (NNLS)
            when one exists (then ``valid``), else the least-squares one.
    """

    position: np.ndarray
    rotation: np.ndarray
    attachments: np.ndarray
    tensions: np.ndarray
    taut: np.ndarray
    valid: bool
    force_residual: float
    moment_residual: float
    constraint_error: float
    family: HangingFamily | None = field(default=None)
    indeterminate: bool = False

    @property
    def pose(self) -> Pose:
        """The rest's pose (centre-of-mass position and rotation) as a ``Pose``."""
        return Pose(self.position, self.rotation)


def check_robots(team: Team, robots: np.ndarray) -> np.ndarray:
    """Validate robot positions for the direct problem. robots: (n, 3) world, m."""
    q = require_finite("robots", robots)
    if q.ndim != 2 or q.shape != (team.n, 3):
        fail(
            "robots",
            q.shape if q.ndim else q,
            f"needs {team.n} positions of 3 coordinates each ({3 * team.n} numbers), one per cable",
        )
    att = team.payload.attachments
    radii = team.radii
    for i, j in itertools.combinations(range(team.n), 2):
        dist = float(np.linalg.norm(q[i] - q[j]))
        reach = (
            team.cable_lengths[i] + team.cable_lengths[j] + float(np.linalg.norm(att[i] - att[j]))
        )
        if dist > reach:
            fail(
                f"robots[{i}], robots[{j}]",
                dist,
                f"the robots are further apart than cables "
                f"{i} and {j} and the payload allow ({reach:.4g} m); both cables cannot reach it",
            )
        if dist < radii[i] + radii[j]:
            fail(
                f"robots[{i}], robots[{j}]",
                dist,
                f"the robots are closer than their radii allow "
                f"({radii[i] + radii[j]:.4g} m): they would collide",
            )
    return q


def length_scale(team: Team) -> float:
    """The payload's size (largest attachment distance from the centre of mass, >= 1 mm), m:
    what turns rotations into lengths in the Newton system and in merging poses."""
    a = team.payload.attachments - team.payload.com
    return max(float(np.linalg.norm(a, axis=1).max()), 1e-3)


def make_equilibrium(
    team: Team, q: np.ndarray, r, R, lam_taut, taut_idx, family: HangingFamily | None = None
) -> Equilibrium:
    """The rest at pose (r (3,) m, R (3, 3)) for robots q (n, 3) m with cables ``taut_idx``
    taut at tensions ``lam_taut`` (N): every tension, validity and residual, and for dependent
    taut cables a load distribution that is non-negative where one exists."""
    n = team.n
    a = team.payload.attachments - team.payload.com
    p = r + a @ R.T
    d = q - p
    dist = np.linalg.norm(d, axis=1)
    taut = np.zeros(n, dtype=bool)
    taut[taut_idx] = True
    tens = np.zeros(n)
    tens[taut_idx] = lam_taut
    u = d / team.cable_lengths[:, None]
    indeterminate = False
    if len(taut_idx) > 1:
        Wt = np.concatenate([u[taut_idx], np.cross(p[taut_idx] - r, u[taut_idx])], axis=1).T
        if np.linalg.matrix_rank(Wt, tol=1e-7 * max(np.abs(Wt).max(), 1e-300)) < len(taut_idx):
            # rigid rods share the load in infinitely many ways: report a non-negative one if any
            # (found by NNLS), else the least-squares one
            indeterminate = True
            w = np.array([0.0, 0.0, team.weight, 0.0, 0.0, 0.0])
            lam_ls = np.linalg.lstsq(Wt, w, rcond=None)[0]
            if np.all(lam_ls >= -1e-12 * team.weight):
                tens[taut_idx] = lam_ls  # the least-squares (most even) distribution is admissible
            else:
                from scipy.optimize import nnls  # only here: its import is 0.4 CPU-s

                lam_nn, res_nn = nnls(Wt, w)
                tens[taut_idx] = lam_nn if res_nn < 1e-10 * team.weight else lam_ls
    net_f = (tens[:, None] * u).sum(axis=0) - [0.0, 0.0, team.weight]
    net_m = np.cross(p - r, tens[:, None] * u).sum(axis=0)
    cons = float(np.abs(dist[taut] - team.cable_lengths[taut]).max()) if taut.any() else 0.0
    tol = 1e-9 * team.weight
    valid = bool(
        np.all(tens[taut] >= -tol) and np.all(dist[~taut] <= team.cable_lengths[~taut] + 1e-12)
    )
    return Equilibrium(
        r.copy(),
        R.copy(),
        p,
        tens,
        taut,
        valid,
        float(np.linalg.norm(net_f) / team.weight),
        float(np.linalg.norm(net_m) / team.weight),
        cons,
        family,
        indeterminate,
    )
