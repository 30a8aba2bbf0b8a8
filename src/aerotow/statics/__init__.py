"""Statics layer: wrenches and tensions, the inverse problem (closed form and allocation), the
direct problem (every rest of the payload for robots held still, with stability), workspace maps.

Names are imported on first use (``from aerotow.statics import rests`` loads the direct problem
only then)."""

from aerotow._lazy import lazy_exports

_MODULES = {
    "aerotow.errors": ["AerotowError", "InfeasibleError"],
    "aerotow.statics.allocation": ["Allocation", "allocate"],
    "aerotow.statics.direct": ["Equilibrium", "equilibria", "settle", "solve_taut_set"],
    "aerotow.statics.inverse": ["InverseResult", "solve_inverse"],
    "aerotow.statics.normalized": [
        "NormalizedSolution",
        "affine_normalized",
        "normalized_from_robots",
        "paper_frame",
        "solve_normalized",
    ],
    "aerotow.statics.stability": [
        "Rest",
        "Stability",
        "Uniqueness",
        "analyze",
        "rests",
        "uniqueness",
    ],
    "aerotow.statics.validity": ["RoomBounds", "min_separation", "violations"],
    "aerotow.statics.workspace": [
        "Limits",
        "WorkspaceMap",
        "classify_grid",
        "classify_points",
        "workspace_map",
    ],
    "aerotow.statics.wrench": [
        "cable_directions",
        "equilibrium_residual",
        "gravity_wrench",
        "solve_tensions",
        "tensions_from_positions",
        "wrench_matrix",
    ],
}
_EXPORTS = {name: module for module, names in _MODULES.items() for name in names}
__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS)
__all__ = sorted(_EXPORTS)
