"""Train a residual PPO policy on aerotow/Hover-v0 and compare it with the paper's controller.

The policy adds a residual to every robot's position command of the paper's controller (zero: the
paper's control) and is trained with stable-baselines3's PPO on N teams stepped in lock-step
(``aerotow.envs.TaskCore``, the vector environment's core, behind SB3's VecEnv interface with its
same-step autoreset). Each episode is 10 s of hover with one random push on the payload
(1.5-3 N for 0.1 s), gusts and motion-capture noise. Then the paper's push experiment
(``disturbance-fig9b``: 2.5 N for 0.1 s at t = 5 s) is flown three ways with the same seed: the
paper's controller, the payload-aware mode (both by ``aerotow.sim.run``, the demo's table), and the
trained policy (through the environment), and the same recovery metrics are printed.

Needs the ``train`` extra (``pip install -e ".[train]"``: stable-baselines3, torch).

    python examples/train_hover.py [--timesteps 200000] [--envs 16] [--seed 0] [--out docs]

Writes OUT/envs-learning-curve.png, OUT/envs-learning-curve.csv, OUT/envs-comparison.json and the
trained policy (OUT/hover-ppo.zip and its observation statistics OUT/hover-ppo-vecnormalize.pkl).
Ctrl-C stops the training; the policy so far is then evaluated.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

# torch on a shared CPU: one thread (the physics has its own two)
os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

import aerotow.envs
from aerotow.envs import TaskConfig, TaskCore

LIMIT = 0.15  # m, bound of each residual component (the policy acts in [-1, 1])


class LockstepVecEnv(VecEnv):
    """N teams of Hover-v0 in lock-step as an SB3 VecEnv (flat actions in [-1, 1] scaled to
    +-LIMIT m; same-step autoreset with ``terminal_observation``), recording finished episodes'
    returns for the learning curve."""

    def __init__(self, n_env: int, seed: int):
        cfg = aerotow.envs.hover_config()
        sc = cfg.pop("scenario")
        cfg.pop("task")
        self.core = TaskCore(sc, n_env, TaskConfig(task="hover", residual_limit_m=LIMIT, **cfg))
        obs_space = gym.spaces.Box(self.core.obs_low, self.core.obs_high, dtype=np.float32)
        act_space = gym.spaces.Box(-1.0, 1.0, shape=(3 * self.core.n,), dtype=np.float32)
        self.render_mode = None
        super().__init__(n_env, obs_space, act_space)
        self.rng = np.random.default_rng(seed)
        self.returns = np.zeros(n_env)
        self.episodes: list[tuple[int, float, float]] = []  # (timesteps, return, final error)
        self.timesteps = 0
        self._actions = None

    def _new_episode(self, e: int) -> None:
        self.core.reset(e, int(self.rng.integers(2**31 - 1)))
        self.returns[e] = 0.0

    def reset(self):
        for e in range(self.num_envs):
            self._new_episode(e)
        return self.core.observe()

    def step_async(self, actions):
        self._actions = np.asarray(actions, dtype=float).reshape(self.num_envs, self.core.n, 3)

    def step_wait(self):
        obs, r, term, trunc, info = self.core.step(self._actions * LIMIT)
        self.timesteps += self.num_envs
        self.returns += r
        done = term | trunc
        infos = [{} for _ in range(self.num_envs)]
        for e in np.flatnonzero(done):
            infos[e]["terminal_observation"] = obs[e].copy()
            infos[e]["TimeLimit.truncated"] = bool(trunc[e] and not term[e])
            self.episodes.append(
                (self.timesteps, float(self.returns[e]), float(info["payload_error_m"][e]))
            )
            self._new_episode(e)
        if done.any():
            obs = self.core.observe()
        return obs, r.astype(np.float32), done, infos

    def close(self):
        pass

    def get_attr(self, attr_name, indices=None):
        return [getattr(self, attr_name)] * self.num_envs

    def set_attr(self, attr_name, value, indices=None):
        setattr(self, attr_name, value)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        return [getattr(self, method_name)(*args, **kwargs)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * self.num_envs

    def seed(self, seed=None):
        self.rng = np.random.default_rng(seed)
        return [seed] * self.num_envs


def fly_policy(model, vecnorm, sc, seed: int) -> dict:
    """The trained policy on scenario ``sc`` through the environment (the scenario's own push,
    no random push, no extra wind): the error series at 20 Hz, the recovery metrics."""
    from aerotow.sim.metrics import recovery

    env = aerotow.envs.ScenarioEnv(sc, task="hover", residual_limit_m=LIMIT)
    obs, _ = env.reset(seed=seed)
    t, err, tmax, effort = [0.0], [0.0], 0.0, []
    done = False
    while not done:
        if model is None:
            a = np.zeros(3 * env.n_robots)
        else:
            a, _ = model.predict(vecnorm.normalize_obs(obs[None]), deterministic=True)
            a = np.clip(a[0], -1, 1)
        obs, _, term, trunc, info = env.step((a * LIMIT).reshape(env.n_robots, 3))
        t.append(float(info["time_s"]))
        err.append(float(info["payload_error_m"]))
        tmax = max(tmax, float(np.max(info["tensions_n"])))
        effort.append(float(np.abs(a * LIMIT).max()))
        done = term or trunc
    t, err = np.array(t), np.array(err)
    push = sc.disturbances[0]
    rec = recovery(t, err, push.time + push.duration)
    return {
        "peak_error_m": rec["peak_error_m"],
        "within_5cm_after_s": rec["within_5cm_after_s"],
        "within_1cm_after_s": rec["within_1cm_after_s"],
        "time_constant_s": rec["time_constant_s"],
        "payload_position_error_rms_m": float(np.sqrt(np.mean(err[1:] ** 2))),
        "max_tension_n": tmax,
        "max_residual_m": max(effort),
        "terminated": bool(term),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timesteps", type=int, default=200_000)
    ap.add_argument("--envs", type=int, default=16)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("docs"))
    args = ap.parse_args()
    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    venv = LockstepVecEnv(args.envs, args.seed)
    vecnorm = VecNormalize(venv, norm_obs=True, norm_reward=True, clip_obs=10.0, gamma=0.99)
    model = PPO(
        "MlpPolicy", vecnorm, n_steps=256, batch_size=512, n_epochs=5, learning_rate=3e-4,
        gamma=0.99, gae_lambda=0.95, clip_range=0.2, ent_coef=0.0,
        policy_kwargs={"log_std_init": -1.5, "net_arch": [128, 128]}, seed=args.seed, verbose=0,
    )  # fmt: skip
    t0 = time.perf_counter()
    try:
        model.learn(total_timesteps=args.timesteps, progress_bar=True)
    except KeyboardInterrupt:
        print("interrupted: evaluating the policy so far")
    train_s = time.perf_counter() - t0
    model.save(args.out / "hover-ppo.zip")
    vecnorm.save(str(args.out / "hover-ppo-vecnormalize.pkl"))
    vecnorm.training = False
    ep = np.array(venv.episodes)
    np.savetxt(args.out / "envs-learning-curve.csv", ep, delimiter=",",
               header="timesteps,episode_return,final_payload_error_m", comments="")  # fmt: skip

    # the paper's push experiment, three ways, same seed
    from aerotow.sim.experiments import compare_modes, with_mode
    from aerotow.sim.scenario import load_scenario

    sc = load_scenario("disturbance-fig9b").model_copy(update={"duration": 15.0})
    modes = {k: v.to_dict() for k, v in compare_modes(sc).items()}
    paper_sc = with_mode(sc, "configuration_only")
    rows = {
        "paper (aerotow.sim.run)": modes["configuration_only"],
        "payload-aware (aerotow.sim.run)": modes["payload_aware"],
        "paper, zero residual (env, 20 Hz samples)": fly_policy(None, vecnorm, paper_sc, sc.seed),
        "residual PPO (env, 20 Hz samples)": fly_policy(model, vecnorm, paper_sc, sc.seed),
    }
    result = {
        "command": f"python examples/train_hover.py --timesteps {args.timesteps} --envs "
        f"{args.envs} --seed {args.seed} --out {args.out}",
        "train_wall_s": train_s,
        "timesteps": int(venv.timesteps),
        "episodes": len(ep),
        "load_average_1min": os.getloadavg()[0],
        "comparison": rows,
    }
    (args.out / "envs-comparison.json").write_text(json.dumps(result, indent=2))
    _plot(ep, args.out / "envs-learning-curve.png", rows)
    print(f"trained {venv.timesteps} steps ({len(ep)} episodes) in {train_s:.0f} s")
    keys = ("peak_error_m", "within_1cm_after_s", "time_constant_s", "max_tension_n")
    print(
        "| controller | peak error (m) | within 1 cm after (s) | time constant (s) | max tension (N) |"
    )
    print("| --- | --- | --- | --- | --- |")
    for name, r in rows.items():
        vals = ["-" if r.get(k) is None else f"{r[k]:.2f}" for k in keys]
        print(f"| {name} | " + " | ".join(vals) + " |")


def _plot(ep: np.ndarray, path: Path, rows: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    if len(ep):
        k = max(1, len(ep) // 40)
        smooth = np.convolve(ep[:, 1], np.ones(k) / k, mode="valid")
        ax[0].plot(ep[:, 0], ep[:, 1], ".", ms=2, alpha=0.3, color="C0")
        ax[0].plot(ep[k - 1 :, 0], smooth, color="C0", label=f"mean of {k} episodes")
        sm_err = np.convolve(ep[:, 2], np.ones(k) / k, mode="valid")
        ax[1].plot(ep[k - 1 :, 0], 100 * sm_err, color="C1")
    ax[0].set_xlabel("environment steps (50 ms each)")
    ax[0].set_ylabel("episode return (200 steps)")
    ax[0].set_title("residual PPO on aerotow/Hover-v0")
    ax[0].legend(loc="lower right")
    ax[1].set_xlabel("environment steps")
    ax[1].set_ylabel("payload error at episode end (cm)")
    ax[1].set_title("final error (mean of the same episodes)")
    fig.tight_layout()
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, path)


if __name__ == "__main__":
    main()
