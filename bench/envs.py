"""Benchmark: the learning environments' throughput, physics steps x robots per second.

``gymnasium.make_vec("aerotow/Hover-v0", num_envs=N, vectorization_mode="vector_entry_point")``
steps N teams in lock-step (``mujoco.rollout`` in lanes of teams on their own threads; the
motion capture, controller, command link, pushes, gusts and drag in between, observations,
rewards, endings and autoreset), zero residual actions. Baseline, on the same model in the
same run: one ``mj_step`` loop from Python (``mj_step(m, d)`` once per 1 ms step, hover inputs
held, nothing else: the cheapest single-environment loop there is). The two are measured
interleaved, several rounds, and the machine's load average is printed (a shared machine:
compare ratios, not rates).
Per CPU second too (``time.process_time``, all threads): the two threads of a shared machine may
get less than two cores, which the wall-clock ratio then hides. Also the single environment
(``gym.make``), and rotorpy's batched ``QuadrotorEnv`` where it installs (one vehicle per
environment, no cables, 10 ms steps) and crazyflow's ``Sim`` (JAX, no cables, 500 Hz), where
they install, compared in simulated robot-seconds per second.

    python bench/envs.py [--envs 4 16 64] [--rounds 3] [--seconds 2] [--nthread 2]
"""

from __future__ import annotations

import argparse
import json
import os
import time

import gymnasium as gym
import mujoco
import numpy as np

import aerotow.envs
from aerotow.envs.core import hover_scenario
from aerotow.sim.lockstep import Lockstep
from aerotow.sim.setup import setup


def mj_step_loop(seconds: float) -> tuple[float, float]:
    """Robot-steps per second of one mj_step loop on Hover-v0's model, hover inputs held, per
    wall-clock second and per CPU second."""
    s = setup(hover_scenario())
    ls = Lockstep(s, 1, nthread=1)
    m = s.model
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, ls.state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    d.ctrl[:] = ls.nu0.ravel()
    mujoco.mj_forward(m, d)
    steps = max(100, round(seconds / m.opt.timestep))
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        mujoco.mj_step(m, d)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return steps * s.team.n / wall, steps * s.team.n / cpu


def vector_env(n_env: int, seconds: float, nthread: int = 2) -> tuple[float, float, float]:
    """Robot-steps (physics steps x robots) per wall-clock second and per CPU second (all the
    process's threads) of the vector environment, N teams in ``nthread`` lanes; and per second
    of the critical path on free cores (a projection from the measured CPU times: the work
    outside the lanes, then the slowest lane plus the other lanes' Python work, which the GIL
    may serialise with it; the physics of the lanes overlaps)."""
    envs = gym.make_vec(
        aerotow.envs.HOVER_ID, num_envs=n_env, vectorization_mode="vector_entry_point",
        nthread=nthread,
    )  # fmt: skip
    core = envs.unwrapped.core
    envs.reset(seed=0)
    a = np.zeros(envs.action_space.shape, dtype=np.float32)
    envs.step(a)  # warm: kernels, thread pool
    steps = max(2, round(seconds / core.dt_cmd))
    core.ls.timing = True  # the lanes' thread clocks (a few microseconds per rollout call)
    lanes0 = core.ls.lane_cpu()
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        envs.step(a)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    lanes = core.ls.lane_cpu() - lanes0  # (lanes, 2): CPU s, of which physics
    python = lanes[:, 0] - lanes[:, 1]
    serial = max(cpu - lanes[:, 0].sum(), 0.0)
    critical = serial + max(lanes[i, 0] + python.sum() - python[i] for i in range(len(lanes)))
    work = n_env * steps * core.physics_steps_per_action * core.n
    return work / wall, work / cpu, work / critical


def single_env(seconds: float) -> float:
    env = gym.make(aerotow.envs.HOVER_ID)
    env.reset(seed=0)
    u = env.unwrapped
    a = np.zeros(env.action_space.shape, dtype=np.float32)
    steps = max(2, round(seconds / u.dt))
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, te, tr, _ = env.step(a)
        if te or tr:
            env.reset()
    return steps * u.physics_steps_per_action * u.n_robots / (time.perf_counter() - t0)


