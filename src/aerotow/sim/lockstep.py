"""Teams stepped from outside, one command period at a time: the simulator's loop for learning.

``loop.event_loop`` is an event loop that runs a whole scenario; an environment must hand control
back every command period (50 ms at the 20 Hz link) and take an action. ``Lockstep`` is that loop
cut at the command ticks, for E copies of one ``Setup`` at once: the physics runs on
``mujoco.rollout`` between events (as in ``batch``), and at each event the runner's parts act
on all E teams at once, in the runner's order: commands whose latency has elapsed (the command
link's zero-order hold, ``Disturbances.faulted`` scaling a faulty robot's thrust), pushes, wind
gusts and quadratic drag (as ``ExternalForces`` applies them, with its seeded gust stream, the drag
by ``mjcf.quadratic_drag_wrench`` as in ``batch``), the motion capture (``mocap_update``, the
compiled kernel ``MotionCapture`` calls, with ``MotionCapture``'s noise streams, ``Normals`` and
velocity filter: the same numbers as a run with that seed), and at a command tick the paper's
controller (``ClosedLoop.command`` over all E teams at once) on the schedule's reference, plus a
residual on every robot's position command, or inputs nu given directly. (Per-team objects
called once per team and event cost more than the physics of a 3-robot team: measured; so the
noise streams, pushes, references and events are arrays over the teams.) Each environment has its
own clock, seed and disturbances, and is reset on its own (the others go on), so a vector
environment can autoreset.

Where the time goes: the physics stops at every motion-capture sample (the drag and the gusts are
held over a sample period and set from the state there, as the runner does), so one command
period is ``command / mocap`` (5) rollout calls of ``mocap`` (10) steps for every team; a push
edge or a command whose latency elapses inside a sample period splits only that team's call. The
teams are split into ``nthread`` lanes (contiguous blocks of teams), each with its own
``mujoco.rollout.Rollout`` and ``MjData`` on its own thread: the rollout releases the GIL, so
while one lane's physics runs the other lane's Python work between its samples (forces, motion
capture) runs, and both cores stay busy. (A single rollout call on two threads leaves the second
core idle during all the Python work between calls.) A team's numbers do not depend on its lane
or on the other teams' events.

Differences from ``loop.event_loop``, on purpose: the controller also acts at t = 0 (the runner
keeps the hover inputs until its first tick at one command period; an action must act from the
first step), and MuJoCo's contact work is never skipped (the runner's gate skips it only where
it cannot change the result). Rollouts do not carry MuJoCo's solver warm start from one call to
the next, so even with the runner's first period (``command_at_start=False``) the two routes
differ by about 1e-5 m; tests compare them on the paper's push and on faults, latency, gusts and
the payload-aware loop.
"""

from __future__ import annotations

from collections import deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from itertools import pairwise
from types import SimpleNamespace

import mujoco
import numpy as np

from aerotow.control.position import ControllerState, Reference
from aerotow.errors import AerotowError
from aerotow.sim._estimate_kernel import mocap_update
from aerotow.sim.closed_loop import ClosedLoop
from aerotow.sim.disturbances import Disturbances
from aerotow.sim.lanes import _SPEC, Lane, LaneStepping
from aerotow.sim.mjcf import quadratic_drag_wrench
from aerotow.sim.sensors import NormalStreams, velocity_filter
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


