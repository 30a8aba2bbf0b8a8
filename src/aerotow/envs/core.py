"""The learning task on E teams at once: actions in, observations, rewards and endings out.

``TaskCore`` wraps ``aerotow.sim.lockstep.Lockstep`` (the simulator's loop, cut at the command
ticks) and adds what a learning environment needs, vectorised over the E environments: the
action and observation layouts, the reward, termination and truncation, and seeding. The
Gymnasium environment (E = 1), the vector environment (E = N) and the PettingZoo environment
are thin views of it, so they step the same physics with the same numbers.

Units: SI throughout (m, m/s, rad, N, s). Layouts are documented in ``aerotow.envs``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from aerotow.errors import AerotowError
from aerotow.model.pose import quaternion_inverse, quaternion_multiply, rotation_angle
from aerotow.sim.disturbances import Push, Wind
from aerotow.sim.lockstep import Lockstep
from aerotow.sim.scenario import Scenario, as_scenario
from aerotow.sim.setup import setup

TASKS = ("hover", "transport")
ACTION_MODES = ("residual", "nu")


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward per step.

    r = alive - pos * e_p - angle * e_a - tension * v_T - separation * v_d - effort * u^2, with
    e_p the payload position error, m, and e_a its orientation error, rad (both against the
    reference at that time); v_T the tension outside [tension_min, tension_max] summed over
    cables, N; v_d the separation below the bound, m; u^2 the mean squared action over its bound
    (0..1).

    Attributes:
        alive: reward per step, dimensionless.
        pos: weight of e_p, 1/m.
        angle: weight of e_a, 1/rad.
        tension: weight of v_T, 1/N.
        separation: weight of v_d, 1/m.
        effort: weight of u^2.
    """

    alive: float = 1.0
    pos: float = 5.0
    angle: float = 2.0
    tension: float = 0.5
    separation: float = 2.0
    effort: float = 0.1


@dataclass(frozen=True)
class RandomPushes:
    """One push on the payload per episode, drawn from the episode's seed.

    A horizontal force of magnitude uniform in ``force_n`` in a uniformly random direction, for
    ``duration_s``, starting uniformly in ``window_s`` (the paper's push is 2.5 N for 0.1 s,
    0.25 N s).

    Attributes:
        force_n: (min, max) of the force's magnitude, N.
        duration_s: how long the push lasts, s.
        window_s: (earliest, latest) start, s.
    """

    force_n: tuple[float, float] = (1.5, 3.0)
    duration_s: float = 0.1
    window_s: tuple[float, float] = (1.0, 5.0)

    def draw(self, rng: np.random.Generator) -> Push:
        """Draw one push.

        Args:
            rng: the episode's generator.

        Returns:
            The push: start time, s; duration, s; force (3,), world frame, N (horizontal).
        """
        f = rng.uniform(*self.force_n)
        a = rng.uniform(0.0, 2 * np.pi)
        t = rng.uniform(*self.window_s)
        return Push(float(t), self.duration_s, (float(f * np.cos(a)), float(f * np.sin(a)), 0.0))


@dataclass(frozen=True)
class TaskConfig:
    """The options of a learning environment (the keywords of ``ScenarioEnv``).

    Attributes:
        task: "hover" (hold the reference pose) or "transport" (follow the schedule to its last
            pose: the goal).
        action_mode: "residual" (m, added to each robot's position command of the paper's
            controller; zero flies the paper's control) or "nu" (the paper's inputs: roll and
            pitch as fractions of their limits, yaw rate fraction, thrust as a fraction of
            f_max).
        residual_limit_m: bound of each residual component, m, in (0, 10].
        pushes: random pushes per episode, or None (the scenario's own disturbances only).
        wind: extra wind (gusts) on the robots, or None.
        weights: the reward's weights.
        tension_bounds_n: (min, max) cable tension without penalty, N (None: 0.1 and 2.5 times
            the largest statics tension).
        bounds_m: (min, max) corners of the box the team must stay in when the scenario has no
            room, each (3,), m.
        max_speed: a speed above it counts as divergence, m/s.
        nthread: lanes of teams, each stepped on its own thread (its rollouts release the GIL, so
            one lane's physics runs while another's Python does), at least 1; at most the
            number of teams are used.
    """

    task: str = "hover"
    action_mode: str = "residual"
    residual_limit_m: float = 0.3
    pushes: RandomPushes | None = None
    wind: Wind | None = None
    weights: RewardWeights = field(default_factory=RewardWeights)
    tension_bounds_n: tuple[float, float] | None = None
    bounds_m: tuple[tuple[float, float, float], tuple[float, float, float]] = (
        (-10.0, -10.0, 0.0),
        (10.0, 10.0, 10.0),
    )
    max_speed: float = 50.0
    nthread: int = 2

    def check(self) -> None:
        """Check the options (``TaskCore`` calls it).

        Raises:
            AerotowError: an unknown task or action mode, ``residual_limit_m`` outside (0, 10]
                or ``nthread < 1``.
        """
        if self.task not in TASKS:
            raise AerotowError(f"task = {self.task!r}: one of {', '.join(TASKS)}")
        if self.action_mode not in ACTION_MODES:
            raise AerotowError(
                f"action_mode = {self.action_mode!r}: one of {', '.join(ACTION_MODES)}"
            )
        if not 0 < self.residual_limit_m <= 10:
            raise AerotowError(f"residual_limit_m = {self.residual_limit_m}: must be in (0, 10] m")
        if self.nthread < 1:
            raise AerotowError(f"nthread = {self.nthread}: must be at least 1")


