"""Learning environments on the simulator: Gymnasium (one team, or N teams in lock-step) and
PettingZoo (one agent per robot). Needs the ``rl`` extra (``pip install "aerotow[rl]"``).

    import gymnasium as gym
    import aerotow.envs                                   # registers the two tasks
    env = gym.make("aerotow/Hover-v0")                    # or "aerotow/Transport-v0"
    envs = gym.make_vec("aerotow/Hover-v0", num_envs=8, vectorization_mode="vector_entry_point")
    env = aerotow.envs.ScenarioEnv("my-scenario.yaml", task="transport", action_mode="nu")
    team = aerotow.envs.parallel_env("hover")             # PettingZoo ParallelEnv

Tasks. ``hover``: hold the payload at the reference pose under pushes (Hover-v0: one random
push per episode, 1.5-3 N for 0.1 s, horizontal, at 1-5 s), gusts (Hover-v0: 0.05 N std, 1 s)
and motion-capture noise. ``transport``: follow the scenario's schedule (its moves and holds,
or a trajectory planned by ``aerotow plan``) to its last pose, the goal (Transport-v0: 0.8 m
along x and 0.2 m up in 4 s, then hold). Episode: the scenario's duration (10 s: 200 steps).

Step: one command period of the 20 Hz link (``physics_steps_per_action`` = 50 physics steps of
1 ms), the simulator's own motion capture, controller, command link, drag, pushes and wind
acting in between (``aerotow.sim.lockstep``).

Action (bounded Box, float32). ``action_mode="residual"`` (default): (n, 3) m, added to each
robot's position command of the paper's controller, within +-``residual_limit_m`` (0.3 m); zero
flies the paper's controller. ``action_mode="nu"``: (n, 4) the paper's inputs per robot: roll
alpha / alpha_max and pitch beta / beta_max in [-1, 1], yaw-rate input in [-1, 1], thrust
f / f_max in [0, 1]. Actions outside the box are clipped.

Observation (18 + 10 n,) float32, n robots; the motion capture's (noisy as the scenario says),
then the reference:

    0:3     payload position, m            3:6    payload velocity, m/s (filtered differences)
    6:10    payload quaternion w x y z     10:10+3n  robot positions, m (robot after robot)
    10+3n:10+6n  robot velocities, m/s     10+6n:10+7n  robot yaw, rad
    j=10+7n: j:j+3  commanded payload position, m;  j+3:j+7 commanded payload quaternion;
    j+7:j+7+3n  robot position commands, m;  last: elapsed fraction of the episode, 0..1.

Reward per step (``RewardWeights``): 1 - 5 e_p - 2 e_a - 0.5 v_T - 2 v_d - 0.1 u^2, with the
true payload position error e_p (m) and orientation error e_a (rad) from the commanded pose,
tension outside [0.1, 2.5] x the largest statics tension v_T (N, summed over cables), robot
separation below the paper's bound v_d (m), action effort u^2 (0..1). Terminated: the physics
diverged (non-finite, reset by MuJoCo, or a speed above 50 m/s), the payload is the scenario's
``away_m`` (2 m) from its reference (the runner stops a run there too), a robot or the payload
touched the floor or an obstacle, or anything left the room (the scenario's, else x, y in [-10, 10] m,
z in [0, 10] m); truncated at the episode length. ``info``: errors (``payload_error_m``,
``payload_angle_error_rad``, ``goal_error_m``: from the schedule's last pose), ``tensions_n``,
``min_separation_m``, ``time_s`` and ``termination`` (why it ended, or '').

Seeds: ``reset(seed=s)`` draws the noise, gusts and push of the episode from s; later episodes
draw their seeds from the generator s started. The same seed and actions give the same
observations, in one environment or in a vector of them (environment i of a vector reset with s
is the single environment reset with s + i).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from aerotow.envs.core import RandomPushes, RewardWeights, TaskConfig, TaskCore
from aerotow.envs.gym_envs import ScenarioEnv, TeamVectorEnv
from aerotow.sim.disturbances import Wind

__all__ = [
    "HOVER_ID",
    "TRANSPORT_ID",
    "RandomPushes",
    "RewardWeights",
    "ScenarioEnv",
    "TaskConfig",
    "TaskCore",
    "TeamVectorEnv",
    "hover_config",
    "parallel_env",
    "transport_config",
]

HOVER_ID = "aerotow/Hover-v0"
"""Gymnasium id of the hover task (``gym.make(HOVER_ID)``; keywords: ``hover_config``)."""
TRANSPORT_ID = "aerotow/Transport-v0"
"""Gymnasium id of the transport task (``gym.make(TRANSPORT_ID)``; keywords:
``transport_config``)."""


def hover_config() -> dict[str, Any]:
    """Hover-v0's keywords: the hover scenario, one random push per episode, light gusts.

    Returns:
        The keywords of ``ScenarioEnv`` for Hover-v0: ``scenario`` (the built-in hover, 10 s),
        ``task`` ("hover"), ``pushes`` (``RandomPushes()``: 1.5-3 N for 0.1 s at 1-5 s) and
        ``wind`` (gusts of 0.05 N standard deviation, 1 s correlation time).
    """
    from aerotow.envs.core import hover_scenario

    return {"scenario": hover_scenario(), "task": "hover", "pushes": RandomPushes(),
            "wind": Wind(gust_std=0.05, gust_tau=1.0)}  # fmt: skip


def transport_config() -> dict[str, Any]:
    """Transport-v0's keywords: the transport scenario (a 0.8 m, 0.2 m up move), light gusts.

    Returns:
        The keywords of ``ScenarioEnv`` for Transport-v0: ``scenario`` (0.8 m along x and 0.2 m
        up in 4 s from the Fig. 9(b) configuration at 1.2 m, then a hold), ``task``
        ("transport") and ``wind`` (gusts of 0.05 N standard deviation, 1 s correlation time).
    """
    from aerotow.envs.core import transport_scenario

    return {"scenario": transport_scenario(), "task": "transport",
            "wind": Wind(gust_std=0.05, gust_tau=1.0)}  # fmt: skip


def make_hover(**kwargs: Any) -> ScenarioEnv:
    """Hover-v0 (``gym.make``'s entry point); keywords override ``hover_config()``'s."""
    return ScenarioEnv(**(hover_config() | kwargs))


def make_hover_vector(num_envs: int = 1, **kwargs: Any) -> TeamVectorEnv:
    """Hover-v0 on ``num_envs`` teams in lock-step (``gym.make_vec``'s vector entry point)."""
    return TeamVectorEnv(num_envs, **(hover_config() | kwargs))


def make_transport(**kwargs: Any) -> ScenarioEnv:
    """Transport-v0 (``gym.make``'s entry point); keywords override ``transport_config()``'s."""
    return ScenarioEnv(**(transport_config() | kwargs))


def make_transport_vector(num_envs: int = 1, **kwargs: Any) -> TeamVectorEnv:
    """Transport-v0 on ``num_envs`` teams in lock-step (``gym.make_vec``'s vector entry point)."""
    return TeamVectorEnv(num_envs, **(transport_config() | kwargs))


def parallel_env(task: str = "hover", scenario=None, **kwargs: Any):
    """A PettingZoo ParallelEnv of Hover-v0's or Transport-v0's set-up, one agent per robot.

    Agent ``robot_i`` observes its own robot, its cable's tension, the payload, its neighbours
    relative to it and the reference, and acts on its own robot (layouts:
    ``aerotow.envs.multi``); every agent gets the team's reward.

    Args:
        task: "hover" or "transport" (the set-up of Hover-v0 or Transport-v0).
        scenario (Scenario | str | None): a ``Scenario``, a built-in name or a YAML file in
            place of the task's scenario (None: the task's).
        **kwargs: ``TaskConfig``'s options (action_mode, residual_limit_m, pushes, wind,
            weights, ...), overriding the task's.

    Returns:
        (TeamParallelEnv): the ``aerotow.envs.multi.TeamParallelEnv``.

    Raises:
        AerotowError: an unknown task or option, or an option out of its range.
    """
    from aerotow.envs.multi import TeamParallelEnv

    cfg = hover_config() if task == "hover" else transport_config() if task == "transport" else {}
    cfg = cfg | {"task": task} | kwargs
    if scenario is not None:
        cfg["scenario"] = scenario
    return TeamParallelEnv(**cfg)


def _register() -> None:
    # entry points by name: a subprocess (gymnasium's async vector mode) imports them itself
    for env_id, kind in ((HOVER_ID, "hover"), (TRANSPORT_ID, "transport")):
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point=f"aerotow.envs:make_{kind}",
                vector_entry_point=f"aerotow.envs:make_{kind}_vector",
            )


_register()
