"""Plan layer: configuration choice in the valid set Q_M, motion planning, time scaling (the team's
schedules of take-off, moves, holds, set-down and landing are the sim layer's
``aerotow.sim.phases``). Names are imported on first use."""

from aerotow._lazy import lazy_exports

_EXPORTS = {
    name: "aerotow.plan.choice" for name in ("Choice", "choose_configuration", "design_frequencies")
}
__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS)
__all__ = sorted(_EXPORTS)
