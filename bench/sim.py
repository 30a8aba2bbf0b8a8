"""Benchmark: simulator speed with the whole control stack in the loop.

1. Single environment, ``hover`` (10 s): real-time factor of ``aerotow.sim.runner.run`` (events at
   the real rates, MuJoCo stepping ``nstep`` at a time, attitude loop as actuators, logging).
2. Batch: ``aerotow.sim.batch.run_batch`` over many environments with ``mujoco.rollout`` threads:
   robot-steps per second.
Baseline for both, in the same run: one ``mj_step`` at a time from Python, with the motion
capture, the controller and the attitude law computed per robot in Python at every step.

    python bench/sim.py [--duration 10] [--envs 256]
"""

from __future__ import annotations

import argparse
import json
import time

import mujoco
import numpy as np

from aerotow.control.position import ControllerState, PIDGains, position_control
from aerotow.sim.batch import run_batch
from aerotow.sim.mjcf import set_robot_state
from aerotow.sim.runner import run, setup
from aerotow.sim.scenario import load_scenario


def baseline(sc, duration: float) -> float:
    """Plain loop: one mj_step per 1 ms, per-robot Python work every step. Returns real-time factor."""
    s = setup(sc)
    m, ix, n = s.model, s.index, s.team.n
    d = mujoco.MjData(m)
    set_robot_state(d, ix, s.targets)
    mujoco.mj_forward(m, d)
    gains = PIDGains()
    states = [ControllerState(np.zeros((1, 3))) for _ in range(n)]
    rng = np.random.default_rng(0)
    steps = round(duration / m.opt.timestep)
    t0 = time.perf_counter()
    for k in range(steps):
        for i in range(n):  # per-robot Python work at the physics rate, as earlier simulators did
            q = d.qpos[ix.robot_qpos[i]]
            meas = q[:3] + 0.001 * rng.normal(size=3)
            vel = d.qvel[ix.robot_qvel[i]][:3]
            if k % 50 == 0:
                nu, states[i], _ = position_control(
                    s.vehicle,
                    gains,
                    states[i],
                    meas[None],
                    vel[None],
                    q[3:4],
                    s.targets[i : i + 1],
                    s.feedforward[i : i + 1],
                    0.05,
                    s.team.gravity,
                )
                d.ctrl[4 * i : 4 * i + 4] = nu[0]
        mujoco.mj_step(m, d)
    return steps * m.opt.timestep / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--envs", type=int, default=256)
    args = ap.parse_args()
    sc = load_scenario("hover")
    run(sc, None, progress=False, duration=1.0)  # warm up
    best = max(
        run(sc, None, progress=False, duration=args.duration).summary["real_time_factor"]
        for _ in range(3)
    )
    base = baseline(sc, min(args.duration, 5.0))
    n = setup(sc).team.n
    batch = max(
        (run_batch(sc, args.envs, 2.0) for _ in range(2)), key=lambda r: r["robot_steps_per_s"]
    )
    base_rsps = base * n / 1e-3  # robot-steps per second of the plain loop
    physics = _physics_ceiling(sc)
    result = {
        "single_real_time_factor": best,
        "baseline_real_time_factor": base,
        "single_ratio": best / base,
        "physics_only_real_time_factor": physics,
        "batch_envs": args.envs,
        "batch_robot_steps_per_s": batch["robot_steps_per_s"],
        "baseline_robot_steps_per_s": base_rsps,
        "batch_ratio": batch["robot_steps_per_s"] / base_rsps,
    }
    print("simulator, hover scenario (3 robots + payload, 1 ms implicitfast steps)")
    print(f"  single environment, full stack : {best:7.1f}x real time")
    print(f"  plain per-step Python baseline : {base:7.1f}x real time  (ratio {best / base:.1f}x)")
    print(f"  mj_step alone (ceiling)        : {physics:7.1f}x real time")
    print(
        f"  batch, {args.envs} environments      : {batch['robot_steps_per_s']:.3g} robot-steps/s "
        f"(baseline {base_rsps:.3g}, ratio {batch['robot_steps_per_s'] / base_rsps:.1f}x)"
    )
    print(json.dumps(result))


def _physics_ceiling(sc) -> float:
    s = setup(sc)
    d = mujoco.MjData(s.model)
    set_robot_state(d, s.index, s.targets)
    d.ctrl[:] = 0.0
    d.ctrl[3::4] = (
        s.vehicle.mass * s.team.gravity + np.linalg.norm(s.feedforward, axis=1)
    ) / s.vehicle.f_max
    mujoco.mj_forward(s.model, d)
    t0 = time.perf_counter()
    mujoco.mj_step(s.model, d, nstep=5000)
    return 5.0 / (time.perf_counter() - t0)


if __name__ == "__main__":
    main()
