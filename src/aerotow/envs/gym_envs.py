"""Gymnasium views of ``TaskCore``: one team (``ScenarioEnv``) and N teams in lock-step
(``TeamVectorEnv``, next-step autoreset), with the same numbers for the same seeds and actions."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from aerotow.envs.core import TaskCore, task_config
from aerotow.errors import AerotowError
from aerotow.sim.scenario import Scenario

_SEED_RANGE = 2**31 - 1


def _spaces(core: TaskCore) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    """(observation, action) spaces of one team: observation (18 + 10 n,) float32 within
    ``TaskCore.obs_low`` .. ``obs_high``; action (n, 3) m within +-residual_limit_m, or (n, 4)
    nu in [-1, 1]^3 x [0, 1]."""
    n = core.n
    obs = gym.spaces.Box(core.obs_low, core.obs_high, dtype=np.float32)
    if core.cfg.action_mode == "residual":
        lim = core.cfg.residual_limit_m
        act = gym.spaces.Box(-lim, lim, shape=(n, 3), dtype=np.float32)
    else:
        low = np.tile(np.array([-1, -1, -1, 0], dtype=np.float32), (n, 1))
        act = gym.spaces.Box(low, np.ones((n, 4), dtype=np.float32), dtype=np.float32)
    return obs, act


def _info(out: dict, e: int | slice) -> dict:
    return {k: (v[e] if isinstance(v, np.ndarray) else v) for k, v in out.items()}


class ScenarioEnv(gym.Env):
    """One team of a scenario as a Gymnasium environment.

    One step is one command period (``physics_steps_per_action`` physics steps). Observation
    (18 + 10 n,) float32 and action (n, 3) m (residual) or (n, 4) (nu): layouts, reward and
    endings in ``aerotow.envs``.

    Args:
        scenario: a ``Scenario``, a built-in name or a YAML file (any team, any schedule).
        task: "hover" (hold the reference pose) or "transport" (follow the schedule to its last
            pose).
        **config: ``aerotow.envs.core.TaskConfig``'s options (action_mode, residual_limit_m,
            pushes, wind, weights, tension_bounds_n, bounds_m, max_speed, nthread: 1 here).

    Attributes:
        physics_steps_per_action: physics steps per step.
        n_robots: robots of the team, n.
        model: the MuJoCo model.
        max_episode_steps: steps of an episode (the scenario's duration).
        dt: duration of a step, s.

    Raises:
        AerotowError: an unknown task or option, an option out of its range, or a bad scenario.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario: Scenario | str = "hover", task: str = "hover", **config: Any):
        config.setdefault("nthread", 1)
        self.core = TaskCore(scenario, 1, task_config(task, config))
        self.observation_space, self.action_space = _spaces(self.core)
        self.physics_steps_per_action = self.core.physics_steps_per_action
        self.n_robots = self.core.n
        self.model = self.core.model
        self.max_episode_steps = self.core.max_steps
        self.dt = self.core.dt_cmd

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode.

        Args:
            seed: the episode's seed (noise, gusts, push); None: drawn from the generator the
                last seed started.
            options: unused (Gymnasium's signature).

        Returns:
            (tuple): the observation (18 + 10 n,) float32 and info ``{"episode_seed": s}``.
        """
        super().reset(seed=seed)
        ep = seed if seed is not None else int(self.np_random.integers(_SEED_RANGE))
        self.core.reset(0, int(ep))
        return self.core.observe()[0], {"episode_seed": int(ep)}

    def step(self, action):
        """Advance one command period.

        Args:
            action (np.ndarray): (n, 3) residuals, m, or (n, 4) inputs nu (clipped to the
                action space).

        Returns:
            (tuple): observation (18 + 10 n,) float32, reward, terminated, truncated and info
                (``payload_error_m``, ``payload_angle_error_rad``, ``goal_error_m``,
                ``tensions_n`` (n,) N, ``min_separation_m``, ``time_s``, ``termination``).
        """
        obs, r, term, trunc, out = self.core.step(np.asarray(action)[None])
        return obs[0], float(r[0]), bool(term[0]), bool(trunc[0]), _info(out, 0)


class TeamVectorEnv(VectorEnv):
    """N teams of a scenario stepped in lock-step on ``mujoco.rollout``, in lanes of teams on
    their own threads (``nthread``, default 2).

    Next-step autoreset: the step after an episode ends resets that team (its action ignored,
    reward 0). Environment i seeded with ``seed`` starts as ``ScenarioEnv`` seeded with
    ``seed + i``, and later episodes draw their seeds the same way, so both give the same
    numbers. Observations (num_envs, 18 + 10 n), actions (num_envs, n, 3) or (num_envs, n, 4).

    Args:
        num_envs: number of teams, at least 1.
        scenario: a ``Scenario``, a built-in name or a YAML file.
        task: "hover" or "transport".
        **config: ``aerotow.envs.core.TaskConfig``'s options (as ``ScenarioEnv``).

    Attributes:
        num_envs: number of teams.
        physics_steps_per_action: physics steps per step.
        n_robots: robots of each team, n.
        model: the MuJoCo model.

    Raises:
        AerotowError: ``num_envs < 1``, an unknown task or option, or an option out of its
            range.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self, num_envs: int = 1, scenario: Scenario | str = "hover", task: str = "hover",
        **config: Any,
    ):  # fmt: skip
        if int(num_envs) < 1:
            raise AerotowError(f"num_envs = {num_envs}: must be at least 1")
        self.core = TaskCore(scenario, num_envs, task_config(task, config))
        self.num_envs = int(num_envs)
        self.single_observation_space, self.single_action_space = _spaces(self.core)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.physics_steps_per_action = self.core.physics_steps_per_action
        self.n_robots = self.core.n
        self.model = self.core.model
        self._rngs = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        self._autoreset = np.zeros(self.num_envs, dtype=bool)

    def _reset_env(self, i: int, seed: int | None = None) -> int:
        ep = seed if seed is not None else int(self._rngs[i].integers(_SEED_RANGE))
        self.core.reset(i, int(ep))
        return int(ep)

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        """Start an episode in every team.

        Args:
            seed: one seed (team i gets seed + i), one per team, or None (drawn).
            options: unused (Gymnasium's signature).

        Returns:
            (tuple): observations (num_envs, 18 + 10 n) float32 and info
                ``{"episode_seed": (num_envs,) seeds}``.
        """
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
        eps = []
        for i, sd in enumerate(seeds):
            self._rngs[i] = seeding.np_random(sd)[0]
            eps.append(self._reset_env(i, sd))
        self._autoreset[:] = False
        return self.core.observe(), {"episode_seed": np.array(eps)}

    def step(self, actions):
        """Advance every team one command period; teams that ended last step are reset.

        Args:
            actions (np.ndarray): (num_envs, n, 3) residuals, m, or (num_envs, n, 4) inputs nu.

        Returns:
            (tuple): observations (num_envs, 18 + 10 n) float32, rewards, terminated and
                truncated (num_envs,), and info of (num_envs, ...) arrays (as
                ``TaskCore.step``; a reset team has reward 0 and its new episode's errors).
        """
        redo = np.flatnonzero(self._autoreset)
        seeds = {int(i): self._reset_env(int(i)) for i in redo}
        obs, r, term, trunc, out = self.core.step(np.asarray(actions))
        if len(redo):
            # the teams that ended last step start again (stepped above with the others, in
            # lock-step, then reset to the same start: a reset is a function of its seed)
            for i, ep in seeds.items():
                self.core.reset(i, ep)
            obs = self.core.observe()
            r[redo], term[redo], trunc[redo] = 0.0, False, False
            out["termination"][redo] = ""
            err_p, err_a = self.core.errors()
            out["payload_error_m"][redo] = err_p[redo]
            out["payload_angle_error_rad"][redo] = err_a[redo]
            out["goal_error_m"][redo] = self.core.goal_error()[redo]
            out["tensions_n"][redo] = self.core.ls.tensions[redo]
            out["time_s"][redo] = 0.0
        self._autoreset = term | trunc
        out = dict(out)
        return obs, r, term, trunc, out
