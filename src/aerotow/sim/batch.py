"""Many copies of one scenario at once.

``run_batch``: many copies of one scenario stepped together with ``mujoco.rollout`` (threads in
C), closed loop. Each environment has its own motion-capture noise. Physics runs in rollouts of one
motion-capture period (open loop inside, the attitude loop being actuators); between them the
estimates and, at the command rate, the controller are updated for all environments at once (one
vectorised call over environments x robots), with collision avoidance per team. The rates, noise
and zero-order hold are as in ``runner``; scenarios with what this mode does not simulate
(schedules, faults, pushes, wind, latency, the payload-aware loop) are refused, naming the fields.

Any list of scenarios (seeds, parameters, other teams), each a full ``runner.run`` with every
feature, is a campaign: ``aerotow.campaign.run`` (Dask workers).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from mujoco import rollout

from aerotow.control.position import ControllerState, Reference
from aerotow.errors import AerotowError
from aerotow.sim._estimate_kernel import mocap_update
from aerotow.sim.closed_loop import ClosedLoop
from aerotow.sim.mjcf import quadratic_drag_wrench
from aerotow.sim.scenario import Scenario, as_scenario
from aerotow.sim.sensors import velocity_filter
from aerotow.sim.setup import setup, start_state

_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS


@dataclass(frozen=True)
class BatchResult:
    """What ``run_batch`` measured and where every copy ended.

    Attributes:
        n_env: number of copies (environments) stepped.
        sim_time_s: simulated time of each copy, s.
        wall_time_s: wall-clock time of the stepping (set-up excluded), s.
        robot_steps_per_s: physics steps per wall-clock second, summed over robots and copies.
        env_steps_per_s: physics steps per wall-clock second, summed over copies.
        payload_positions: (n_env, 3) final payload centre-of-mass positions, world frame, m.
        v0: the offset of qvel in MuJoCo's full-physics state vector (for reading states).
    """

    n_env: int
    sim_time_s: float
    wall_time_s: float
    robot_steps_per_s: float
    env_steps_per_s: float
    payload_positions: np.ndarray
    v0: int

    def to_dict(self) -> dict[str, Any]:
        """JSON types: the same keys, ``payload_positions`` as nested lists."""
        return {
            "n_env": self.n_env,
            "sim_time_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s,
            "robot_steps_per_s": self.robot_steps_per_s,
            "env_steps_per_s": self.env_steps_per_s,
            "payload_positions": self.payload_positions.tolist(),
            "v0": self.v0,
        }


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
    """Fields of ``sc`` that lock-step batch mode does not simulate (a campaign does)."""
    dt = sc.physics.timestep
    ks = sc.rates.steps(dt)
    checks = {
        "robots_fixed": sc.robots_fixed,
        "start": sc.start != "configuration",
        "plan": bool(sc.plan),
        "land": sc.land,
        "faults": bool(sc.faults),
        "disturbances": bool(sc.disturbances),
        "wind": any(sc.wind.force) or sc.wind.gust_std > 0,
        "rates.latency_s": sc.rates.latency_s > 0,
        "rates.command_hz": ks.command % ks.mocap != 0,
        "control.payload_aware": sc.control.payload_aware.enabled,
        "payload_offset": any(sc.payload_offset),
        "trajectory": sc.trajectory is not None,
        "obstacles": bool(sc.obstacles),
        "room": sc.room is not None,
    }
    return [name for name, bad in checks.items() if bad]


def run_batch(
    sc: Scenario | str | Path, n_env: int, duration: float, nthread: int = 2, seed: int = 0
) -> BatchResult:
    """Simulate many copies of one scenario in lock step with ``mujoco.rollout``.

    Every copy holds the scenario's configuration, closed loop (motion-capture noise of its own,
    collision avoidance, the PID at the command rate): the throughput mode. Scenarios that need
    more (schedules, faults, pushes, wind, latency, the payload-aware loop, obstacles, a planned
    trajectory) are refused: run a campaign (``aerotow.campaign``) instead.

    Args:
        sc: a ``Scenario``, a built-in scenario's name or a scenario YAML file (as
            ``aerotow.sim.run`` takes).
        n_env: number of copies (environments), at least 1.
        duration: simulated time, s (whole motion-capture periods).
        nthread: threads of the rollout.
        seed: seed of the motion-capture noise of every copy.

    Returns:
        The throughput (physics steps per wall-clock second, over robots or environments) and
        every copy's final payload position, (n_env, 3), m.

    Raises:
        AerotowError: a scenario with fields this mode does not simulate (named), or
            ``n_env < 1``.
    """
    sc = as_scenario(sc)
    unsupported = _lockstep_unsupported(sc)
    if unsupported:
        raise AerotowError(
            f"{', '.join(unsupported)}: not simulated in lock-step batch mode (run_batch); "
            "a campaign (aerotow.campaign) runs every feature"
        )
    if n_env < 1:
        raise AerotowError(f"n_env = {n_env}: must be at least 1")
    s = setup(sc)
    m, ix, n = s.model, s.index, s.team.n
    d = mujoco.MjData(m)
    nu0, cstate = start_state(s, d)
    state = np.empty(mujoco.mj_stateSize(m, _SPEC))
    mujoco.mj_getState(m, d, state, _SPEC)
    states = np.tile(state, (n_env, 1))
    (q0, _), (v0, _) = _offsets(m)
    dt = m.opt.timestep
    k_mocap, k_cmd = s.steps.mocap, s.steps.command
    per_cmd = max(1, k_cmd // k_mocap)
    loop = ClosedLoop(s.vehicle, s.gains, s.team.gravity, s.team.radii, s.avoidance, k_cmd * dt)
    rng = np.random.default_rng(seed)
    sigma = np.array([sc.noise.position_m] * 3 + [sc.noise.attitude_rad])
    targets = np.tile(s.targets, (n_env, 1))
    ff = np.tile(s.feedforward, (n_env, 1))
    reference = Reference(targets, feedforward=ff)
    nu = np.tile(nu0, (n_env, 1))
    cstate = ControllerState(np.tile(cstate.integral, (n_env, 1)))
    # the motion-capture estimate of every robot of every environment, filtered as in ``run``
    meas, est_vel, yaw = targets.copy(), np.zeros_like(targets), np.zeros(n_env * n)
    a, c_v = velocity_filter(k_mocap * dt, s.velocity_tau_s)
    datas = [mujoco.MjData(m) for _ in range(nthread)]
    ticks = round(duration / (k_mocap * dt))
    qpos_cols = q0 + ix.robot_qpos
    # quadratic drag, held over each motion-capture period as in ``run``: xfrc_applied is then
    # part of the rollout's controls
    drag = ix.has_quadratic_drag
    spec = mujoco.mjtState.mjSTATE_CTRL | (mujoco.mjtState.mjSTATE_XFRC_APPLIED if drag else 0)
    bodies = np.concatenate([[ix.payload_body], ix.robot_body])
    (_, v1) = _offsets(m)[1]
    t0 = time.perf_counter()
    for tick in range(ticks):
        ctrl = nu.reshape(n_env, 1, n * 4)
        if drag:
            xfrc = np.zeros((n_env, m.nbody, 6))
            xfrc[:, bodies] = quadratic_drag_wrench(states[:, q0 : q0 + m.nq], states[:, v0:v1], ix)
            ctrl = np.concatenate([ctrl, xfrc.reshape(n_env, 1, -1)], axis=2)
        ctrl = np.repeat(ctrl, k_mocap, axis=1)
        out, _ = rollout.rollout(
            m, datas, states, ctrl, control_spec=spec, nstep=k_mocap, persistent_pool=True
        )
        states = out[:, -1, :]
        robot = states[:, qpos_cols].reshape(-1, 6)  # (n_env n, 6): x y z yaw pitch roll
        noise = rng.standard_normal((n_env * n, 4)) * sigma
        mocap_update(robot, noise, meas, est_vel, yaw, a, c_v)
        if (tick + 1) % per_cmd == 0:
            nu, cstate = loop.command(cstate, meas, est_vel, yaw, reference)
    wall = time.perf_counter() - t0
    steps = ticks * k_mocap
    return BatchResult(
        n_env=n_env,
        sim_time_s=steps * dt,
        wall_time_s=wall,
        robot_steps_per_s=n_env * n * steps / wall,
        env_steps_per_s=n_env * steps / wall,
        payload_positions=states[:, q0 + ix.payload_qpos : q0 + ix.payload_qpos + 3],
        v0=int(v0),
    )
