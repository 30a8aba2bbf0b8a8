"""Simulation layer: the MuJoCo model built from ``model``, stepping, sensing, the command link,
faults and disturbances, logs.

    from aerotow.sim import load_scenario, run, load_run
    result = run("hover", "runs/hover", duration=5)      # a Scenario, a built-in name or a file
    log, summary = load_run("runs/hover")                 # pandas table, RunSummary

Names are imported on first use.
"""

from typing import TYPE_CHECKING

from aerotow._lazy import lazy_exports

if TYPE_CHECKING:  # the lazy map's names, for type checkers and editors (a test keeps
    # them the same; F401: they are exported, through __all__, not used here)
    from aerotow.sim.batch import BatchResult, run_batch  # noqa: F401
    from aerotow.sim.folders import LoadedRun, load_run, read_plan, read_run  # noqa: F401
    from aerotow.sim.interrupts import Terminated  # noqa: F401
    from aerotow.sim.loop import RunEnd  # noqa: F401
    from aerotow.sim.results import RunSummary  # noqa: F401
    from aerotow.sim.runner import DivergenceError, RunResult, run  # noqa: F401
    from aerotow.sim.scenario import (  # noqa: F401
        Avoidance,
        Configuration,
        ControlMode,
        Disturbance,
        Estimation,
        Fault,
        Gains,
        Mismatch,
        Noise,
        PayloadAware,
        Physics,
        Rates,
        Scenario,
        Step,
        Wind,
        builtin_names,
        load_scenario,
        scenario_from_dict,
    )

_MODULES = {
    "aerotow.sim.batch": ["BatchResult", "run_batch"],
    "aerotow.sim.results": ["RunSummary"],
    "aerotow.sim.folders": ["LoadedRun", "load_run", "read_plan", "read_run"],
    "aerotow.sim.interrupts": ["Terminated"],
    "aerotow.sim.loop": ["RunEnd"],
    "aerotow.sim.runner": ["DivergenceError", "RunResult", "run"],
    "aerotow.sim.scenario": [
        "Avoidance",
        "Configuration",
        "ControlMode",
        "Disturbance",
        "Estimation",
        "Fault",
        "Gains",
        "Mismatch",
        "Noise",
        "PayloadAware",
        "Physics",
        "Rates",
        "Scenario",
        "Step",
        "Wind",
        "builtin_names",
        "load_scenario",
        "scenario_from_dict",
    ],
}
_EXPORTS = {name: module for module, names in _MODULES.items() for name in names}


def _checked(name: str, value: object) -> object:
    """The public functions with their arguments checked at the boundary (``aerotow._boundary``):
    one line naming the function, the argument, its value and why."""
    import inspect

    if not inspect.isfunction(value):
        return value
    from pathlib import Path

    from aerotow._boundary import checked
    from aerotow.sim.scenario import Scenario

    return checked(value, None, f"aerotow.sim.{name}", {"Scenario": Scenario, "Path": Path})


__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS, _checked)
__all__ = sorted(_EXPORTS)
