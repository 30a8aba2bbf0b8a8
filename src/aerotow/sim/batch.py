"""Many runs at once, two ways.

``run_batch``: many copies of one scenario stepped together with ``mujoco.rollout`` (threads in
C), closed loop. Each environment has its own motion-capture noise. Physics runs in rollouts of one
motion-capture period (open loop inside, the attitude loop being actuators); between them the
estimates and, at the command rate, the controller are updated for all environments at once (one
vectorised call over environments x robots), with collision avoidance per team. The rates, noise
and zero-order hold are as in ``runner``; scenarios with what this mode does not simulate
(schedules, faults, pushes, wind, latency, the payload-aware loop) are refused, naming the fields.

``run_many``: any list of scenarios (seeds, parameters, other teams), each a full ``runner.run``
with every feature and its own log and summary, spread over worker processes (each run at the
single-run speed; a worker's start costs about a second).
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import active_children, get_context
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout
from rich.progress import Progress

from aerotow.control.avoidance import repulsion
from aerotow.control.position import ControllerState, position_control
from aerotow.errors import AerotowError
from aerotow.sim._estimate_kernel import mocap_update
from aerotow.sim.mjcf import set_robot_state
from aerotow.sim.runner import hover_inputs, pid_gains, run, setup, velocity_filter
from aerotow.sim.scenario import Scenario

_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS


def _offsets(model):
    """Offsets of qpos and qvel inside a full-physics state vector."""
    off, out = 0, {}
    for flag in (
        mujoco.mjtState.mjSTATE_TIME,
        mujoco.mjtState.mjSTATE_QPOS,
        mujoco.mjtState.mjSTATE_QVEL,
    ):
        size = mujoco.mj_stateSize(model, flag)
        out[flag] = (off, off + size)
        off += size
    return out[mujoco.mjtState.mjSTATE_QPOS], out[mujoco.mjtState.mjSTATE_QVEL]


def _lockstep_unsupported(sc: Scenario) -> list[str]:
    """Fields of ``sc`` that lock-step batch mode does not simulate (``run_many`` does)."""
    dt = sc.physics.timestep
    k_mocap = round(1 / (sc.rates.mocap_hz * dt))
    checks = {
        "robots_fixed": sc.robots_fixed,
        "start": sc.start != "configuration",
        "plan": bool(sc.plan),
        "land": sc.land,
        "faults": bool(sc.faults),
        "disturbances": bool(sc.disturbances),
        "wind": any(sc.wind.force) or sc.wind.gust_std > 0,
        "rates.latency_s": sc.rates.latency_s > 0,
        "rates.command_hz": round(1 / (sc.rates.command_hz * dt)) % k_mocap != 0,
        "control.payload_aware": sc.control.payload_aware.enabled,
        "payload_offset": any(sc.payload_offset),
        "trajectory": sc.trajectory is not None,
        "obstacles": bool(sc.obstacles),
        "room": sc.room is not None,
    }
    return [name for name, bad in checks.items() if bad]


def run_batch(sc: Scenario, n_env: int, duration: float, nthread: int = 2, seed: int = 0) -> dict:
    """Simulate ``n_env`` copies of ``sc`` (the team holding its configuration, with motion-capture
    noise, collision avoidance, the 20 Hz PID) for ``duration`` s. Returns final payload positions
    (n_env, 3), robot-steps per second and the wall time. Scenarios that need more (schedules,
    faults, pushes, wind, latency, the payload-aware loop) are refused: use ``run_many``."""
    unsupported = _lockstep_unsupported(sc)
    if unsupported:
        raise AerotowError(
            f"{', '.join(unsupported)}: not simulated in lock-step batch mode (run_batch); "
            "run_many runs every feature"
        )
    if n_env < 1:
        raise AerotowError(f"n_env = {n_env}: must be at least 1")
    s = setup(sc)
    m, ix, n = s.model, s.index, s.team.n
    d = mujoco.MjData(m)
    set_robot_state(d, ix, s.targets)
    mujoco.mj_forward(m, d)
    state = np.empty(mujoco.mj_stateSize(m, _SPEC))
    mujoco.mj_getState(m, d, state, _SPEC)
    states = np.tile(state, (n_env, 1))
    (q0, _), (v0, _) = _offsets(m)
    dt = m.opt.timestep
    k_mocap = max(1, round(1 / (sc.rates.mocap_hz * dt)))
    k_cmd = max(1, round(1 / (sc.rates.command_hz * dt)))
    per_cmd = max(1, k_cmd // k_mocap)
    gains = pid_gains(sc)
    rng = np.random.default_rng(seed)
    sigma = np.array([sc.noise.position_m] * 3 + [sc.noise.attitude_rad])
    targets = np.tile(s.targets, (n_env, 1))
    ff = np.tile(s.feedforward, (n_env, 1))
    nu0, cstate = hover_inputs(s, gains)
    nu = np.tile(nu0, (n_env, 1))
    cstate = ControllerState(np.tile(cstate.integral, (n_env, 1)))
    # the motion-capture estimate of every robot of every environment, filtered as in ``run``
    meas, est_vel, yaw = targets.copy(), np.zeros_like(targets), np.zeros(n_env * n)
    a, c_v = velocity_filter(k_mocap * dt)
    datas = [mujoco.MjData(m) for _ in range(nthread)]
    ticks = round(duration / (k_mocap * dt))
    qpos_cols = q0 + ix.robot_qpos
    t0 = time.perf_counter()
    for tick in range(ticks):
        ctrl = np.repeat(nu.reshape(n_env, 1, n * 4), k_mocap, axis=1)
        out, _ = rollout.rollout(m, datas, states, ctrl, nstep=k_mocap, persistent_pool=True)
        states = out[:, -1, :]
        robot = states[:, qpos_cols].reshape(-1, 6)  # (n_env n, 6): x y z yaw pitch roll
        noise = rng.standard_normal((n_env * n, 4)) * sigma
        mocap_update(robot, noise, meas, est_vel, yaw, a, c_v)
        if (tick + 1) % per_cmd == 0:
            extra = None
            if sc.avoidance.enabled:
                extra = np.concatenate(
                    [
                        repulsion(p, s.team.radii, sc.avoidance.influence_m, sc.avoidance.gain, v)
                        for p, v in zip(
                            meas.reshape(n_env, n, 3), est_vel.reshape(n_env, n, 3), strict=True
                        )
                    ]
                )
            nu, cstate, _ = position_control(
                s.vehicle,
                gains,
                cstate,
                meas,
                est_vel,
                yaw,
                targets,
                ff,
                k_cmd * dt,
                s.team.gravity,
                extra,
            )
    wall = time.perf_counter() - t0
    steps = ticks * k_mocap
    return {
        "n_env": n_env,
        "sim_time_s": steps * dt,
        "wall_time_s": wall,
        "robot_steps_per_s": n_env * n * steps / wall,
        "env_steps_per_s": n_env * steps / wall,
        "payload_positions": states[:, q0 + ix.payload_qpos : q0 + ix.payload_qpos + 3],
        "v0": v0,
    }


# Per worker process (never in the parent): Ctrl-C interrupts the run in progress once (it keeps
# its log, as a single run does) and the worker skips the runs queued after it.
_stop = False
_running = False


def _worker_init() -> None:
    signal.signal(signal.SIGINT, _on_interrupt)


def _on_interrupt(signum, frame) -> None:
    global _stop
    first = not _stop
    _stop = True
    if _running and first:
        raise KeyboardInterrupt


def _run_one(sc: Scenario, out: Path | None, duration: float | None) -> dict | None:
    global _running
    if _stop:
        return None
    _running = True
    try:
        return run(sc, out, progress=False, duration=duration).summary
    except KeyboardInterrupt:
        return None
    finally:
        _running = False


def run_many(
    scenarios: Sequence[Scenario],
    outs: Sequence[Path | None] | None = None,
    workers: int | None = None,
    duration: float | None = None,
    progress: bool = True,
) -> list[dict | None]:
    """Run every scenario (in worker processes) and return their summaries in order.

    outs: one folder per scenario for its log.parquet and summary.json (None: no files).
    workers: processes (default: the CPU count). duration: s, overrides each scenario's. On
    Ctrl-C the runs in progress stop (keeping their logs so far, summaries marked interrupted),
    queued runs are dropped, and the summaries of the runs that finished are returned (``None``
    for the others).
    """
    if workers is None:
        workers = os.cpu_count() or 1
    if workers < 1:
        raise AerotowError(f"workers = {workers}: must be at least 1")
    dirs = list(outs) if outs is not None else [None] * len(scenarios)
    if len(dirs) != len(scenarios):
        raise AerotowError(f"outs: {len(dirs)} folders for {len(scenarios)} scenarios")
    results: list[dict | None] = [None] * len(scenarios)
    prog = Progress(transient=True) if progress else None
    task = prog.add_task("runs", total=len(scenarios)) if prog else None
    # spawn, not fork: the parent may hold threads (numba, BLAS, rollout pools); the workers are
    # the parent's children, so an interrupt of the parent alone can be passed on to them
    pool = ProcessPoolExecutor(
        max(1, min(workers, len(scenarios))),
        mp_context=get_context("spawn"),
        initializer=_worker_init,
    )
    futures = {pool.submit(_run_one, sc, dirs[k], duration): k for k, sc in enumerate(scenarios)}
    try:
        if prog:
            prog.start()
        pending = set(futures)
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                results[futures[fut]] = fut.result()
                if prog:
                    prog.advance(task)
    except KeyboardInterrupt:
        for fut in futures:
            fut.cancel()
        for child in active_children():  # a Ctrl-C at a terminal reached them already
            if child.pid is not None:
                os.kill(child.pid, signal.SIGINT)
        # the runs in progress close their logs; what finished before the interrupt is kept
        for fut, k in futures.items():
            if not fut.cancelled():
                try:
                    results[k] = fut.result()
                except (KeyboardInterrupt, BrokenProcessPool):
                    results[k] = None
    finally:
        if prog:
            prog.stop()
        pool.shutdown(wait=True, cancel_futures=True)
    return results
