"""PettingZoo view of ``TaskCore``: one agent per robot (a ParallelEnv), sharing the team's reward.

Agent ``robot_i`` observes (float32, SI units): its robot's position (3, m), velocity (3, m/s)
and yaw (1, rad) as the motion capture gives them; its cable's tension (1, N); the payload as
measured: position (3, m), velocity (3, m/s), quaternion w x y z (4); its neighbours' positions
and velocities relative to its own (3 (n - 1) m, 3 (n - 1) m/s, robot order); its own position
command (3, m); the payload's commanded position (3, m) and quaternion (4); the episode's elapsed
fraction (1). It acts on its own robot: a residual on its position command (3, m) or its inputs
nu (4), as in ``ScenarioEnv``. Every agent gets the team's reward; the episode ends for all at
once (termination or truncation).
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import gymnasium as gym
import numpy as np
from pettingzoo import ParallelEnv

from aerotow.envs.core import TaskCore, task_config
from aerotow.sim.scenario import Scenario


class TeamParallelEnv(ParallelEnv):
    """scenario, task and keywords as ``ScenarioEnv``."""

    metadata = {"render_modes": [], "name": "aerotow_team_v0", "is_parallelizable": True}

    def __init__(self, scenario: Scenario | str = "hover", task: str = "hover", **config: Any):
        config.setdefault("nthread", 1)
        self.core = TaskCore(scenario, 1, task_config(task, config))
        n = self.core.n
        self.n_robots = n
        self.model = self.core.model
        self.physics_steps_per_action = self.core.physics_steps_per_action
        self.possible_agents = [f"robot_{i}" for i in range(n)]
        self.agents: list[str] = []
        self.obs_dim = 29 + 6 * (n - 1)
        c = self.core
        P, V, Y = c.pos_bound, c.vel_bound, c.yaw_bound
        hi = np.array(
            [P] * 3 + [V] * 3 + [Y, c.tension_bound] + [P] * 3 + [V] * 3 + [1.0] * 4
            + [2 * P] * (3 * (n - 1)) + [2 * V] * (3 * (n - 1)) + [P] * 6 + [1.0] * 5,
            dtype=np.float32,
        )  # fmt: skip
        lo = -hi
        lo[7] = lo[-1] = 0.0
        self._lo, self._hi = lo, hi
        self._obs_space = gym.spaces.Box(lo, hi, dtype=np.float32)
        if self.core.cfg.action_mode == "residual":
            lim = self.core.cfg.residual_limit_m
            self._act_space = gym.spaces.Box(-lim, lim, shape=(3,), dtype=np.float32)
        else:
            self._act_space = gym.spaces.Box(
                np.array([-1, -1, -1, 0], dtype=np.float32), np.ones(4, dtype=np.float32)
            )
        self._rng = np.random.default_rng()

    def observation_space(self, agent: str) -> gym.spaces.Box:
        return self._obs_space

    def action_space(self, agent: str) -> gym.spaces.Box:
        return self._act_space

    def _observe(self) -> dict[str, np.ndarray]:
        core, n = self.core, self.n_robots
        ls = core.ls
        ppos, pquat, rpos = core.reference()
        tension = ls.tensions[0]
        pay = np.concatenate([ls.payload_pos[0], ls.payload_vel[0], ls.payload_quat_measured[0]])
        mc = SimpleNamespace(pos=ls.pos[0], vel=ls.vel[0], yaw=ls.yaw[0])
        frac = core.step_count[0] / core.max_steps
        out = {}
        for i, agent in enumerate(self.possible_agents):
            others = [j for j in range(n) if j != i]
            rel_p = (mc.pos[others] - mc.pos[i]).ravel()
            rel_v = (mc.vel[others] - mc.vel[i]).ravel()
            out[agent] = (
                np.concatenate(
                    [
                        mc.pos[i],
                        mc.vel[i],
                        [mc.yaw[i], tension[i]],
                        pay,
                        rel_p,
                        rel_v,
                        rpos[0, i],
                        ppos[0],
                        pquat[0],
                        [min(frac, 1.0)],
                    ]
                )
                .astype(np.float32)
                .clip(self._lo, self._hi)
            )
        return out

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
            ep = int(seed)
        else:
            ep = int(self._rng.integers(2**31 - 1))
        self.core.reset(0, ep)
        self.agents = list(self.possible_agents)
        return self._observe(), {a: {"episode_seed": ep} for a in self.agents}

    def step(self, actions: dict[str, np.ndarray]):
        dim = self.core.act_dim
        a = np.zeros((1, self.n_robots, dim))
        if self.core.cfg.action_mode == "nu":
            a[:] = self.core.ls.nu0  # an agent with no action holds its hover inputs
        for i, agent in enumerate(self.possible_agents):
            if agent in actions and actions[agent] is not None:
                a[0, i] = np.asarray(actions[agent], dtype=float).reshape(dim)
        _, r, term, trunc, out = self.core.step(a)
        obs = self._observe()
        agents = self.agents
        rewards = {ag: float(r[0]) for ag in agents}
        terms = {ag: bool(term[0]) for ag in agents}
        truncs = {ag: bool(trunc[0]) for ag in agents}
        info = {k: (v[0] if isinstance(v, np.ndarray) else v) for k, v in out.items()}
        infos = {ag: dict(info) for ag in agents}
        obs = {ag: obs[ag] for ag in agents}
        if term[0] or trunc[0]:
            self.agents = []
        return obs, rewards, terms, truncs, infos