def rotorpy_env(n_env: int, seconds: float) -> float | None:
    """Simulated robot-seconds per second of rotorpy's batched ``QuadrotorEnv`` (one Crazyflie per
    environment, no cables, 100 Hz steps, torch on two threads), or None where it does not
    import (it needs torch, torchdiffeq and roma)."""
    try:
        import torch
        from rotorpy.learning.quadrotor_environments import QuadrotorEnv
        from rotorpy.vehicles.crazyflie_params import quad_params
    except Exception:  # not installed here (or its imports fail)
        return None
    torch.set_num_threads(2)
    init = {"x": np.zeros((n_env, 3)), "v": np.zeros((n_env, 3)),
            "q": np.tile([0.0, 0.0, 0.0, 1.0], (n_env, 1)), "w": np.zeros((n_env, 3)),
            "wind": np.zeros((n_env, 3)), "rotor_speeds": np.full((n_env, 4), 1788.53)}  # fmt: skip
    init = {k: torch.tensor(v, dtype=torch.float64) for k, v in init.items()}
    env = QuadrotorEnv(n_env, init, control_mode="cmd_motor_speeds", quad_params=quad_params)
    env.reset()
    a = np.zeros(env.action_space.shape, dtype=np.float32)
    env.step(a)
    steps = max(2, round(min(seconds, 0.3) / env.t_step))
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(a)
    return n_env * steps * env.t_step / (time.perf_counter() - t0)


_CRAZYFLOW = """
import json, sys, time
import numpy as np
from crazyflow.sim import Sim
n_worlds, seconds = int(sys.argv[1]), float(sys.argv[2])
sim = Sim(n_worlds=n_worlds, n_drones=3)
sim.reset()
sim.step(10)  # compiles
np.asarray(sim.data.states.pos)
steps = max(10, round(min(seconds, 1.0) * sim.freq))
t0 = time.perf_counter()
sim.step(steps)
np.asarray(sim.data.states.pos)  # waits for the device
print(json.dumps(n_worlds * 3 * steps / sim.freq / (time.perf_counter() - t0)))
"""


