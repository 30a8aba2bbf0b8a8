"""Plan layer: configuration choice in the valid set Q_M, motion planning, time scaling (the team's
schedules of take-off, moves, holds, set-down and landing are the sim layer's
``aerotow.sim.phases``). Names are imported on first use."""

from aerotow._lazy import lazy_exports

_MODULES = {
    "aerotow.plan.choice": ["Choice", "choose_configuration", "design_frequencies"],
    "aerotow.plan.mission": ["load_mission"],
    "aerotow.plan.run": ["Plan", "plan_mission"],
}
_EXPORTS = {name: module for module, names in _MODULES.items() for name in names}
__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS)
__all__ = sorted(_EXPORTS)
