"""Benchmark: simulator speed with the whole control stack in the loop.

1. Single environment, ``hover`` (10 s): real-time factor of ``aerotow.sim.runner.run`` (events at
   the real rates, MuJoCo stepping ``nstep`` at a time, attitude loop as actuators, recording),
   with numba's compiled kernels (what a run of 30 s or more uses), and with their pure-Python
   twins (``single_twins_real_time_factor``: what a shorter run uses, as it then need not load
   numba; the same numbers, slower per event).
2. Batch: ``aerotow.sim.batch.run_batch`` over many environments with ``mujoco.rollout`` threads:
   robot-steps per second.
Baseline for both, in the same run: one ``mj_step`` at a time from Python, with the motion
capture, the controller and the attitude law computed per robot in Python at every step.
Ceilings, in the same run: ``mj_step`` alone on the same model from the hover state (no control,
no Python between steps, ground contact off as in the air; the fastest of several 1 s bursts,
``bench/_physics.py``), single and in open-loop rollouts on the same threads; the full stack can
only approach them. Also: the full stack with a 2 ms step
(``physics.timestep: 0.002``).

    python bench/sim.py [--duration 10] [--envs 256]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from aerotow.control.position import ControllerState, PIDGains, Reference, position_control
from aerotow.sim.batch import run_batch
from aerotow.sim.mjcf import set_robot_state
from aerotow.sim.runner import run
from aerotow.sim.scenario import load_scenario
from aerotow.sim.setup import setup

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _physics import physics_ceiling, rollout_ceiling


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
                    Reference(s.targets[i : i + 1], feedforward=s.feedforward[i : i + 1]),
                    dt=0.05,
                    gravity=s.team.gravity,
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
    run(sc, None, progress=False, duration=1.0, compiled=True)  # warm up
    best = max(
        run(
            sc, None, progress=False, duration=args.duration, compiled=True
        ).summary.real_time_factor
        for _ in range(3)
    )
    twins = max(
        run(
            sc, None, progress=False, duration=args.duration, compiled=False
        ).summary.real_time_factor
        for _ in range(3)
    )
    physics = max(physics_ceiling(sc) for _ in range(3))
    cpu, cpu_physics = _cpu_share(sc, args.duration)
    base = baseline(sc, min(args.duration, 5.0))
    fast = sc.model_copy(update={"physics": sc.physics.model_copy(update={"timestep": 0.002})})
    run(fast, None, progress=False, duration=1.0, compiled=True)
    best_2ms = max(
        run(
            fast, None, progress=False, duration=args.duration, compiled=True
        ).summary.real_time_factor
        for _ in range(3)
    )
    n = setup(sc).team.n
    batch = max(
        (run_batch(sc, args.envs, 2.0) for _ in range(2)), key=lambda r: r.robot_steps_per_s
    )
    batch_physics = max(rollout_ceiling(sc, args.envs) for _ in range(2))
    base_rsps = base * n / 1e-3  # robot-steps per second of the plain loop
    result = {
        "single_real_time_factor": best,
        "single_twins_real_time_factor": twins,
        "baseline_real_time_factor": base,
        "single_ratio": best / base,
        "physics_only_real_time_factor": physics,
        "single_share_of_physics_only": best / physics,
        "single_cpu_real_time_factor": cpu,
        "physics_only_cpu_real_time_factor": cpu_physics,
        "single_cpu_share_of_physics_only": cpu / cpu_physics,
        "single_real_time_factor_2ms": best_2ms,
        "batch_envs": args.envs,
        "batch_robot_steps_per_s": batch.robot_steps_per_s,
        "batch_physics_only_robot_steps_per_s": batch_physics * n,
        "baseline_robot_steps_per_s": base_rsps,
        "batch_ratio": batch.robot_steps_per_s / base_rsps,
    }
    print("simulator, hover scenario (3 robots + payload, 1 ms implicitfast steps)")
    print(f"  single environment, full stack : {best:7.1f}x real time")
    print(f"  the same, Python twins (< 30 s): {twins:7.1f}x real time")
    print(f"  plain per-step Python baseline : {base:7.1f}x real time  (ratio {best / base:.1f}x)")
    print(
        f"  mj_step alone (ceiling)        : {physics:7.1f}x real time  "
        f"(full stack reaches {100 * best / physics:.0f}%)"
    )
    print(
        f"  in CPU time (this thread's)    : {cpu:7.1f}x, mj_step alone {cpu_physics:.1f}x "
        f"(full stack reaches {100 * cpu / cpu_physics:.0f}%)"
    )
    print(f"  full stack, 2 ms steps         : {best_2ms:7.1f}x real time")
    rsps = batch.robot_steps_per_s
    print(
        f"  batch, {args.envs} environments      : {rsps:.3g} robot-steps/s "
        f"(baseline {base_rsps:.3g}, ratio {rsps / base_rsps:.1f}x; open-loop rollouts alone "
        f"{batch_physics * n:.3g})"
    )
    print(json.dumps(result))


def _cpu_share(sc, duration: float, tries: int = 3) -> tuple[float, float]:
    """The full stack and ``mj_step`` alone in this thread's CPU time, which a loaded machine
    inflates far less than wall time: simulated seconds per CPU second of a run of ``duration``
    less a run of one log period (the same set-up, kernels loaded, log written: the difference
    is the stepping and the log's writing), each the fastest of ``tries``; and the ceiling on the
    same clock."""
    short = 1.0 / sc.rates.log_hz
    cpu = {short: float("inf"), duration: float("inf")}
    with tempfile.TemporaryDirectory() as tmp:
        run(sc, Path(tmp) / "warm", progress=False, duration=short, compiled=True)  # log's 1st use
        for k in range(tries):
            for dur in (short, duration):
                c0 = time.thread_time()
                run(sc, Path(tmp) / f"{k}-{dur}", progress=False, duration=dur, compiled=True)
                cpu[dur] = min(cpu[dur], time.thread_time() - c0)
    # the fastest of each, then the difference (the difference of one try's pair is noisier)
    rtf = (duration - short) / (cpu[duration] - cpu[short])
    ceiling = max(physics_ceiling(sc, clock=time.thread_time) for _ in range(3))
    return rtf, ceiling


if __name__ == "__main__":
    main()
