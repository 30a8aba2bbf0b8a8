"""Running a scenario: the event loop between MuJoCo steps, at the real rates, in simulated time.

Physics steps at ``physics.timestep`` with the attitude loop inside it (MuJoCo actuators). Between
steps, events happen at integer step counts: motion capture samples (``sensors``), the command
link (``closed_loop``: controller on the latest estimate, zero-order hold, applied after the
latency), faults, pushes and wind (``disturbances``), and logging (``record``). Wall-clock time is
measured only to report the real-time factor, over the stepping alone.

``run`` is the whole run of a scenario into a folder: it takes the folder (``outdir``), writes
``scenario.yaml``, steps, and writes the log and ``summary.json``. Ctrl-C and SIGTERM stop it at
the next event and keep the log (``interrupted: true``); a state that is no longer finite (or that
MuJoCo resets as unstable) stops it with ``DivergenceError``, the log kept.
"""

from __future__ import annotations

import os
import sys
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from aerotow.control.position import ControllerState, Reference
from aerotow.errors import AerotowError
from aerotow.sim._contact_kernel import pair_contact_possible
from aerotow.sim._drag_kernel import add_quadratic_drag
from aerotow.sim._estimate_kernel import mocap_update
from aerotow.sim.closed_loop import ClosedLoop
from aerotow.sim.columns import columns
from aerotow.sim.disturbances import ExternalForces
from aerotow.sim.interrupts import Interrupts, Terminated
from aerotow.sim.mjcf import ModelIndex
from aerotow.sim.record import Recorder
from aerotow.sim.results import SCENARIO, RunSummary
from aerotow.sim.scenario import (
    RateSteps,
    Scenario,
    as_scenario,
    resolved,
    scenario_team,
    scenario_vehicle,
)
from aerotow.sim.schedule import Schedule
from aerotow.sim.sensors import MotionCapture, noise_streams, velocity_filter
from aerotow.sim.setup import Setup, hover_inputs, pid_gains, setup, start_state

__all__ = [
    "DivergenceError",
    "RunResult",
    "Terminated",
    "event_loop",
    "hover_inputs",
    "pid_gains",
    "run",
    "setup",
    "velocity_filter",
]

_MOCAP, _LOG, _CMD, _EDGE = 1, 2, 4, 8


class DivergenceError(AerotowError):
    """The run was stopped: the physics diverged or the team could not hold the payload.

    Raised when the physics produced a non-finite or unstable state, or the payload got
    ``away_m`` from its reference or out of the room; the message names the time and what
    happened (the log up to then is kept, and the summary written).
    """


def _events(steps: int, k: RateSteps, edges: list[float], dt: float):
    """Step counts (sorted) at which something happens, and what (bit flags): motion capture, log,
    command, the edge of a fault or a disturbance (``edges``, s)."""
    flags = np.zeros(steps + 1, dtype=np.int64)
    flags[:: k.mocap] |= _MOCAP
    flags[:: k.log] |= _LOG
    flags[:: k.command] |= _CMD
    for t in edges:
        if round(t / dt) <= steps:
            flags[round(t / dt)] |= _EDGE
    at = np.flatnonzero(flags)
    if at[-1] != steps:
        at = np.append(at, steps)
    return at.tolist(), flags[at].tolist()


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
                return _run(s, None, progress, T, seed, signals)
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
                return _run(s, out, progress, T, seed, signals)
        finally:
            signals.deferred = False


def _run(s: Setup, out: Path | None, progress: bool, T: float, seed: int, signals) -> RunResult:
    """The log, the event loop and the summary (signals deferred: they stop the loop)."""
    log = None
    if out is not None:
        from aerotow.sim.log import RunLog

        log = RunLog(out, columns(s.team.n))
    loop = event_loop(s, T, seed, log, progress, signals)
    summary = _summary(s, loop, seed, out)
    if out is not None:
        summary.write(out)
    if loop.diverged is not None:
        where = f"; the log up to then is in {out / 'log.parquet'}" if out is not None else ""
        raise DivergenceError(loop.diverged + where)
    if loop.interrupted or signals.signum is not None:
        raise signals.exception() if signals.signum is not None else KeyboardInterrupt()
    return RunResult(summary, None if out is None else out / "log.parquet", s.schedule)


def _yaml(data: dict) -> str:
    import yaml

    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)