def task_config(task: str, options: dict) -> TaskConfig:
    """A ``TaskConfig`` from keyword options; an unknown option is refused by name."""
    from dataclasses import fields

    names = {f.name for f in fields(TaskConfig)} - {"task"}
    for key, value in options.items():
        if key not in names:
            raise AerotowError(
                f"{key} = {value!r}: not an option of the environment ({', '.join(sorted(names))})"
            )
    return TaskConfig(task=task, **options)


def hover_scenario() -> Scenario:
    """Hover-v0's scenario: the built-in ``hover`` (the paper's team at the Fig. 9(b)
    configuration, 1 mm motion-capture noise, 20 Hz link), 10 s."""
    return as_scenario("hover").model_copy(update={"name": "hover-v0", "duration": 10.0})


def transport_scenario() -> Scenario:
    """Transport-v0's scenario: from the Fig. 9(b) configuration at 1.2 m, carry the payload
    0.8 m along x and 0.2 m up in 4 s (the schedule's rest-to-rest move), then hold it there."""
    from aerotow.sim.scenario import Step

    base = as_scenario("hover")
    conf = base.configuration.model_copy(update={"pose": [0.0, 0.0, 1.2, 0.0, 0.0, 0.0]})
    goal = Step(pose=[0.8, 0.0, 1.4, 0.0, 0.0, 0.0], normalized=list(conf.normalized),
                move_s=4.0, hold_s=5.0)  # fmt: skip
    return base.model_copy(
        update={
            "name": "transport-v0",
            "duration": 10.0,
            "hold_s": 1.0,
            "configuration": conf,
            "plan": [goal],
        }
    )