class Lockstep(LaneStepping):
    """E copies of the team of ``s``, stepped one command period per ``step``.

    s: the set-up (``aerotow.sim.setup.setup``); n_env: E; nthread: lanes of teams stepped on
    their own threads (at most E; 1: all on the calling thread); command_at_start: False keeps
    the hover inputs over the first period, as ``loop.event_loop`` does (then a zero residual
    reproduces the runner's run; an action at t = 0 is ignored). Every environment must be
    ``reset`` (with its seed and disturbances) before it is stepped.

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
        if nthread < 1:
            raise AerotowError(f"nthread = {nthread}: must be at least 1")
        self.s, self.E, self.n = s, int(n_env), s.team.n
        self.command_at_start = bool(command_at_start)
        m, ix = s.model, s.index
        # contacts always on (a run of the same set-up may have left its contact gate off)
        m.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        self.m, self.ix = m, ix
        self.dt = float(m.opt.timestep)
        ks = s.steps
        self.K, self.k_mocap, self.k_lat = ks.command, ks.mocap, ks.latency
        self.n_blocks = self.K // self.k_mocap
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
        nstate = len(self.state0)
        self.states = np.tile(self.state0, (E, 1))
        # the states after each physics step of the period, block by block: [j, a:b] is one
        # lane's rollout output (contiguous), ``trace`` the (E, K, nstate) view of it
        self._blocks = np.empty((self.n_blocks, E, self.k_mocap, nstate))
        self._trace: np.ndarray | None = self.states[:, None, :].copy()
        self._sens_last = np.zeros((E, m.nsensordata))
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
        # the run's noise streams per environment (robots, payload, gusts) and the payload's
        # attitude
        self._robot_noise = NormalStreams(E, (n, 4))
        self._payload_noise = NormalStreams(E, (1, 3))
        self._gust_noise = NormalStreams(E, (n, 3))
        self._att_noise = NormalStreams(E, (3,))
        self.gust = np.zeros((E, n, 3))
        self.wind_force = np.zeros((E, 3))
        self.gust_std = np.zeros(E)
        self.gust_a = np.zeros(E)
        self.blows = np.zeros(E, dtype=bool)
        self.dist: list[Disturbances] = [s.disturbances] * E
        self.faults = np.zeros(E, dtype=bool)
        # pushes (start, end, force) and event steps (push and fault edges) per environment,
        # padded (start inf: no push; step -1: no edge)
        self._push_t0 = np.full((E, 0), np.inf)
        self._push_t1 = np.full((E, 0), np.inf)
        self._push_f = np.zeros((E, 0, 3))
        self._edge_k = np.full((E, 0), -1, dtype=np.int64)
        self.edges: list[np.ndarray] = [np.zeros(0, dtype=np.int64)] * E
        self.external = np.zeros(E, dtype=bool)
        self.pending: list[deque] = [deque() for _ in range(E)]
        self.tensions = np.tile(s.tensions, (E, 1)).astype(float)
        self.diverged = np.zeros(E, dtype=bool)
        self._robot_cols = ix.robot_qpos[:, :4]  # x y z yaw columns of qpos, (n, 4)
        self._pq = ix.payload_qpos
        self._drag = ix.has_quadratic_drag
        self._bodies = np.concatenate([[ix.payload_body], ix.robot_body])
        self._nctrl = m.nu
        ncontrol = mujoco.mj_stateSize(m, _SPEC)
        cuts = np.linspace(0, E, min(int(nthread), E) + 1).round().astype(int)
        self._lanes = [Lane(m, a, b, self.k_mocap, ncontrol) for a, b in pairwise(cuts)]
        self._pool = (
            ThreadPoolExecutor(len(self._lanes) - 1, thread_name_prefix="lockstep")
            if len(self._lanes) > 1
            else None
        )
        self._refs: dict[int, tuple] = {}  # the schedule's reference and motors-off per step
        # count each lane's CPU time (``lane_cpu``; a thread's clock costs a few microseconds a
        # read here, so only when asked, as the benchmark does)
        self.timing = False
        self._everyone = np.arange(E)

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

    @property
    def trace(self) -> np.ndarray:
        """(E, K, nstate) the state after each physics step of the last period."""
        if self._trace is None:
            E, nb, km, ns = self.E, self.n_blocks, self.k_mocap, self.states.shape[1]
            self._trace = self._blocks.transpose(1, 0, 2, 3).reshape(E, nb * km, ns)
        return self._trace

    def lane_cpu(self) -> np.ndarray:
        """(lanes, 2): CPU seconds each lane's thread has spent stepping its teams while
        ``timing`` was on, and of those in its rollouts (where the GIL is released). For the
        benchmark: what two free cores would make of the work (``bench/envs.py``)."""
        return np.array([[ln.cpu_s, ln.physics_cpu_s] for ln in self._lanes])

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
        self._robot_noise.reset(e, np.random.default_rng(streams[0]), [sp] * 3 + [sa])
        self._payload_noise.reset(e, np.random.default_rng(streams[1]), sp)
        self._gust_noise.reset(e, np.random.default_rng(streams[2]))
        self._att_noise.reset(e, np.random.default_rng(streams[3]), sa)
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
        self.faults[e] = bool(dist.faults)
        self._set_pushes(e, dist)
        self.edges[e] = np.array(sorted({round(t / self.dt) for t in dist.edges()}), dtype=np.int64)
        q_e = len(self.edges[e])
        if q_e > self._edge_k.shape[1]:
            self._edge_k = np.pad(self._edge_k, ((0, 0), (0, q_e - self._edge_k.shape[1])),
                                  constant_values=-1)  # fmt: skip
        self._edge_k[e] = -1
        self._edge_k[e, :q_e] = self.edges[e]
        self.external[e] = dist.external(True) or self._drag
        idx = np.array([e])
        if 0 in self.edges[e] and dist.faults:
            self._apply(e, self.held[e].copy(), 0.0)
        self._forces(idx, np.zeros(1), advance=True)
        self._sample(e, e + 1)
        self._sample_attitude(idx)

    def _set_pushes(self, e: int, dist: Disturbances) -> None:
        """Environment e's pushes into the padded arrays (start, end: s; force: N)."""
        grow = len(dist.pushes) - self._push_t0.shape[1]
        if grow > 0:
            self._push_t0 = np.pad(self._push_t0, ((0, 0), (0, grow)), constant_values=np.inf)
            self._push_t1 = np.pad(self._push_t1, ((0, 0), (0, grow)), constant_values=np.inf)
            self._push_f = np.pad(self._push_f, ((0, 0), (0, grow), (0, 0)))
        self._push_t0[e], self._push_t1[e], self._push_f[e] = np.inf, np.inf, 0.0
        for j, p in enumerate(dist.pushes):
            self._push_t0[e, j] = p.time
            self._push_t1[e, j] = p.time + p.duration
            self._push_f[e, j] = p.force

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
        self._issue(cmd)
        events = self._events()
        if self._pool is None:
            self._run_lane(self._lanes[0], events)
        else:
            # the other lanes on the pool's threads, the first on this one; each lane's physics
            # releases the GIL, so one lane's Python work runs while another's physics does
            futures = [self._pool.submit(self._run_lane, ln, events) for ln in self._lanes[1:]]
            try:
                self._run_lane(self._lanes[0], events)
            finally:
                for f in futures:
                    f.result()
        self.k += self.K
        self._trace = None
        self.tensions[:] = self._sens_last[:, self.ix.tension_sensor]
        self._sample_attitude(self._everyone)
        return StepInfo(self.diverged.copy(), self.tensions.copy(), self.k * self.dt)

    def _reference(self, k: int) -> tuple:
        """The schedule at step k (memoised: the schedule is fixed): motors off, and the
        reference's target, velocity, acceleration, feedforward (each (n, 3)), integrate."""
        out = self._refs.get(k)
        if out is None:
            t = float(np.int64(k) * self.dt)
            sch = self.s.schedule
            ref = sch.reference(t)
            parts = [np.broadcast_to(np.asarray(x, dtype=float), (self.n, 3)) for x in ref]
            out = self._refs[k] = (sch.motors_off(t), *parts, not ref.velocity.any())
        return out

    def _issue(self, cmd: np.ndarray) -> None:
        """The command of this tick into the link: applied now (no latency), or queued; motors
        off where the schedule says so."""
        k = self.k
        act = self._everyone if self.command_at_start else np.flatnonzero(k != 0)
        if len(act) == 0:
            return
        off = np.array([self._reference(x)[0] for x in k[act].tolist()], dtype=bool)
        if off.any():
            stop = act[off]
            for e in stop.tolist():
                self.pending[e].clear()
            self.nu[stop] = self.held[stop] = 0.0
            act = act[~off]
        if self.k_lat == 0:
            self.held[act] = cmd[act]
            self.nu[act] = cmd[act]
            for e in act[self.faults[act]].tolist():
                self._apply(e, cmd[e])
        else:
            for e in act.tolist():
                self.pending[e].append((int(k[e]) + self.k_lat, cmd[e].copy()))

    def _event(self, e: int, off: int) -> bool:
        """Team e's events at offset ``off`` of the period: commands whose latency elapsed take
        effect, a fault edge rescales the thrust. True at a push or fault edge."""
        k = int(self.k[e]) + off
        while self.pending[e] and self.pending[e][0][0] <= k:
            _, c = self.pending[e].popleft()
            self._apply(e, c, k * self.dt)
        edge = bool(np.any(self.edges[e] == k))
        if edge and self.faults[e]:
            self._apply(e, self.held[e].copy(), k * self.dt)
        return edge

    def _apply(self, e: int, nu_e: np.ndarray, t: float | None = None) -> None:
        """Inputs nu (n, 4) on environment e from now (a fault scales its thrust)."""
        t = self.k[e] * self.dt if t is None else t
        self.held[e] = nu_e
        self.nu[e] = self.dist[e].faulted(nu_e, t) if self.faults[e] else nu_e

    def _forces(self, idx: np.ndarray, t: np.ndarray, advance: bool) -> None:
        """Pushes, wind and drag on teams ``idx`` at their times t (s), held until the next call
        (``ExternalForces.apply``, over teams); the gusts advance one period when ``advance``."""
        keep = self.external[idx]
        if not keep.all():
            idx, t = idx[keep], np.asarray(t, dtype=float)[keep]
        if len(idx) == 0:
            return
        x = np.zeros((len(idx), self.m.nbody, 6))
        pb = self.ix.payload_body
        t0, t1, f = self._push_t0[idx], self._push_t1[idx], self._push_f[idx]
        for j in range(t0.shape[1]):  # in the order of the pushes, as the runner adds them
            on = (t0[:, j] <= t) & (t < t1[:, j])
            if on.any():
                x[on, pb, :3] += f[on, j]
        blow = self.blows[idx]
        if blow.any():
            b = idx[blow]
            if advance:
                a = self.gust_a[b][:, None, None]
                noise = self._gust_noise.next(b)
                self.gust[b] = (
                    a * self.gust[b] + self.gust_std[b][:, None, None] * np.sqrt(1 - a * a) * noise
                )
            x[np.flatnonzero(blow)[:, None], self.ix.robot_body[None, :], :3] += (
                self.wind_force[b][:, None, :] + self.gust[b]
            )
        if self._drag:
            st = self.states[idx]
            x[:, self._bodies] += quadratic_drag_wrench(st[:, self._q], st[:, self._v], self.ix)
        self.xfrc[idx] = x

    def _sample(self, a: int, b: int) -> None:
        """A motion-capture sample of teams a..b-1 (robots and payloads), as ``MotionCapture``
        (in place on views of the estimate)."""
        n = self.n
        rows = np.arange(a, b)
        q = self.states[a:b, self._q]
        truth = q[:, self._robot_cols].reshape(-1, 4)
        noise = self._robot_noise.next(rows).reshape(-1, 4)
        mocap_update(truth, noise, self._pos[a * n : b * n], self._vel[a * n : b * n],
                     self._yaw[a * n : b * n], self.filter_a, self.filter_c)  # fmt: skip
        pn = self._payload_noise.next(rows).reshape(-1, 3)
        mocap_update(q[:, self._pq : self._pq + 3], pn, self.payload_pos[a:b],
                     self.payload_vel[a:b], np.zeros(0), self.filter_a, self.filter_c)  # fmt: skip

    def _sample_attitude(self, idx: np.ndarray) -> None:
        """The payload's orientation as measured at the command tick: the true quaternion turned
        by a small rotation vector of the attitude noise (rad)."""
        from aerotow.model.pose import quaternion_from_rotvec, quaternion_multiply

        q = self.states[idx, self._q][:, self._pq + 3 : self._pq + 7]
        noise = self._att_noise.next(idx)
        self.payload_quat_measured[idx] = quaternion_multiply(quaternion_from_rotvec(noise), q)

    def _command(self, residual: np.ndarray | None) -> np.ndarray:
        """The paper's controller for every environment at its clock: nu (E, n, 4)."""
        s, E, n = self.s, self.E, self.n
        ks, inv = np.unique(self.k, return_inverse=True)
        refs = [self._reference(x) for x in ks.tolist()]
        target, tv, ta, ff = (np.stack([r[i] for r in refs])[inv] for i in range(1, 5))
        integrate = np.array([r[5] for r in refs], dtype=bool)[inv]
        if s.payload_aware.enabled:
            from aerotow.sim.pilot import payload_aware_reference

            for e in range(E):
                t = float(self.k[e] * self.dt)
                est = SimpleNamespace(
                    payload_pos=self.payload_pos[e : e + 1], payload_vel=self.payload_vel[e : e + 1]
                )
                ref = Reference(target[e], tv[e], ta[e], ff[e])
                target[e], tv[e], ta[e], ff[e] = payload_aware_reference(s, ref, t, est)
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