@dataclass
class LoopResult:
    """What the event loop leaves: steps done, wall time of the stepping (s), the recorder, whether
    it was interrupted, and why the physics diverged (None if it did not)."""

    steps: int
    dt: float
    wall: float
    recorder: Recorder
    interrupted: bool
    diverged: str | None
    obstacle_contacts: int | None = None  # log samples in contact with a box (None: no boxes)


def event_loop(
    s: Setup,
    duration: float,
    seed: int,
    log=None,
    progress: bool = True,
    signals: Interrupts | None = None,
) -> LoopResult:
    """The event loop of one run of ``s`` for ``duration`` s; ``log``: a ``RunLog`` (closed here).

    The loop visits only the steps where something happens (``_events``) and lets MuJoCo run the
    steps between them in C; per visit it does a handful of array operations, so the physics
    dominates the wall time (see bench/sim.py).
    """
    m, ix, n = s.model, s.index, s.team.n
    d = mujoco.MjData(m)
    nu, ctrl_state = start_state(s, d)
    dt = m.opt.timestep
    T = duration
    streams = noise_streams(seed)
    steps = round(T / dt)
    ks = s.steps
    k_lat = ks.latency
    block = ks.mocap * dt
    pq = ix.payload_qpos
    payload_q = d.qpos[pq : pq + 3].reshape(1, 3)  # a view
    mocap = MotionCapture(
        s.initial_robots,
        payload_q,
        s.noise.position_m,
        s.noise.attitude_rad,
        block,
        s.velocity_tau_s,
        streams[0],
        streams[1],
    )
    forces = ExternalForces(s.disturbances, n, streams[2], block, ix)
    loop = ClosedLoop(
        s.vehicle, s.gains, s.team.gravity, s.team.radii, s.avoidance, ks.command * dt
    )
    flying = not ix.fixed
    pending: deque[tuple[int, np.ndarray]] = deque()  # (step when it applies, nu) in flight
    dist = s.disturbances
    has_faults, use_aware = bool(dist.faults), s.payload_aware.enabled
    external = dist.external(flying) or ix.has_quadratic_drag
    robots_q = _robot_qpos_view(d, ix) if flying else None  # (n, 6) view: x y z yaw pitch roll
    robot_body = ix.robot_body if flying else None
    truth_fixed = ix.robot_mocap

    def apply(nu_now: np.ndarray, t_now: float) -> None:
        if flying:
            d.ctrl[:] = (dist.faulted(nu_now, t_now) if has_faults else nu_now).ravel()

    # contact: MuJoCo's contact work is skipped while no pair can touch before the next
    # motion-capture sample (decided there; 10 cm margin): identical results (test)
    gate = s.skip_far_contacts and m.npair > 0
    pair_g1, pair_g2 = m.pair_geom1.copy(), m.pair_geom2.copy()
    pair_plane = m.geom_type[pair_g1] == int(mujoco.mjtGeom.mjGEOM_PLANE)
    contact_arm = float(np.linalg.norm(m.geom_pos[pair_g2], axis=1).max()) if gate else 0.0
    geom_rb = m.geom_rbound.copy()
    geom_type, geom_size = m.geom_type.copy(), m.geom_size.copy()
    geom_xpos, geom_xmat, qvel = d.geom_xpos, d.geom_xmat, d.qvel
    contacts_on = True
    # obstacles and walls: their contacts are needed near a box too (sim/obstacles.py)
    obst = obstacle_gate(m, s.boxes) if s.boxes is not None else None
    obstacle_contacts = 0
    # compiled code loads from numba's cache on first use: not inside the timing
    _load_kernels(s)
    recorder = Recorder(m, ix, n, s.schedule, log)
    at, what = _events(steps, ks, dist.edges(), dt)
    prog = None
    if progress and T > 1.0:
        from rich.progress import Progress

        prog = Progress(transient=True)
    task = prog.add_task(f"simulating {s.name}", total=steps) if prog else None
    next_update = 0
    interrupted = False
    diverged = None
    signals = signals or Interrupts()
    warnings: list[str] = []
    saved_warning = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(warnings.append)  # kept for the error line, not printed
    k = 0
    t_wall = time.perf_counter()
    try:
        if prog:
            prog.start()
        for ev, flag in zip(at, what, strict=True):
            # commands whose latency elapses before this event take effect at their own step
            while pending and pending[0][0] <= ev:
                due, cmd = pending.popleft()
                if due > k:
                    mujoco.mj_step(m, d, nstep=due - k)
                    k = due
                nu = cmd
                apply(nu, k * dt)
            if ev > k:
                mujoco.mj_step(m, d, nstep=ev - k)
                k = ev
            t = k * dt
            if flag & _EDGE and has_faults:
                apply(nu, t)
            if external and flag & (_MOCAP | _EDGE):
                forces.apply(d, ix.payload_body, robot_body, t, flag & _MOCAP)
            if flag & _MOCAP:
                if warnings or d.time < t - 0.5 * block:
                    # MuJoCo found a non-finite or huge acceleration and reset the state
                    diverged = _divergence(m, d, t, warnings)
                    break
                if gate:
                    need = pair_contact_possible(
                        geom_xpos, geom_xmat, geom_type, geom_size, pair_g1, pair_g2, geom_rb,
                        pair_plane, qvel, block, contact_arm, 0.1,
                    )  # fmt: skip
                    if obst is not None and not need:
                        need = obst.near(geom_xpos, float(np.abs(qvel).max()) * 2.0, block)
                    if need != contacts_on:
                        m.opt.disableflags ^= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
                        contacts_on = need
                # in place: the arrays handed to the controller are not kept by it
                mocap.sample(robots_q if flying else d.mocap_pos[truth_fixed])
                if use_aware:
                    mocap.sample_payload(payload_q)
            if flag & _CMD and flying and k > 0:
                if s.schedule.motors_off(t):
                    nu = np.zeros((n, 4))
                    pending.clear()
                    d.ctrl[:] = 0.0
                else:
                    away = _away(s, t, payload_q[0])
                    if away is not None:
                        diverged = away
                        break
                    ref = s.schedule.reference(t)
                    if use_aware:
                        ref = _payload_aware(s, ref, t, mocap)
                    cmd, ctrl_state = loop.command(
                        ctrl_state,
                        mocap.pos,
                        mocap.vel,
                        mocap.yaw,
                        ref,
                        integrate=not ref.velocity.any(),
                    )
                    if k_lat == 0:
                        nu = cmd
                        apply(nu, t)
                    else:
                        pending.append((k + k_lat, cmd))
            if flag & _LOG:
                recorder.record(t, d)
                if obst is not None and contacts_on and obst.touching(d):
                    obstacle_contacts += 1
            if signals.signum is not None:
                interrupted = True
                break
            if prog and k >= next_update:
                prog.update(task, completed=k)
                next_update = k + 500
    except KeyboardInterrupt:
        interrupted = True
    finally:
        wall = time.perf_counter() - t_wall
        mujoco.set_mju_user_warning(saved_warning)
        if warnings and diverged is None:
            # other warnings (e.g. a full constraint buffer) are shown once, after the stepping
            sys.stderr.write(f"warning: MuJoCo: {warnings[0].strip()} ({len(warnings)}x)\n")
        if prog:
            prog.stop()
        try:
            recorder.flush()
        finally:
            if log is not None:
                log.close()
    return LoopResult(
        k, dt, wall, recorder, interrupted, diverged, None if obst is None else obstacle_contacts
    )


