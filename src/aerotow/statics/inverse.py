"""Problem 1 end to end: robot positions that hold the payload at a pose, the tensions, the
equilibrium residual and the validity under the limits, as one typed result.

Two routes: the paper's closed form for three robots (``normalized``, its equation (6)) and, for
any n >= 3, a convex tension allocation followed by placing the robots along the cables
(``allocate``). Either way the residual is recomputed from the positions and tensions found, so a
result carries its own check.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from aerotow.model.pose import Pose
from aerotow.model.team import Team
from aerotow.statics.allocation import allocate
from aerotow.statics.normalized import normalized_from_robots, solve_normalized
from aerotow.statics.validity import min_separation, violations
from aerotow.statics.wrench import equilibrium_residual


@dataclass(frozen=True)
class InverseResult:
    """One solution of the inverse problem.

    Attributes:
        method: "closed-form" or "allocation".
        robots: (n, 3) robot positions, m (world).
        attachments: (n, 3) attachment points, m (world).
        tensions: (n,) cable tensions, N.
        normalized: (n, 3) normalized coordinates q_hat_i, or None (allocation with n != 3).
        residual: equilibrium residual of the positions and tensions, relative to m g.
        violations: one line per limit broken (empty: valid).
        min_separation_m: smallest distance between two robots, m.
        lambda_max: the tension bound checked, N.
        d_min: the separation bound checked, m.
        extra: the allocation's ``objective`` and ``objective_value`` (empty for the closed form).
    """

    method: str
    robots: np.ndarray
    attachments: np.ndarray
    tensions: np.ndarray
    normalized: np.ndarray | None
    residual: float
    violations: list[str]
    min_separation_m: float
    lambda_max: float
    d_min: float
    extra: dict = field(default_factory=dict)

    @property
    def valid(self) -> bool:
        """Whether every limit holds."""
        return not self.violations

    def to_dict(self) -> dict:
        """The ``aerotow inverse --json`` object (arrays as lists)."""
        return {
            "method": self.method,
            "robots": self.robots.tolist(),
            "attachments": self.attachments.tolist(),
            "tensions": self.tensions.tolist(),
            "normalized": None if self.normalized is None else self.normalized.tolist(),
            "residual": self.residual,
            "valid": self.valid,
            "violations": list(self.violations),
            "min_separation_m": self.min_separation_m,
            "limits": {"lambda_max": self.lambda_max, "d_min": self.d_min},
            **self.extra,
        }


def solve_inverse(
    team: Team,
    pose: Pose,
    *,
    normalized: tuple[float, float, float] | None = None,
    lambda_max: float,
    d_min: float,
    lambda_min: float | None = None,
    max_angle: float = np.pi / 3,
    objective: Literal["sum_squares", "max_tension"] = "sum_squares",
) -> InverseResult:
    """Robot positions holding ``team``'s payload at ``pose``, checked against the limits.

    Args:
        team: the payload, cables and robots.
        pose: the payload's pose.
        normalized: the free normalized coordinates (x_hat1, y_hat1, y_hat2) of the closed form
            (three robots); None: the tension allocation (any n >= 3).
        lambda_max: upper tension bound, N: checked, and imposed by the allocation.
        d_min: robots must be more than this far apart, m (checked; the allocation keeps them
            apart, ``aerotow.statics.allocation.spread``).
        lambda_min: lower tension bound of the allocation, N (None: its default).
        max_angle: largest cable angle from the vertical of the allocation, rad.
        objective: the allocation's objective.

    Returns:
        The solution with its residual and violations.

    Raises:
        AerotowError: the closed form for a team that is not three robots, or no allocation.
    """
    if normalized is None:
        sol = allocate(
            team,
            pose,
            lambda_min=lambda_min,
            lambda_max=lambda_max,
            max_angle=max_angle,
            objective=objective,
            min_separation=d_min,
        )
        robots, att, tens = sol.robots, sol.attachments, sol.tensions
        method, extra = (
            "allocation",
            {"objective": objective, "objective_value": float(sol.objective)},
        )
        qh = None
        if team.n == 3:
            qh = normalized_from_robots(team, pose.position, pose.rotation, robots)
    else:
        sol = solve_normalized(team, pose.position, pose.rotation, *normalized)
        robots, att, tens, qh = sol.robots, sol.attachments, sol.tensions, sol.normalized
        method, extra = "closed-form", {}
    res = float(
        equilibrium_residual(robots, att, pose.position, team.payload.mass, team.gravity, tens)
    )
    return InverseResult(
        method=method,
        robots=robots,
        attachments=att,
        tensions=tens,
        normalized=qh,
        residual=res,
        violations=violations(robots, tens, lambda_max=lambda_max, d_min=d_min),
        min_separation_m=float(min_separation(robots)),
        lambda_max=float(lambda_max),
        d_min=float(d_min),
        extra=extra,
    )
