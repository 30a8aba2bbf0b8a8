"""Plan layer: configuration choice in the valid set Q_M, motion planning, time scaling (the team's
schedules of take-off, moves, holds, set-down and landing are the sim layer's
``aerotow.sim.phases``). Names are imported on first use."""

from typing import TYPE_CHECKING

from aerotow._lazy import lazy_exports

if TYPE_CHECKING:  # the lazy map's names, for type checkers and editors (a test keeps
    # them the same; F401: they are exported, through __all__, not used here)
    from aerotow.plan.choice import Choice, choose_configuration, design_frequencies  # noqa: F401
    from aerotow.plan.mission import load_mission  # noqa: F401
    from aerotow.plan.run import Plan, plan_mission  # noqa: F401
    from aerotow.plan.summary import PlanSummary  # noqa: F401

_MODULES = {
    "aerotow.plan.choice": ["Choice", "choose_configuration", "design_frequencies"],
    "aerotow.plan.mission": ["load_mission"],
    "aerotow.plan.run": ["Plan", "plan_mission"],
    "aerotow.plan.summary": ["PlanSummary"],
}
_EXPORTS = {name: module for module, names in _MODULES.items() for name in names}


def _checked(name: str, value: object) -> object:
    """The public functions with their arguments checked at the boundary (``aerotow._boundary``):
    one line naming the function, the argument, its value and why."""
    import inspect

    if not inspect.isfunction(value):
        return value
    from aerotow._boundary import checked
    from aerotow.model import Pose, Team
    from aerotow.plan.mission import Mission
    from aerotow.statics.workspace import Limits

    classes = {"Mission": Mission, "Team": Team, "Pose": Pose, "Limits": Limits}
    return checked(value, {"free": (3,)}, f"aerotow.plan.{name}", classes)


__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS, _checked)
__all__ = sorted(_EXPORTS)
