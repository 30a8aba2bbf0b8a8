"""Running a scenario: set up, step, summarise; the whole run of a scenario into a folder.

``run`` takes the folder (``outdir``), writes ``scenario.yaml``, runs the event loop
(``aerotow.sim.loop``: the physics between events at the real rates, in simulated time) and
writes the log and ``summary.json``. Ctrl-C and SIGTERM stop it at the next event and keep the log
(``interrupted: true``); a state that is no longer finite (or that MuJoCo resets as unstable), or a
payload the team lost, stops it with ``DivergenceError``, the log kept.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from aerotow.errors import AerotowError
from aerotow.sim.columns import columns
from aerotow.sim.interrupts import Interrupts, Terminated
from aerotow.sim.loop import LoopResult, RunEnd, event_loop
from aerotow.sim.results import SCENARIO, RunSummary
from aerotow.sim.scenario import Scenario, as_scenario, resolved, scenario_team, scenario_vehicle
from aerotow.sim.schedule import Schedule
from aerotow.sim.sensors import velocity_filter
from aerotow.sim.setup import Setup, hover_inputs, pid_gains, setup

__all__ = [
    "DivergenceError",
    "LoopResult",
    "RunEnd",
    "RunResult",
    "Terminated",
    "event_loop",
    "hover_inputs",
    "pid_gains",
    "run",
    "setup",
    "velocity_filter",
]


class DivergenceError(AerotowError):
    """The run was stopped: the physics diverged or the team could not hold the payload.

    Raised when the physics produced a non-finite or unstable state, or the payload got
    ``away_m`` from its reference or out of the room; the message names the time and what
    happened (the log up to then is kept, and the summary written).
    """


@dataclass
class RunResult:
    """What ``run`` returns: the summary, where the log is, and the schedule followed.

    Attributes:
        summary: the run's ``RunSummary``.
        log_path: its log.parquet (None without an output folder).
        schedule: the ``Schedule`` it followed (its phases: ``aerotow.report.timeline.phases``).
    """

    summary: RunSummary
    log_path: Path | None
    schedule: Schedule | None = None


def run(
    scenario: Scenario | str | Path,
    out: str | Path | None = None,
    progress: bool = True,
    duration: float | None = None,
    seed: int | None = None,
    *,
    compiled: bool | None = None,
) -> RunResult:
    """Simulate a scenario in MuJoCo, closed loop; optionally write its output folder.

    With ``out``, ``out/scenario.yaml`` (every field as run, the team and vehicle in full),
    ``out/log.parquet`` and ``out/summary.json`` are written; the folder is taken only once the
    run is set up, so a bad scenario leaves nothing behind. Ctrl-C or SIGTERM: the log so far and
    the summary (``interrupted: true``) are written, then ``KeyboardInterrupt`` (``Terminated``
    for SIGTERM) is raised.

    Args:
        scenario: a ``Scenario``, a built-in scenario's name or a scenario YAML file.
        out: the output folder (None: nothing written, the summary only returned).
        progress: show a progress bar (for runs longer than 1 s).
        duration: simulated time, s, overriding the scenario's (at least one log period, at
            most a day).
        seed: the seed of the run's random streams, overriding the scenario's.
        compiled: step with numba's compiled kernels (True) or their pure-Python twins (False),
            the same numbers either way; None: the twins below
            ``aerotow.sim.kernels.COMPILED_FROM_S`` simulated seconds, where loading numba
            would take longer than it saves.

    Returns:
        The summary, the log's path and the schedule followed.

    Raises:
        DivergenceError: the physics diverged or the team could not hold the payload (the log up
            to then kept).
        AerotowError: bad input (scenario, duration, seed), a set-up the team cannot hold, or
            another run holding ``out``.
        KeyboardInterrupt: Ctrl-C (``Terminated``: SIGTERM), after the partial output is written.
    """
    from aerotow.errors import check_int, check_number
    from aerotow.sim.scenario import MAX_SEED

    sc = as_scenario(scenario)
    # as the CLI bounds them: at least one log period (a shorter run logs nothing), at most a day
    T = (
        sc.duration
        if duration is None
        else check_number("duration", duration, 1 / sc.rates.log_hz, 86_400.0, unit="s")
    )
    seed = sc.seed if seed is None else check_int("seed", seed, 0, MAX_SEED)
    with Interrupts() as signals:
        # until the stepping starts a signal only marks the run (raised inside an import or a
        # compiled library it could be swallowed or turned into another error); it is acted on
        # between the steps of the set-up
        signals.deferred = True
        try:
            team, vehicle = scenario_team(sc), scenario_vehicle(sc)
            s = setup(sc, team, vehicle)
            signals.check()
            if out is None:
                return _run(s, None, progress, T, seed, signals, compiled)
            from aerotow.io import atomic_write
            from aerotow.sim.outdir import claim, clear_outputs

            out = Path(out)
            # the folder is taken once the run is set up (a bad scenario leaves nothing behind)
            with claim(out, kind="run"):
                clear_outputs(out)
                data = resolved(sc, team, vehicle, duration=T, seed=seed)
                if data.get("trajectory"):
                    # relative to the run folder (load_scenario reads it so): a flight kept
                    # inside its plan's folder still finds the plan when the folder moves
                    data["trajectory"] = os.path.relpath(
                        Path(data["trajectory"]).resolve(), out.resolve()
                    )
                text = _yaml(data)
                atomic_write(out / SCENARIO, lambda f: f.write(text), "w")
                signals.check()
                return _run(s, out, progress, T, seed, signals, compiled)
        finally:
            signals.deferred = False


def _run(
    s: Setup,
    out: Path | None,
    progress: bool,
    T: float,
    seed: int,
    signals,
    compiled: bool | None = None,
) -> RunResult:
    """The log, the event loop and the summary (signals deferred: they stop the loop)."""
    log = None
    if out is not None:
        from aerotow.sim.log import RunLog

        log = RunLog(out, columns(s.team.n))
    loop = event_loop(s, T, seed, log, progress, signals, compiled)
    summary = _summary(s, loop, seed, out)
    if out is not None:
        summary.write(out)
    if loop.end.failed:
        where = f"; the log up to then is in {out / 'log.parquet'}" if out is not None else ""
        raise DivergenceError(loop.reason + where)
    if loop.end is RunEnd.INTERRUPTED or signals.signum is not None:
        raise signals.exception() if signals.signum is not None else KeyboardInterrupt()
    return RunResult(summary, None if out is None else out / "log.parquet", s.schedule)


def _yaml(data: dict) -> str:
    import yaml

    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)


def _summary(s: Setup, loop: LoopResult, seed: int, out: Path | None = None) -> RunSummary:
    # the run's metrics are functions of the recorded series
    from aerotow.sim.metrics import hold_metrics, recoveries

    rec = loop.recorder
    sim_t = loop.steps * loop.dt
    data = {
        "scenario": s.name,
        "seed": seed,
        "control_mode": s.payload_aware.mode,
        "interrupted": loop.end is RunEnd.INTERRUPTED,
        "diverged": loop.reason if loop.end.failed else None,
        "sim_time_s": sim_t,
        "wall_time_s": loop.wall,
        "real_time_factor": sim_t / max(loop.wall, 1e-12),
        **rec.stats(),
        "holds": hold_metrics(rec.hold_acc, rec.hold_poses()),
        "recoveries": recoveries(s.disturbances.events(), rec.error_series()),
        "statics_tensions_n": s.tensions.tolist(),
    }
    if s.index.fixed and loop.end is RunEnd.COMPLETED:
        # robots held: the payload swings freely; its measured frequencies against the analysis
        from aerotow.sim.modes import free_oscillation_report

        poses = rec.pose_series()
        data["natural_frequencies_hz"] = free_oscillation_report(
            s.team, s.targets, poses[:, 0], poses[:, 1:4], poses[:, 4:8]
        )
    data.update(_flight_metrics(s, loop, out))
    return RunSummary.model_validate(data)


def _flight_metrics(s: Setup, loop: LoopResult, out: Path | None) -> dict:
    """Obstacle contacts, and (with a log) how a planned flight tracked its plan and cleared the
    boxes (``aerotow.sim.trajectory.flight_report``)."""
    data: dict = {}
    if loop.obstacle_contacts is not None:
        data["obstacle_contact_samples"] = loop.obstacle_contacts
    planned = any(seg.track is not None for seg in s.schedule.segments)
    if out is not None and (planned or s.boxes is not None) and (out / "log.parquet").is_file():
        from aerotow.sim.trajectory import flight_report

        data.update(flight_report(s, out / "log.parquet"))
    return data
