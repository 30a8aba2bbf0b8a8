"""Simulation layer: the MuJoCo model built from ``model``, stepping, sensing, the command link,
faults and disturbances, logs.

    from aerotow.sim import load_scenario, run, load_run
    result = run("hover", "runs/hover", duration=5)      # a Scenario, a built-in name or a file
    log, summary = load_run("runs/hover")                 # pandas table, RunSummary

Names are imported on first use.
"""

from aerotow._lazy import lazy_exports

_MODULES = {
    "aerotow.sim.batch": ["run_batch"],
    "aerotow.sim.results": ["LoadedRun", "RunSummary", "load_run"],
    "aerotow.sim.interrupts": ["Terminated"],
    "aerotow.sim.runner": ["DivergenceError", "RunResult", "run"],
    "aerotow.sim.scenario": [
        "Avoidance",
        "Configuration",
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
__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS)
__all__ = sorted(_EXPORTS)
