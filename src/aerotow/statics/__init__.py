"""Statics layer: wrenches and tensions, the inverse problem (closed form and allocation), the
direct problem (every rest of the payload for robots held still, with stability), workspace maps.

Names are imported on first use (``from aerotow.statics import rests`` loads the direct problem
only then)."""

from typing import TYPE_CHECKING

from aerotow._lazy import lazy_exports

if TYPE_CHECKING:  # the lazy map's names, for type checkers and editors (a test keeps
    # them the same; F401: they are exported, through __all__, not used here)
    from aerotow.errors import AerotowError, InfeasibleError  # noqa: F401
    from aerotow.statics.allocation import Allocation, allocate  # noqa: F401
    from aerotow.statics.direct import equilibria  # noqa: F401
    from aerotow.statics.equilibrium import Equilibrium  # noqa: F401
    from aerotow.statics.hanging import HangingFamily  # noqa: F401
    from aerotow.statics.inverse import InverseResult, solve_inverse  # noqa: F401
    from aerotow.statics.normalized import (  # noqa: F401
        NormalizedSolution,
        affine_normalized,
        normalized_from_robots,
        paper_frame,
        solve_normalized,
    )
    from aerotow.statics.settle import settle  # noqa: F401
    from aerotow.statics.stability import (  # noqa: F401
        Rest,
        Stability,
        Uniqueness,
        analyze,
        rests,
        uniqueness,
    )
    from aerotow.statics.taut_set import solve_taut_set  # noqa: F401
    from aerotow.statics.validity import RoomBounds, min_separation, violations  # noqa: F401
    from aerotow.statics.workspace import (  # noqa: F401
        Limits,
        WorkspaceMap,
        classify_grid,
        classify_points,
        workspace_map,
    )
    from aerotow.statics.wrench import (  # noqa: F401
        cable_directions,
        equilibrium_residual,
        gravity_wrench,
        solve_tensions,
        tensions_from_positions,
        wrench_matrix,
    )

_MODULES = {
    "aerotow.errors": ["AerotowError", "InfeasibleError"],
    "aerotow.statics.allocation": ["Allocation", "allocate"],
    "aerotow.statics.direct": ["equilibria"],
    "aerotow.statics.equilibrium": ["Equilibrium"],
    "aerotow.statics.settle": ["settle"],
    "aerotow.statics.hanging": ["HangingFamily"],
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
    "aerotow.statics.taut_set": ["solve_taut_set"],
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

#: Trailing axes of the array arguments of the public functions (names: sizes that must agree).
_SHAPES: dict[str, dict[str, tuple]] = {
    "cable_directions": {"robots": ("n", 3), "attachments": ("n", 3)},
    "wrench_matrix": {"robots": ("n", 3), "attachments": ("n", 3), "com": (3,)},
    "equilibrium_residual": {
        "robots": ("n", 3),
        "attachments": ("n", 3),
        "com": (3,),
        "tensions": ("n",),
    },
    "tensions_from_positions": {"robots": ("n", 3), "attachments": ("n", 3), "com": (3,)},
    "solve_tensions": {"W": (6, "n"), "g": (6,)},
    "affine_normalized": {"position": (3,), "rotation": (3, 3)},
    "solve_normalized": {"position": (3,), "rotation": (3, 3)},
    "normalized_from_robots": {"position": (3,), "rotation": (3, 3), "robots": (3, 3)},
    "min_separation": {"points": ("n", 3)},
    "violations": {"robots": ("n", 3), "tensions": ("n",), "radii": ("n",)},
    "classify_points": {"points": (3,)},
    "analyze": {"robots": ("n", 3)},
    "rests": {"robots": ("n", 3)},
    "uniqueness": {"robots": ("n", 3)},
    "equilibria": {"robots": ("n", 3)},
    "settle": {"robots": ("n", 3)},
    "solve_taut_set": {"robots": ("n", 3)},
}


def _checked(name: str, value: object) -> object:
    """The public functions with their arguments checked at the boundary (``aerotow._boundary``):
    one line naming the function, the argument, its value and why."""
    import inspect

    if not inspect.isfunction(value):
        return value
    from aerotow._boundary import checked
    from aerotow.model import Payload, Pose, Team
    from aerotow.statics.workspace import Limits

    names = {"Team": Team, "Pose": Pose, "Payload": Payload, "Limits": Limits}
    return checked(value, _SHAPES.get(name), f"aerotow.statics.{name}", names)


__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS, _checked)
__all__ = sorted(_EXPORTS)