def crazyflow_sim(n_worlds: int, seconds: float) -> float | None:
    """Simulated robot-seconds per second of crazyflow's ``Sim`` (JAX; three drones per world, no
    cables, 500 Hz steps, compiled before the timing), or None where it does not run. In a child
    process: crazyflow needs ``SCIPY_ARRAY_API=1`` before scipy is imported."""
    import subprocess
    import sys

    env = dict(os.environ, SCIPY_ARRAY_API="1")
    r = subprocess.run(
        [sys.executable, "-c", _CRAZYFLOW, str(n_worlds), str(seconds)],
        capture_output=True,
        text=True,
        env=env,
    )
    if r.returncode != 0:
        return None
    return float(r.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", type=int, nargs="+", default=[4, 16, 64])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated seconds per timing")
    ap.add_argument("--nthread", type=int, default=2, help="lanes (threads) of the vector env")
    args = ap.parse_args()
    vector_env(2, 0.2, args.nthread)  # warm up (numba caches, imports)
    base, vec, single = [], {n: [] for n in args.envs}, []
    paired: dict[int, list[float]] = {n: [] for n in args.envs}  # each try / the loop right after
    load = [os.getloadavg()[0]]
    for _ in range(args.rounds):
        base.append(mj_step_loop(args.seconds))
        for n in args.envs:
            vec[n].append(vector_env(n, args.seconds, args.nthread))
            base.append(mj_step_loop(args.seconds))
            paired[n].append(vec[n][-1][0] / base[-1][0])
        single.append(single_env(args.seconds))
        load.append(os.getloadavg()[0])
    base = np.array(base)
    b, b_cpu = float(np.median(base[:, 0])), float(np.median(base[:, 1]))
    med = {n: np.median(np.array(v), axis=0) for n, v in vec.items()}
    out = {
        "load_average_1min": [round(x, 2) for x in load],
        "cpus": os.cpu_count(),
        "mj_step_loop_robot_steps_per_s": b,
        "mj_step_loop_robot_steps_per_cpu_s": b_cpu,
        # CPU seconds per wall second of the loop: the share of a core the machine gave it
        "mj_step_loop_cores_used": b / b_cpu,
        "vector_env_nthread": args.nthread,
        "single_env_robot_steps_per_s": float(np.median(single)),
        "single_env_ratio": float(np.median(single)) / b,
        "vector_env_robot_steps_per_s": {n: float(v[0]) for n, v in med.items()},
        "vector_env_ratio": {n: float(v[0]) / b for n, v in med.items()},
        "vector_env_robot_steps_per_cpu_s": {n: float(v[1]) for n, v in med.items()},
        "vector_env_ratio_per_cpu_s": {n: float(v[1]) / b_cpu for n, v in med.items()},
        # a projection, not a measurement: the vector environment on free cores (its critical
        # path from the lanes' CPU times) against the loop on a free core (its per CPU rate)
        "vector_env_cores_projected": {n: float(v[2] / v[1]) for n, v in med.items()},
        "vector_env_ratio_projected_free_cores": {n: float(v[2]) / b_cpu for n, v in med.items()},
        # CPU seconds per wall second: how many cores the rollout threads got
        "vector_env_cores_used": {n: float(v[0] / v[1]) for n, v in med.items()},
        # the fastest try of each against the fastest loop: a shared VM's noise (the same loop
        # reads 0.3-0.5 M robot-steps/s from one second to the next here) slows tries, never
        # speeds them up, so the best of each is the fairest pair, and the hardest for the env
        "mj_step_loop_best_robot_steps_per_s": float(base[:, 0].max()),
        # each try against the loop timed right after it (the machine's slow drifts cancel)
        "vector_env_ratio_paired_median": {n: float(np.median(v)) for n, v in paired.items()},
        "vector_env_ratio_best": {
            n: float(np.max(np.array(v)[:, 0]) / base[:, 0].max()) for n, v in vec.items()
        },
    }
    rp = rotorpy_env(max(args.envs), args.seconds)
    ours = out["vector_env_robot_steps_per_s"][max(args.envs)] * 1e-3  # 1 ms steps
    out["vector_env_robot_sim_s_per_s"] = ours
    if rp is not None:
        out["rotorpy_robot_sim_s_per_s"] = rp
    cf = {nw: crazyflow_sim(nw, args.seconds) for nw in (max(args.envs), 4096)}
    if cf[4096] is not None:
        out["crazyflow_robot_sim_s_per_s"] = cf
    print(f"load average (1 min) over the run: {out['load_average_1min']}, {out['cpus']} CPUs")
    print(f"  one mj_step loop, same model      : {b:.3g} robot-steps/s (median of {len(base)}; "
          f"on {b / b_cpu:.2f} cores)")  # fmt: skip
    print(f"  single environment (gym.make)     : {out['single_env_robot_steps_per_s']:.3g}"
          f"  ({out['single_env_ratio']:.2f}x)")  # fmt: skip
    for n in args.envs:
        r = out["vector_env_robot_steps_per_s"][n]
        print(f"  vector environment, {n:3d} teams    : {r:.3g}  ({r / b:.2f}x; per CPU second "
              f"{out['vector_env_ratio_per_cpu_s'][n]:.2f}x, on {out['vector_env_cores_used'][n]:.2f}"
              f" cores; on {args.nthread} free cores, projected "
              f"{out['vector_env_ratio_projected_free_cores'][n]:.2f}x; best against best "
              f"{out['vector_env_ratio_best'][n]:.2f}x; paired, median "
              f"{out['vector_env_ratio_paired_median'][n]:.2f}x)")  # fmt: skip
    if rp is not None:
        print(
            f"  simulated robot-seconds per second, {max(args.envs)} environments: aerotow "
            f"{ours:.3g} (teams of 3 on cables, 1 ms steps), rotorpy QuadrotorEnv {rp:.3g} "
            f"(one vehicle each, 10 ms steps): {ours / rp:.0f}x"
        )
    if cf[4096] is not None:
        print(f"  crazyflow Sim (JAX, 3 drones per world, no cables, 500 Hz): "
              f"{cf[max(args.envs)]:.3g} robot-seconds/s over {max(args.envs)} worlds, "
              f"{cf[4096]:.3g} over 4096")  # fmt: skip
    print(json.dumps(out))


if __name__ == "__main__":
    main()
