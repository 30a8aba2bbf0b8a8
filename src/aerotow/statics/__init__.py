"""Statics layer: wrenches and tensions, the inverse problem (closed form and allocation), workspace maps."""

from aerotow.errors import InfeasibleError
from aerotow.statics.allocation import Allocation, allocate
from aerotow.statics.normalized import (
    NormalizedSolution,
    affine_normalized,
    normalized_from_robots,
    paper_frame,
    solve_normalized,
)
from aerotow.statics.validity import Box, min_separation, violations
from aerotow.statics.workspace import (
    Limits,
    WorkspaceMap,
    classify_grid,
    classify_points,
    workspace_map,
)
from aerotow.statics.wrench import (
    cable_directions,
    equilibrium_residual,
    gravity_wrench,
    solve_tensions,
    tensions_from_positions,
    wrench_matrix,
)

__all__ = [
    "Allocation",
    "Box",
    "InfeasibleError",
    "Limits",
    "NormalizedSolution",
    "WorkspaceMap",
    "affine_normalized",
    "allocate",
    "cable_directions",
    "classify_grid",
    "classify_points",
    "equilibrium_residual",
    "gravity_wrench",
    "min_separation",
    "normalized_from_robots",
    "paper_frame",
    "solve_normalized",
    "solve_tensions",
    "tensions_from_positions",
    "violations",
    "workspace_map",
    "wrench_matrix",
]
