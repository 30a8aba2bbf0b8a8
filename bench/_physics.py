"""The physics ceilings the benchmarks measure the simulator against (one copy, for bench/sim.py,
bench/startup.py and whoever else needs them).

``physics_ceiling``: ``mj_step`` alone on the run's model from the hover state, the best of several
bursts. On a shared machine a burst is slowed by whatever else runs during it, never sped up, so
the fastest burst is the closest to what the machine can do; an average of bursts mixes in the
other users' load (ten averaged 500-step bursts read 71x where the best of five 1000-step bursts
read 129x minutes apart), and a ratio to an average flatters whatever is compared with it.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from aerotow.sim.mjcf import set_robot_state
from aerotow.sim.setup import hover_inputs, pid_gains, setup

__all__ = ["hover_state", "physics_ceiling", "rollout_ceiling"]


def hover_state(sc) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The model of scenario ``sc`` and a state at its hover: robots at their targets, the hover
    inputs in ``ctrl``, ``mj_forward`` done."""
    s = setup(sc)
    d = mujoco.MjData(s.model)
    set_robot_state(d, s.index, s.targets)
    nu, _ = hover_inputs(s, pid_gains(sc))
    d.ctrl[:] = nu.ravel()
    mujoco.mj_forward(s.model, d)
    return s.model, d


def physics_ceiling(sc, bursts: int = 5, steps: int = 1000, clock=time.perf_counter) -> float:
    """Real-time factor of ``mj_step`` alone: the fastest of ``bursts`` bursts of ``steps`` steps,
    each from the hover state with the hover inputs held (open loop drifts; over 1 s the cables
    stay taut) and ground contact off, as the full stack has it while everything is in the air.

    Args:
        sc: the scenario (its model and timestep).
        bursts: bursts timed; the fastest counts.
        steps: steps per burst.
        clock: the clock (s): wall time (``time.perf_counter``), or this thread's CPU time
            (``time.thread_time``), which a loaded machine inflates far less.

    Returns:
        factor: simulated seconds per wall-clock second of the fastest burst.
    """
    m, d = hover_state(sc)
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state, spec)
    best = float("inf")
    for _ in range(bursts):
        mujoco.mj_setState(m, d, state, spec)
        mujoco.mj_forward(m, d)
        t0 = clock()
        mujoco.mj_step(m, d, nstep=steps)
        best = min(best, clock() - t0)
    return steps * m.opt.timestep / best


def rollout_ceiling(sc, n_env: int, ticks: int = 200) -> float:
    """Environment-steps per second of open-loop rollouts from the hover state (hover inputs
    held), in the batch mode's chunks of one motion-capture period, on its two threads."""
    from mujoco import rollout

    m, d = hover_state(sc)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state, spec)
    states = np.tile(state, (n_env, 1))
    ctrl = np.tile(d.ctrl, (n_env, 10, 1))
    datas = [mujoco.MjData(m) for _ in range(2)]
    t0 = time.perf_counter()
    for _ in range(ticks):
        out, _ = rollout.rollout(m, datas, states, ctrl, nstep=10, persistent_pool=True)
        states = out[:, -1, :]
    return n_env * 10 * ticks / (time.perf_counter() - t0)