def _away(s: Setup, t: float, payload: np.ndarray) -> str | None:
    """Why the run must stop, if the payload left the room or is ``s.away_m`` from its commanded
    position at time t (s): the team cannot hold it (a wind beyond what it can reject)."""
    if s.room is not None and (np.any(payload < s.room[0]) or np.any(payload > s.room[1])):
        return f"the payload left the room at t = {t:.2f} s (at {np.round(payload, 2).tolist()} m)"
    dist = float(np.linalg.norm(payload - s.schedule.payload_position(t)))
    if dist > s.away_m:
        return (
            f"payload {dist:.1f} m from its reference at t = {t:.2f} s (away_m = {s.away_m:g}): "
            "the team cannot hold it"
        )
    return None


def obstacle_gate(m: mujoco.MjModel, boxes):
    """The contact gate and counter of a model's obstacle and wall boxes."""
    from aerotow.sim.obstacles import ObstacleGate

    return ObstacleGate(m, boxes)


def _divergence(m: mujoco.MjModel, d: mujoco.MjData, t: float, warnings: list[str]) -> str:
    """One line: when and what diverged (MuJoCo's warning, the degree of freedom's joint)."""
    what = "the state was reset by MuJoCo"
    for kind, label in (
        (mujoco.mjtWarning.mjWARN_BADQACC, "acceleration"),
        (mujoco.mjtWarning.mjWARN_BADQVEL, "velocity"),
        (mujoco.mjtWarning.mjWARN_BADQPOS, "position"),
    ):
        w = d.warning[kind]
        if w.number:
            dof = int(w.lastinfo)
            joint = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, int(m.dof_jntid[dof]))
            what = f"NaN, Inf or huge {label} at degree of freedom {dof} (joint {joint})"
            break
    else:
        if warnings:
            what = warnings[0].split(". ")[0]
    return f"physics diverged by t = {t:.3f} s: {what}; check forces, masses and the timestep"