class TaskCore:
    """E environments of one scenario and task (see ``TaskConfig``), stepped in lock-step.

    Per environment: ``reset(e, seed)``; for all: ``step(action)`` with action (E, n, 3) m
    (residual) or (E, n, 4) (nu), returning observations (E, obs_dim), rewards (E,),
    terminated (E,), truncated (E,) and an info dict of (E, ...) arrays. The Gymnasium, vector
    and PettingZoo environments are views of it.

    Args:
        scenario: a ``Scenario``, a built-in name or a YAML file.
        n_env: number of environments E.
        config: the task's options.

    Attributes:
        n: robots of the team.
        model: the MuJoCo model.
        dt_cmd: duration of a step (one command period), s.
        physics_steps_per_action: physics steps per step.
        max_steps: steps of an episode (the scenario's duration).
        obs_dim: observation length, 18 + 10 n.
        act_dim: action components per robot, 3 (residual) or 4 (nu).
        obs_low: (obs_dim,) lower bounds of the observation.
        obs_high: (obs_dim,) upper bounds of the observation.

    Raises:
        AerotowError: bad options (``TaskConfig.check``) or a bad scenario.
    """

    def __init__(self, scenario: Scenario | str, n_env: int, config: TaskConfig):
        config.check()
        sc = as_scenario(scenario)
        self.sc, self.cfg, self.E = sc, config, int(n_env)
        self.s = setup(sc)
        self.ls = Lockstep(self.s, self.E, nthread=config.nthread)
        s, n = self.s, self.s.team.n
        self.n = n
        self.model = self.s.model
        self.dt_cmd = self.ls.K * self.ls.dt
        self.physics_steps_per_action = self.ls.K
        self.max_steps = max(1, round(sc.duration / self.dt_cmd))
        lo, hi = config.tension_bounds_n or (0.1 * s.tensions.max(), 2.5 * s.tensions.max())
        self.tension_lo, self.tension_hi = float(lo), float(hi)
        a = s.avoidance
        self.sep_min = float(a.influence_m + 2 * s.team.radii.max())
        if sc.room is not None:
            self.box = (np.array(sc.room.min, float), np.array(sc.room.max, float))
        else:
            self.box = (np.array(config.bounds_m[0], float), np.array(config.bounds_m[1], float))
        self.boxes = s.boxes
        self.obstacles = None
        if s.boxes is not None:
            keep = [i for i, nm in enumerate(s.boxes.names) if nm.startswith("obstacle")]
            if keep:
                self.obstacles = (s.boxes.lo[keep], s.boxes.hi[keep])
        self.floor_check = sc.start != "ground"
        self.goal = s.schedule.commanded(np.array([s.schedule.end]))[0][0]  # (3,) m
        p = s.team.payload
        self._att_body = p.attachments - p.com  # (n, 3) payload contact points, body frame
        self.step_count = np.zeros(self.E, dtype=np.int64)
        self.episode_seed = np.zeros(self.E, dtype=np.int64)
        self.pushes: list[tuple[Push, ...]] = [()] * self.E
        self._commanded: dict[int, tuple] = {}  # the schedule per step: ``reference``
        self.obs_dim = 18 + 10 * n
        self.act_dim = 3 if config.action_mode == "residual" else 4
        # observation bounds: positions within the room (or bounds_m) plus 1 m, speeds up to
        # the divergence bound, yaw within +-4 pi, tensions up to 100 N (values are clipped)
        self.pos_bound = float(np.abs(np.concatenate(self.box)).max() + 1.0)
        self.vel_bound = float(config.max_speed)
        self.yaw_bound = float(4 * np.pi)
        self.tension_bound = 100.0
        P, V, Y = self.pos_bound, self.vel_bound, self.yaw_bound
        kinds = [P] * 3 + [V] * 3 + [1.0] * 4 + [P] * (3 * n) + [V] * (3 * n) + [Y] * n
        kinds += [P] * 3 + [1.0] * 4 + [P] * (3 * n)
        self.obs_high = np.array(kinds + [1.0], dtype=np.float32)
        self.obs_low = -self.obs_high
        self.obs_low[-1] = 0.0

    # ---- reset ------------------------------------------------------------------------------
    def reset(self, e: int, seed: int) -> None:
        """Environment e to its start, its noise, gusts and pushes drawn from ``seed``.

        Args:
            e: the environment's index, 0 to E - 1.
            seed: the episode's seed.
        """
        dist = self.s.disturbances
        pushes: tuple[Push, ...] = ()
        if self.cfg.pushes is not None:
            rng = np.random.default_rng([int(seed), 7])
            pushes = (self.cfg.pushes.draw(rng),)
        if pushes or self.cfg.wind is not None:
            dist = replace(dist, pushes=dist.pushes + pushes, wind=self.cfg.wind or dist.wind)
        self.pushes[e] = dist.pushes
        self.ls.reset(e, int(seed), dist)
        self.step_count[e] = 0
        self.episode_seed[e] = seed

    # ---- step ------------------------------------------------------------------------------
    def clip(self, action: np.ndarray) -> np.ndarray:
        """The action inside its bounds.

        Args:
            action: (E, n, act_dim) residuals, m (within +-residual_limit_m) or inputs nu
                (within [-1, 1]^3 x [0, 1]).

        Returns:
            (E, n, act_dim) the action clipped, float.
        """
        a = np.asarray(action, dtype=float).reshape(self.E, self.n, self.act_dim)
        if self.cfg.action_mode == "residual":
            lim = self.cfg.residual_limit_m
            return np.clip(a, -lim, lim)
        return np.clip(a, [-1.0, -1.0, -1.0, 0.0], 1.0)

    def effort(self, a: np.ndarray) -> np.ndarray:
        """(E,) mean squared action over its bound (residual) or over the hover inputs' distance
        from it (nu: the change from the controller's hover inputs)."""
        if self.cfg.action_mode == "residual":
            return (a**2).mean(axis=(1, 2)) / self.cfg.residual_limit_m**2
        return ((a - self.ls.nu0) ** 2).mean(axis=(1, 2))

    def step(self, action: np.ndarray):
        """Step every environment by one command period.

        Args:
            action: (E, n, 3) residuals, m, or (E, n, 4) inputs nu; clipped to the bounds.

        Returns:
            (tuple): observations (E, obs_dim) float32, rewards (E,), terminated (E,), truncated
                (E,) and an info dict of ``time_s`` (E,) s, ``payload_error_m`` (E,) m,
                ``payload_angle_error_rad`` (E,) rad, ``goal_error_m`` (E,) m, ``tensions_n``
                (E, n) N, ``min_separation_m`` (E,) m and ``termination`` (E,), why each
                ended ('' while it goes on).
        """
        a = self.clip(action)
        info = (
            self.ls.step(residual=a) if self.cfg.action_mode == "residual" else self.ls.step(nu=a)
        )
        self.step_count += 1
        obs = self.observe()
        err_p, err_a = self.errors()
        reward, parts = self.reward(a, err_p, err_a, info.tensions)
        why = self.termination(info.diverged)
        # as the runner stops a run: the team cannot hold the payload (scenario's away_m)
        away = (err_p > self.s.away_m) & (why == "")
        why[away] = "away from the reference"
        terminated = why != ""
        truncated = (self.step_count >= self.max_steps) & ~terminated
        out = {
            "time_s": info.time,
            "payload_error_m": err_p,
            "payload_angle_error_rad": err_a,
            "goal_error_m": self.goal_error(),
            "tensions_n": info.tensions,
            "min_separation_m": parts["separation"],
            "termination": why,
        }
        return obs, reward, terminated, truncated, out

    # ---- observation -------------------------------------------------------------------------
    def reference(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The commanded payload position (E, 3) m and quaternion (E, 4) w x y z, and robot
        position commands (E, n, 3) m, at each environment's clock (the schedule at each step
        is computed once and kept: the schedule is fixed)."""
        ks, inv = np.unique(self.ls.k, return_inverse=True)
        missing = [k for k in ks.tolist() if k not in self._commanded]
        if missing:
            t = np.array(missing, dtype=np.int64) * self.ls.dt
            pos, quat, robots, _ = self.s.schedule.commanded(t.astype(float))
            for j, k in enumerate(missing):
                self._commanded[k] = (pos[j], quat[j], robots[j])
        rows = [self._commanded[k] for k in ks.tolist()]
        return tuple(np.stack([r[i] for r in rows])[inv] for i in range(3))

    def observe(self) -> np.ndarray:
        """(E, obs_dim) float32; layout in ``aerotow.envs`` (motion capture, then reference)."""
        E, n = self.E, self.n
        ls = self.ls
        ppos, pquat, rpos = self.reference()
        out = np.empty((E, self.obs_dim))
        out[:, 0:3] = ls.payload_pos
        out[:, 3:6] = ls.payload_vel
        out[:, 10 : 10 + 3 * n] = ls.pos.reshape(E, -1)
        out[:, 10 + 3 * n : 10 + 6 * n] = ls.vel.reshape(E, -1)
        out[:, 10 + 6 * n : 10 + 7 * n] = ls.yaw
        out[:, 6:10] = self.ls.payload_quat_measured
        j = 10 + 7 * n
        out[:, j : j + 3] = ppos
        out[:, j + 3 : j + 7] = pquat
        out[:, j + 7 : j + 7 + 3 * n] = rpos.reshape(E, -1)
        out[:, -1] = np.minimum(self.step_count / self.max_steps, 1.0)
        return np.clip(out.astype(np.float32), self.obs_low, self.obs_high)

    # ---- reward and endings -----------------------------------------------------------------
    def _truth(self):
        """True payload position (E, 3), quaternion (E, 4) and robot positions (E, n, 3)."""
        q = self.ls.qpos()
        pq = self.s.index.payload_qpos
        robots = q[:, self.s.index.robot_qpos[:, :3]]
        return q[:, pq : pq + 3], q[:, pq + 3 : pq + 7], robots

    def errors(self) -> tuple[np.ndarray, np.ndarray]:
        """(E,) true payload position error (m) and orientation error (rad) from the reference."""
        p, quat, _ = self._truth()
        ppos, pquat, _ = self.reference()
        ep = np.linalg.norm(p - ppos, axis=1)
        ea = rotation_angle(quaternion_multiply(quat, quaternion_inverse(pquat)))
        return ep, ea

    def goal_error(self) -> np.ndarray:
        """(E,) m: the true payload position's distance from the schedule's last pose (the
        transport's goal; the hover's target)."""
        p, _, _ = self._truth()
        return np.linalg.norm(p - self.goal, axis=1)

    def reward(self, a, err_p, err_a, tensions):
        w = self.cfg.weights
        _, _, robots = self._truth()
        iu = np.triu_indices(self.n, 1)
        sep = np.linalg.norm(robots[:, iu[0]] - robots[:, iu[1]], axis=2).min(axis=1)
        v_t = (
            np.maximum(self.tension_lo - tensions, 0) + np.maximum(tensions - self.tension_hi, 0)
        ).sum(1)
        v_d = np.maximum(self.sep_min - sep, 0.0)
        r = (
            w.alive - w.pos * err_p - w.angle * err_a - w.tension * v_t
            - w.separation * v_d - w.effort * self.effort(a)
        )  # fmt: skip
        return r, {"separation": sep}

    def termination(self, diverged: np.ndarray) -> np.ndarray:
        """(E,) why each environment ended ('' while it goes on): 'diverged', 'floor', 'obstacle'
        or 'left the room', checked at every physics step of the last period ('away from the
        reference' is added by ``step``)."""
        why = np.full(self.E, "", dtype=object)
        ls = self.ls
        # (E, K, nstate): the states after every physics step of the period
        states = getattr(ls, "trace", ls.states[:, None, :])
        if states.shape[0] != self.E:
            states = ls.states[:, None, :]
        ix = self.s.index
        pq = ix.payload_qpos
        E = self.E
        bad = diverged.copy()
        q = states[..., ls._q]
        if not np.isfinite(states).all():  # one pass; the rows only when something is wrong
            finite = np.isfinite(states).all(axis=2)  # (E, K)
            bad |= ~finite.all(axis=1)
            q = np.where(finite[..., None], q, 0.0)
        # a non-finite speed compares False: such a team is already bad
        bad |= ~(np.abs(states[..., ls._v]).reshape(E, -1).max(axis=1) <= self.cfg.max_speed)
        n = self.n
        # one compact copy of what is checked: payload position, quaternion, robot positions
        cols = np.concatenate([np.arange(pq, pq + 7), ix.robot_qpos[:, :3].ravel()])
        qc = q[..., cols]  # (E, K, 7 + 3 n)
        p = qc[..., :3]
        quat = qc[..., 3:7]
        if bad.any():
            quat = np.where((np.abs(quat).sum(-1) > 0)[..., None], quat, [1.0, 0.0, 0.0, 0.0])
        robots = qc[..., 7:].reshape(*qc.shape[:2], n, 3)  # (E, K, n, 3)
        lo, hi = self.box
        # the payload's feet lie within r_att of its centre of mass: only teams whose payload
        # comes that close to the floor, a wall or an obstacle need them placed (most need not)
        r_att = float(np.linalg.norm(self._att_body, axis=1).max()) + 0.016
        # box and floor checks on each team's extremes over the period (the same answers as
        # step by step: subtracting a constant keeps the order)
        c_lo, c_hi = qc.min(axis=1), qc.max(axis=1)
        p_lo, p_hi = c_lo[:, :3], c_hi[:, :3]  # (E, 3)
        r_lo, r_hi = c_lo[:, 7:].reshape(E, n, 3), c_hi[:, 7:].reshape(E, n, 3)  # (E, n, 3)
        near = (p_lo[:, 2] < r_att) | (p_lo - r_att < lo).any(-1) | (p_hi + r_att > hi).any(-1)
        olo = ohi = None
        if self.obstacles is not None:
            from aerotow.sim.obstacles import point_box_distance

            olo, ohi = self.obstacles
            near |= (point_box_distance(p, olo, ohi).min(axis=-1) < r_att).any(axis=1)
        close = np.flatnonzero(near)
        out = (r_lo < lo).any(axis=(1, 2)) | (r_hi > hi).any(axis=(1, 2))
        out |= (p_lo < lo).any(axis=1) | (p_hi > hi).any(axis=1)
        floor = np.zeros(E, dtype=bool)
        if self.floor_check:
            floor = (r_lo[..., 2] < 0.035).any(axis=1)  # the frame's half height 0.03 m
        hit = np.zeros(E, dtype=bool)
        if olo is not None:
            dr = point_box_distance(robots, olo, ohi).min(axis=-1) - self.s.team.radii
            hit = (dr < 0).any(axis=(1, 2))
        if len(close):
            from aerotow.model.pose import rotation_from_quaternion

            R = rotation_from_quaternion(quat[close])
            feet = p[close][..., None, :] + np.einsum("ekij,nj->ekni", R, self._att_body)
            out[close] |= ((feet < lo) | (feet > hi)).any(axis=(1, 2, 3))
            if self.floor_check:  # a payload foot's radius is 0.015 m
                floor[close] |= (feet[..., 2] < 0.016).any(axis=(1, 2))
            if olo is not None:
                dp = point_box_distance(feet, olo, ohi).min(axis=-1) - 0.015
                hit[close] |= (dp < 0).any(axis=(1, 2))
        why[out] = "left the room"
        why[hit] = "obstacle"
        why[floor] = "floor"
        why[bad] = "diverged"
        return why.astype("<U32")
