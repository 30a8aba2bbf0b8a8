"""Teams stepped from outside, one command period at a time: the simulator's loop for learning.

``runner.event_loop`` is an event loop that runs a whole scenario; an environment must hand control
back every command period (50 ms at the 20 Hz link) and take an action. ``Lockstep`` is that loop
cut at the command ticks, for E copies of one ``Setup`` at once: the physics runs on
``mujoco.rollout``'s threads between events (as in ``batch``), and at each event the runner's parts act
on all E teams at once, in the runner's order: commands whose latency has elapsed (the command
link's zero-order hold, ``Disturbances.faulted`` scaling a faulty robot's thrust), pushes, wind
gusts and quadratic drag (as ``ExternalForces`` applies them, with its seeded gust stream, the drag
by ``mjcf.quadratic_drag_wrench`` as in ``batch``), the motion capture (``mocap_update``, the
compiled kernel ``MotionCapture`` calls, with ``MotionCapture``'s noise streams, ``Normals`` and
velocity filter: the same numbers as a run with that seed), and at a command tick the paper's
controller (``ClosedLoop.command`` over all E teams at once) on the schedule's reference, plus a
residual on every robot's position command, or inputs nu given directly. (Per-team objects
called once per team and event cost more than the physics of a 3-robot team: measured.) Each
environment has its own clock, seed and disturbances, and is reset on its own (the others go
on), so a vector environment can autoreset.

Differences from ``runner.event_loop``, on purpose: the controller also acts at t = 0 (the runner
keeps the hover inputs until its first tick at one command period; an action must act from the
first step), and MuJoCo's contact work is never skipped (the runner's gate skips it only where
it cannot change the result). Rollouts do not carry MuJoCo's solver warm start from one call to
the next, so even with the runner's first period (``command_at_start=False``) the two routes
differ by about 1e-5 m; tests compare them on the paper's push and on faults, latency, gusts and
the payload-aware loop.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from types import SimpleNamespace

import mujoco
import numpy as np
from mujoco import rollout

from aerotow.control.position import ControllerState, Reference
from aerotow.errors import AerotowError
from aerotow.sim._estimate_kernel import mocap_update
from aerotow.sim.closed_loop import ClosedLoop
from aerotow.sim.disturbances import Disturbances
from aerotow.sim.mjcf import quadratic_drag_wrench
from aerotow.sim.sensors import Normals, velocity_filter
from aerotow.sim.setup import Setup, start_state

__all__ = ["Lockstep", "StepInfo", "lockstep_unsupported"]

_FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS


def lockstep_unsupported(s: Setup) -> list[str]:
    """What of a ``Setup`` the lock-step loop cannot step (robots held by the motion capture: there
    is nothing to command; a command period that is not a whole number of capture periods)."""
    bad = []
    if s.index.fixed:
        bad.append("robots_fixed")
    if s.steps.command % s.steps.mocap != 0:
        bad.append("rates.command_hz")
    return bad


@dataclass
class StepInfo:
    """What one command period leaves, per environment (leading axis E).

    diverged: (E,) bool, the physics produced a non-finite state or MuJoCo reset it; tensions:
    (E, n) cable tensions at the period's last physics step, N; time: (E,) s, each environment's
    clock."""

    diverged: np.ndarray
    tensions: np.ndarray
    time: np.ndarray


class Lockstep:
    """E copies of the team of ``s``, stepped one command period per ``step``.

    s: the set-up (``aerotow.sim.setup.setup``); n_env: E; nthread: rollout threads;
    command_at_start: False keeps the hover inputs over the first period, as ``runner.event_loop``
    does (then a zero residual reproduces the runner's run; an action at t = 0 is ignored).
    Every environment must be ``reset`` (with its seed and disturbances) before it is stepped.

    State after each call: ``qpos(e)``, ``qvel(e)`` (views into ``states``, (E, nstate) full
    physics); the motion capture's estimate ``pos``, ``vel`` (E, n, 3) m, m/s, ``yaw`` (E, n) rad,
    ``payload_pos``, ``payload_vel`` (E, 3), ``payload_quat_measured`` (E, 4) w x y z (its latest
    sample, drawn at the command tick); ``k`` (E,) physics steps since each reset; ``trace``:
    (E, K, nstate) the state after each physics step of the last period (contacts between command
    ticks are seen in it); ``nu`` (E, n, 4) the inputs applied.
    """

    def __init__(self, s: Setup, n_env: int, nthread: int = 2, command_at_start: bool = True):
        bad = lockstep_unsupported(s)
        if bad:
            raise AerotowError(f"{', '.join(bad)}: not steppable from outside (lock-step loop)")
        if n_env < 1:
            raise AerotowError(f"n_env = {n_env}: must be at least 1")
        self.s, self.E, self.n = s, int(n_env), s.team.n
        self.command_at_start = bool(command_at_start)
        m, ix = s.model, s.index
        # contacts always on (a run of the same set-up may have left its contact gate off)
        m.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        self.m, self.ix = m, ix
        self.dt = float(m.opt.timestep)
        ks = s.steps
        self.K, self.k_mocap, self.k_lat = ks.command, ks.mocap, ks.latency
        self.block = self.k_mocap * self.dt
        self.loop = ClosedLoop(
            s.vehicle, s.gains, s.team.gravity, s.team.radii, s.avoidance, self.K * self.dt
        )
        self.filter_a, self.filter_c = velocity_filter(self.block, s.velocity_tau_s)
        # the start state: the runner's own (``setup.start_state``)
        d = mujoco.MjData(m)
        self.nu0, cs = start_state(s, d)
        self.integral0 = cs.integral
        n, E = self.n, self.E
        self.state0 = np.empty(mujoco.mj_stateSize(m, _FULL))
        mujoco.mj_getState(m, d, self.state0, _FULL)
        off, sizes = 0, {}
        for flag in (mujoco.mjtState.mjSTATE_TIME, mujoco.mjtState.mjSTATE_QPOS,
                     mujoco.mjtState.mjSTATE_QVEL):  # fmt: skip
            sizes[flag] = (off, off + mujoco.mj_stateSize(m, flag))
            off = sizes[flag][1]
        self._q = slice(*sizes[mujoco.mjtState.mjSTATE_QPOS])
        self._v = slice(*sizes[mujoco.mjtState.mjSTATE_QVEL])
        self.states = np.tile(self.state0, (E, 1))
        self.trace = self.states[:, None, :].copy()
        self.nu = np.tile(self.nu0, (E, 1, 1))  # (E, n, 4) inputs applied now
        self.held = self.nu.copy()  # the command in effect, before a fault scales it
        self.xfrc = np.zeros((E, m.nbody, 6))
        self.integral = np.tile(self.integral0, (E, 1))  # (E n, 3)
        self.k = np.zeros(E, dtype=np.int64)
        # the motion capture's estimate of every robot of every team, and of the payloads
        self._pos = np.tile(np.asarray(s.initial_robots, float), (E, 1))  # (E n, 3)
        self._vel = np.zeros((E * n, 3))
        self._yaw = np.zeros(E * n)
        q0 = self.state0[self._q]
        self.payload_pos = np.tile(q0[ix.payload_qpos : ix.payload_qpos + 3], (E, 1))
        self.payload_vel = np.zeros((E, 3))
        self.payload_quat_measured = np.tile(q0[ix.payload_qpos + 3 : ix.payload_qpos + 7], (E, 1))
        self._robot_noise: list[Normals | None] = [None] * E
        self._payload_noise: list[Normals | None] = [None] * E
        self._att_noise: list[Normals | None] = [None] * E
        self._gust_noise: list[Normals | None] = [None] * E
        self.gust = np.zeros((E, n, 3))
        self.wind_force = np.zeros((E, 3))
        self.gust_std = np.zeros(E)
        self.gust_a = np.zeros(E)
        self.blows = np.zeros(E, dtype=bool)
        self.dist: list[Disturbances] = [s.disturbances] * E
        self.edges: list[np.ndarray] = [np.zeros(0, dtype=np.int64)] * E
        self.external = np.zeros(E, dtype=bool)
        self.pending: list[deque] = [deque() for _ in range(E)]
        self.tensions = np.tile(s.tensions, (E, 1)).astype(float)
        self.diverged = np.zeros(E, dtype=bool)
        self.datas = [mujoco.MjData(m) for _ in range(max(1, int(nthread)))]
        self._robot_cols = ix.robot_qpos[:, :4]  # x y z yaw columns of qpos, (n, 4)
        self._pq = ix.payload_qpos
        self._drag = ix.has_quadratic_drag
        self._bodies = np.concatenate([[ix.payload_body], ix.robot_body])

    # ---- views ----------------------------------------------------------------------------------
    def qpos(self, e: int | slice = slice(None)) -> np.ndarray:
        """qpos of environment e (a view), or (E, nq) of all."""
        return self.states[e, self._q]

    def qvel(self, e: int | slice = slice(None)) -> np.ndarray:
        return self.states[e, self._v]

    @property
    def pos(self) -> np.ndarray:
        return self._pos.reshape(self.E, self.n, 3)

    @property
    def vel(self) -> np.ndarray:
        return self._vel.reshape(self.E, self.n, 3)

    @property
    def yaw(self) -> np.ndarray:
        return self._yaw.reshape(self.E, self.n)

    # ---- reset --------------------------------------------------------------------------------
    def reset(self, e: int, seed: int, disturbances: Disturbances | None = None) -> None:
        """Environment e back to the start state with its own noise streams (``seed``, as a run
        with that seed) and disturbances (default: the scenario's); its t = 0 events happen (the
        forces set, the first motion-capture sample taken)."""
        s, n = self.s, self.n
        dist = s.disturbances if disturbances is None else disturbances
        rows = slice(e * n, (e + 1) * n)
        self.states[e] = self.state0
        self.nu[e] = self.held[e] = self.nu0
        self.integral[rows] = self.integral0
        self.xfrc[e] = 0.0
        self.k[e] = 0
        self.pending[e].clear()
        self.diverged[e] = False
        self.tensions[e] = s.tensions
        # the run's streams (robots, payload, gusts: noise_streams) and a fourth for the payload's
        # attitude (spawned after them: the first three are unchanged)
        streams = np.random.SeedSequence(seed).spawn(4)  # [:3] equal noise_streams(seed)
        sp, sa = s.noise.position_m, s.noise.attitude_rad
        self._robot_noise[e] = Normals(np.random.default_rng(streams[0]), (n, 4), [sp] * 3 + [sa])
        self._payload_noise[e] = Normals(np.random.default_rng(streams[1]), (1, 3), sp)
        self._gust_noise[e] = Normals(np.random.default_rng(streams[2]), (n, 3))
        self._att_noise[e] = Normals(np.random.default_rng(streams[3]), (3,), sa)
        self._pos[rows] = s.initial_robots
        self._vel[rows] = 0.0
        self._yaw[rows] = 0.0
        q = self.qpos(e)
        self.payload_pos[e] = q[self._pq : self._pq + 3]
        self.payload_vel[e] = 0.0
        w = dist.wind
        self.gust[e] = 0.0
        self.wind_force[e] = w.force
        self.gust_std[e] = w.gust_std
        self.gust_a[e] = np.exp(-self.block / w.gust_tau)
        self.blows[e] = w.blows
        self.dist[e] = dist
        self.edges[e] = np.array(sorted({round(t / self.dt) for t in dist.edges()}), dtype=np.int64)
        self.external[e] = dist.external(True) or self._drag
        idx = np.array([e])
        if 0 in self.edges[e] and dist.faults:
            self._apply(e, self.held[e].copy(), 0.0)
        self._forces(idx, np.zeros(1), advance=True)
        self._sample(idx)
        self._sample_attitude(idx)

    # ---- one command period ---------------------------------------------------------------
    def step(self, residual: np.ndarray | None = None, nu: np.ndarray | None = None) -> StepInfo:
        """One command period for every environment.

        residual: (E, n, 3) m added to every robot's position command of the paper's controller
        (None: zero); nu: (E, n, 4) the paper's inputs, used instead of the controller (rows of
        NaN: that environment keeps the controller). Returns ``StepInfo``."""
        E, n = self.E, self.n
        cmd = self._command(residual)
        if nu is not None:
            nu = np.asarray(nu, dtype=float).reshape(E, n, 4)
            direct = ~np.isnan(nu).any(axis=(1, 2))
            cmd[direct] = nu[direct]
        times = self.k * self.dt
        off_cache: dict[float, bool] = {}
        for e in range(E):
            if self.k[e] == 0 and not self.command_at_start:
                continue
            t = float(times[e])
            if t not in off_cache:
                off_cache[t] = self.s.schedule.motors_off(t)
            if off_cache[t]:
                self.pending[e].clear()
                self.nu[e] = self.held[e] = 0.0
            elif self.k_lat == 0:
                self._apply(e, cmd[e])
            else:
                self.pending[e].append((int(self.k[e]) + self.k_lat, cmd[e].copy()))
        # the events inside the period, at offsets from its start: motion capture (every team),
        # the edges of pushes and faults, and commands whose latency elapses (per team)
        per_team: dict[int, list[int]] = {}
        for e in range(E):
            k0 = int(self.k[e])
            ed = self.edges[e]
            for off in (ed[(ed > k0) & (ed <= k0 + self.K)] - k0).tolist():
                per_team.setdefault(off, []).append(e)
            for due, _ in self.pending[e]:
                if due <= k0 + self.K:
                    per_team.setdefault(due - k0, []).append(e)
        offs = sorted(set(range(self.k_mocap, self.K + 1, self.k_mocap)) | set(per_team))
        done = 0
        sens = None
        trace = []
        everyone = np.arange(E)
        for off in offs:
            out, sens = self._physics(off - done)
            trace.append(out)
            done = off
            teams = sorted(set(per_team.get(off, [])))
            edge_teams = []
            for e in teams:
                k = int(self.k[e]) + off
                while self.pending[e] and self.pending[e][0][0] <= k:
                    _, c = self.pending[e].popleft()
                    self._apply(e, c, k * self.dt)
                if np.any(self.edges[e] == k):
                    edge_teams.append(e)
                    if self.dist[e].faults:
                        self._apply(e, self.held[e].copy(), k * self.dt)
            mocap = off % self.k_mocap == 0
            t = (self.k + off) * self.dt
            if mocap:
                self._forces(everyone, t, advance=True)
                st = self.states
                self.diverged |= ~np.isfinite(st).all(axis=1) | (st[:, 0] < t - 0.5 * self.block)
                self._sample(everyone)
            elif edge_teams:
                idx = np.array(edge_teams)
                self._forces(idx, t[idx], advance=False)
        self.k += self.K
        self.trace = np.concatenate(trace, axis=1)
        self.tensions[:] = sens[:, self.ix.tension_sensor]
        self._sample_attitude(everyone)
        return StepInfo(self.diverged.copy(), self.tensions.copy(), self.k * self.dt)

    def _apply(self, e: int, nu_e: np.ndarray, t: float | None = None) -> None:
        """Inputs nu (n, 4) on environment e from now (a fault scales its thrust)."""
        t = self.k[e] * self.dt if t is None else t
        self.held[e] = nu_e
        self.nu[e] = self.dist[e].faulted(nu_e, t) if self.dist[e].faults else nu_e

    def _forces(self, idx: np.ndarray, t: np.ndarray, advance: bool) -> None:
        """Pushes, wind and drag on teams ``idx`` at their times t (s), held until the next call
        (``ExternalForces.apply``, over teams); the gusts advance one period when ``advance``."""
        keep = self.external[idx]
        idx, t = idx[keep], np.asarray(t, dtype=float)[keep]
        if len(idx) == 0:
            return
        x = np.zeros((len(idx), self.m.nbody, 6))
        pb = self.ix.payload_body
        for j, e in enumerate(idx.tolist()):
            for p in self.dist[e].pushes:
                if p.time <= t[j] < p.time + p.duration:
                    x[j, pb, :3] += p.force
        blow = self.blows[idx]
        if blow.any():
            b = idx[blow]
            if advance:
                a = self.gust_a[b][:, None, None]
                noise = np.stack([self._gust_noise[e].next() for e in b.tolist()])
                self.gust[b] = (
                    a * self.gust[b] + self.gust_std[b][:, None, None] * np.sqrt(1 - a * a) * noise
                )
            x[np.flatnonzero(blow)[:, None], self.ix.robot_body[None, :], :3] += (
                self.wind_force[b][:, None, :] + self.gust[b]
            )
        if self._drag:
            x[:, self._bodies] += quadratic_drag_wrench(
                self.states[idx, self._q], self.states[idx, self._v], self.ix
            )
        self.xfrc[idx] = x

    def _sample(self, idx: np.ndarray) -> None:
        """A motion-capture sample of teams ``idx`` (robots and payloads), as ``MotionCapture``."""
        n = self.n
        q = self.states[idx, self._q]
        truth = q[:, self._robot_cols].reshape(-1, 4)
        noise = np.concatenate([self._robot_noise[e].next() for e in idx.tolist()])
        rows = (idx[:, None] * n + np.arange(n)).ravel()
        if len(idx) == self.E:
            mocap_update(truth, noise, self._pos, self._vel, self._yaw, self.filter_a,
                         self.filter_c)  # fmt: skip
            pn = np.concatenate([self._payload_noise[e].next() for e in idx.tolist()])
            mocap_update(q[:, self._pq : self._pq + 3], pn, self.payload_pos, self.payload_vel,
                         np.zeros(0), self.filter_a, self.filter_c)  # fmt: skip
            return
        pos, vel, yaw = self._pos[rows], self._vel[rows], self._yaw[rows]
        mocap_update(truth, noise, pos, vel, yaw, self.filter_a, self.filter_c)
        self._pos[rows], self._vel[rows], self._yaw[rows] = pos, vel, yaw
        pp, pv = self.payload_pos[idx], self.payload_vel[idx]
        pn = np.concatenate([self._payload_noise[e].next() for e in idx.tolist()])
        mocap_update(q[:, self._pq : self._pq + 3], pn, pp, pv, np.zeros(0), self.filter_a,
                     self.filter_c)  # fmt: skip
        self.payload_pos[idx], self.payload_vel[idx] = pp, pv

    def _sample_attitude(self, idx: np.ndarray) -> None:
        """The payload's orientation as measured at the command tick: the true quaternion turned
        by a small rotation vector of the attitude noise (rad)."""
        from aerotow.model.pose import quaternion_from_rotvec, quaternion_multiply

        q = self.states[idx, self._q][:, self._pq + 3 : self._pq + 7]
        noise = np.stack([self._att_noise[e].next() for e in idx.tolist()])
        self.payload_quat_measured[idx] = quaternion_multiply(quaternion_from_rotvec(noise), q)

    def _command(self, residual: np.ndarray | None) -> np.ndarray:
        """The paper's controller for every environment at its clock: nu (E, n, 4)."""
        s, E, n = self.s, self.E, self.n
        target = np.empty((E, n, 3))
        tv, ta, ff = np.empty((E, n, 3)), np.empty((E, n, 3)), np.empty((E, n, 3))
        integrate = np.empty(E, dtype=bool)
        cache: dict[float, Reference] = {}
        for e in range(E):
            t = float(self.k[e] * self.dt)
            ref = cache.get(t)
            if ref is None:
                ref = cache[t] = s.schedule.reference(t)
            if s.payload_aware.enabled:
                from aerotow.sim.runner import _payload_aware

                est = SimpleNamespace(
                    payload_pos=self.payload_pos[e : e + 1], payload_vel=self.payload_vel[e : e + 1]
                )
                ref = _payload_aware(s, ref, t, est)
            target[e], tv[e], ta[e], ff[e] = ref
            integrate[e] = not ref.velocity.any()
        if residual is not None:
            target = target + np.asarray(residual, dtype=float).reshape(E, n, 3)
        nu = np.empty((E, n, 4))
        for flag in (True, False):
            sel = np.flatnonzero(integrate == flag)
            if len(sel) == 0:
                continue
            rows = slice(None) if len(sel) == E else (sel[:, None] * n + np.arange(n)).ravel()
            ref = Reference(
                target[sel].reshape(-1, 3), tv[sel].reshape(-1, 3), ta[sel].reshape(-1, 3),
                ff[sel].reshape(-1, 3),
            )  # fmt: skip
            out, cs = self.loop.command(
                ControllerState(self.integral[rows]), self._pos[rows], self._vel[rows],
                self._yaw[rows], ref, integrate=bool(flag),
            )  # fmt: skip
            nu[sel] = out.reshape(len(sel), n, 4)
            self.integral[rows] = cs.integral
        return nu

    def _physics(self, nstep: int) -> tuple[np.ndarray, np.ndarray]:
        """nstep physics steps of every environment with its inputs and forces held; returns the
        states after each step (E, nstep, nstate) and the sensor data of the last (E, nsensor)."""
        E = self.E
        ctrl = self.nu.reshape(E, 1, -1)
        spec = mujoco.mjtState.mjSTATE_CTRL
        if self.external.any():
            spec |= mujoco.mjtState.mjSTATE_XFRC_APPLIED
            ctrl = np.concatenate([ctrl, self.xfrc.reshape(E, 1, -1)], axis=2)
        # held over the steps: rollout tiles the singleton step axis itself
        out = np.empty((E, nstep, self.states.shape[1]))
        sens = np.empty((E, nstep, self.m.nsensordata))
        rollout.rollout(
            self.m, self.datas, self.states, ctrl, control_spec=spec, nstep=nstep,
            state=out, sensordata=sens, persistent_pool=True,
        )  # fmt: skip
        self.states[:] = out[:, -1, :]
        return out, sens[:, -1, :]