def _payload_aware(s: Setup, ref: Reference, t: float, mocap: MotionCapture) -> Reference:
    """Payload-aware outer loop: shift every setpoint horizontally against the payload's offset
    and with its swing (its motion relative to the commanded motion)."""
    aware = s.payload_aware
    cmd_pos = s.schedule.commanded(np.array([t - 0.01, t, t + 0.01]))[0]
    want, want_vel = cmd_pos[1], (cmd_pos[2] - cmd_pos[0]) / 0.02
    shift = -aware.kp * (mocap.payload_pos[0] - want) + aware.kd * (mocap.payload_vel[0] - want_vel)
    shift[2] = 0.0
    norm = np.linalg.norm(shift)
    if norm > aware.limit_m:
        shift *= aware.limit_m / norm
    return ref._replace(target=ref.target + shift)


def _summary(s: Setup, loop: LoopResult, seed: int, out: Path | None = None) -> RunSummary:
    # the run's metrics are functions of the recorded series
    from aerotow.sim.metrics import hold_metrics, recoveries

    rec = loop.recorder
    sim_t = loop.steps * loop.dt
    data = {
        "scenario": s.name,
        "seed": seed,
        "interrupted": loop.interrupted,
        "diverged": loop.diverged,
        "sim_time_s": sim_t,
        "wall_time_s": loop.wall,
        "real_time_factor": sim_t / max(loop.wall, 1e-12),
        **rec.stats(),
        "holds": hold_metrics(rec.hold_acc, rec.hold_poses()),
        "recoveries": recoveries(s.disturbances.events(), rec.error_series()),
        "statics_tensions_n": s.tensions.tolist(),
    }
    if s.index.fixed and not loop.interrupted and loop.diverged is None:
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


def _load_kernels(s: Setup) -> None:
    from aerotow.control.avoidance import repulsion
    from aerotow.control.position import PIDGains, position_control

    z = np.zeros((2, 3))
    mocap_update(z, z, z.copy(), z.copy(), np.zeros(0), 0.5, 1.0)
    # the types the run passes (MuJoCo's geom ids are int32): one specialisation to load
    ids = np.zeros(1, dtype=np.int32)
    pair_contact_possible(
        z, np.zeros((2, 9)), np.zeros(2, dtype=np.int32), z.copy(), ids, ids, np.ones(2),
        np.zeros(1, dtype=bool), np.zeros(3), 0.01, 1.0, 0.1,
    )  # fmt: skip
    c3 = np.zeros(3)
    add_quadratic_drag(
        np.zeros((2, 6)), np.zeros(7), np.zeros(6), 0, 0, 1, np.zeros(1, dtype=np.int64),
        np.zeros((1, 6), dtype=np.int32), c3, c3, c3,
    )  # fmt: skip
    repulsion(z, np.ones(2), velocities=z)
    position_control(
        s.vehicle, PIDGains(), ControllerState(), z, z, np.zeros(2), Reference(z, z, z, z),
        dt=0.05, gravity=9.81,
    )  # fmt: skip


def _robot_qpos_view(d: mujoco.MjData, ix: ModelIndex) -> np.ndarray:
    """(n, 6) x y z yaw pitch roll of every robot: a view into ``d.qpos`` (the robots' joints are
    laid out one after another, as ``build_mjcf`` writes them)."""
    q0 = int(ix.robot_qpos[0, 0])
    n = len(ix.robot_qpos)
    if np.array_equal(ix.robot_qpos, q0 + np.arange(6 * n).reshape(n, 6)):
        return d.qpos[q0 : q0 + 6 * n].reshape(n, 6)
    raise AerotowError(
        "robot joints are not contiguous in qpos; the model was not built by build_mjcf"
    )
