"""Teams stepped from outside, one command period at a time: the simulator's loop for learning.

``runner.simulate`` is an event loop that runs a whole scenario; an environment must hand control
back every command period (50 ms at the 20 Hz link) and take an action. ``Lockstep`` is that loop
cut at the command ticks, for E copies of one ``Setup`` at once: the physics runs on
``mujoco.rollout``'s threads between events (as in ``batch``), and at each event the runner's own
parts act per environment, in the runner's order: commands whose latency has elapsed
(``ClosedLoop`` output held, faults scaled), pushes, wind and drag (``ExternalForces``, seeded),
the motion capture (``MotionCapture``, seeded, the same streams as a run with that seed), and at a
command tick the paper's controller (``ClosedLoop.command`` over all E teams at once) on the
schedule's reference, plus a residual on every robot's position command, or inputs nu given
directly. Each environment has its own clock, seed and disturbances, and is reset on its own
(the others go on), so a vector environment can autoreset.

Differences from ``runner.simulate``, on purpose: the controller also acts at t = 0 (the runner
keeps the hover inputs until its first tick at one command period; an action must act from the
first step), and MuJoCo's contact work is never skipped (the runner's gate skips it only where
it cannot change the result). A test compares a zero-residual run with ``aerotow.sim.run`` on the
same scenario and seed.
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
from aerotow.sim.closed_loop import ClosedLoop
from aerotow.sim.disturbances import Disturbances, ExternalForces
from aerotow.sim.mjcf import set_robot_state
from aerotow.sim.sensors import MotionCapture, Normals, noise_streams
from aerotow.sim.setup import Setup, hover_inputs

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
    command_at_start: False keeps the hover inputs over the first period, as ``runner.simulate``
    does (then a zero residual reproduces the runner's run; an action at t = 0 is ignored).
    Every environment must be ``reset`` (with its seed and disturbances) before it is stepped.
    State after each call, per environment e: ``qpos(e)``, ``qvel(e)``, ``mocap[e]`` (the motion
    capture's estimate of the robots and the payload), ``payload_quat_measured[e]``, ``k[e]``
    (physics steps since its reset); ``trace``: (E, K, nstate) the full-physics state after each
    physics step of the last period (contacts between command ticks are seen in it).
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
        self.m, self.ix = m, ix
        self.dt = float(m.opt.timestep)
        ks = s.steps
        self.K, self.k_mocap, self.k_lat = ks.command, ks.mocap, ks.latency
        self.block = self.k_mocap * self.dt
        self.loop = ClosedLoop(
            s.vehicle, s.gains, s.team.gravity, s.team.radii, s.avoidance, self.K * self.dt
        )
        # the start state, as the runner sets it up
        d = mujoco.MjData(m)
        set_robot_state(d, ix, s.initial_robots)
        mujoco.mj_forward(m, d)
        n = self.n
        self.nu0 = np.zeros((n, 4))
        self.integral0 = np.zeros((n, 3))
        if not s.from_ground:
            self.nu0, cs = hover_inputs(s)
            self.integral0 = cs.integral
            d.ctrl[:] = self.nu0.ravel()
            lagged = np.flatnonzero(m.actuator_actadr >= 0)
            d.act[m.actuator_actadr[lagged]] = d.ctrl[lagged]
        self.state0 = np.empty(mujoco.mj_stateSize(m, _FULL))
        mujoco.mj_getState(m, d, self.state0, _FULL)
        off = 0
        sizes = {}
        for flag in (mujoco.mjtState.mjSTATE_TIME, mujoco.mjtState.mjSTATE_QPOS,
                     mujoco.mjtState.mjSTATE_QVEL):  # fmt: skip
            sizes[flag] = (off, off + mujoco.mj_stateSize(m, flag))
            off = sizes[flag][1]
        self._q = slice(*sizes[mujoco.mjtState.mjSTATE_QPOS])
        self._v = slice(*sizes[mujoco.mjtState.mjSTATE_QVEL])
        E = self.E
        self.states = np.tile(self.state0, (E, 1))
        self.nu = np.tile(self.nu0, (E, 1, 1))  # (E, n, 4) inputs applied now
        self.held = self.nu.copy()  # the command in effect, before a fault scales it
        self.xfrc = np.zeros((E, m.nbody, 6))
        self.integral = np.tile(self.integral0, (E, 1))  # (E n, 3)
        self.k = np.zeros(E, dtype=np.int64)
        self.mocap: list[MotionCapture | None] = [None] * E
        self.forces: list[ExternalForces | None] = [None] * E
        self.dist: list[Disturbances] = [s.disturbances] * E
        self.edges: list[np.ndarray] = [np.zeros(0, dtype=np.int64)] * E
        self.external = np.zeros(E, dtype=bool)
        self.pending: list[deque] = [deque() for _ in range(E)]
        self.payload_quat_measured = np.tile(self.state0[self._q][ix.payload_qpos + 3 :
                                                                   ix.payload_qpos + 7], (E, 1))  # fmt: skip
        self._att_noise: list[Normals | None] = [None] * E
        self.tensions = np.tile(s.tensions, (E, 1)).astype(float)
        self.diverged = np.zeros(E, dtype=bool)
        self.datas = [mujoco.MjData(m) for _ in range(max(1, int(nthread)))]
        self._robot_cols = ix.robot_qpos[:, :4]  # x y z yaw columns of qpos, (n, 4)
        self._pq = ix.payload_qpos
        self._drag = ix.has_quadratic_drag
        self._views = [self._view(e) for e in range(E)]

    # ---- views into the state vectors -------------------------------------------------------
    def qpos(self, e: int | slice = slice(None)) -> np.ndarray:
        """qpos of environment e (a view), or (E, nq) of all."""
        return self.states[e, self._q]

    def qvel(self, e: int | slice = slice(None)) -> np.ndarray:
        return self.states[e, self._v]

    def _view(self, e: int) -> SimpleNamespace:
        """What ``ExternalForces.apply`` reads and writes of an MjData, for environment e: views
        into its state vector and its applied forces."""
        return SimpleNamespace(
            xfrc_applied=self.xfrc[e], qpos=self.states[e, self._q], qvel=self.states[e, self._v]
        )

    # ---- reset --------------------------------------------------------------------------------
    def reset(self, e: int, seed: int, disturbances: Disturbances | None = None) -> None:
        """Environment e back to the start state with its own noise streams (``seed``, as a run
        with that seed) and disturbances (default: the scenario's); its t = 0 events happen (the
        forces set, the first motion-capture sample taken)."""
        s, ix = self.s, self.ix
        dist = s.disturbances if disturbances is None else disturbances
        self.states[e] = self.state0
        self.nu[e] = self.nu0
        self.held[e] = self.nu0
        self.integral[e * self.n : (e + 1) * self.n] = self.integral0
        self.xfrc[e] = 0.0
        self.k[e] = 0
        self.pending[e].clear()
        self.diverged[e] = False
        self.tensions[e] = s.tensions
        streams = noise_streams(seed)
        # a fourth stream for the payload's attitude (the first three are the run's, unchanged)
        att_stream = np.random.SeedSequence(seed).spawn(4)[3]
        q = self.qpos(e)
        self.mocap[e] = MotionCapture(
            s.initial_robots,
            q[self._pq : self._pq + 3].reshape(1, 3),
            s.noise.position_m,
            s.noise.attitude_rad,
            self.block,
            s.velocity_tau_s,
            streams[0],
            streams[1],
        )
        self._att_noise[e] = Normals(np.random.default_rng(att_stream), (3,), s.noise.attitude_rad)
        self.forces[e] = ExternalForces(dist, self.n, streams[2], self.block, ix)
        self.dist[e] = dist
        self.edges[e] = np.array(sorted({round(t / self.dt) for t in dist.edges()}), dtype=np.int64)
        self.external[e] = dist.external(True) or self._drag
        self._events(e, mocap=True, edge=0 in set(self.edges[e].tolist()))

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
        for e in range(E):
            t = self.k[e] * self.dt
            if self.k[e] == 0 and not self.command_at_start:
                continue
            if self.s.schedule.motors_off(t):
                self.pending[e].clear()
                self.nu[e] = self.held[e] = 0.0
                continue
            if self.k_lat == 0:
                self._apply(e, cmd[e])
            else:
                self.pending[e].append((int(self.k[e]) + self.k_lat, cmd[e].copy()))
        # the events inside the period, at offsets from its start
        offs = set(range(self.k_mocap, self.K + 1, self.k_mocap))
        for e in range(E):
            k0 = self.k[e]
            ed = self.edges[e]
            offs.update((ed[(ed > k0) & (ed <= k0 + self.K)] - k0).tolist())
            offs.update(due - int(k0) for due, _ in self.pending[e] if due <= k0 + self.K)
        done = 0
        sens = None
        self._trace = []
        for off in sorted(offs):
            sens = self._physics(off - done)
            done = off
            for e in range(E):
                k = int(self.k[e]) + off
                mocap = off % self.k_mocap == 0
                edge = bool(np.any(self.edges[e] == k))
                while self.pending[e] and self.pending[e][0][0] <= k:
                    _, c = self.pending[e].popleft()
                    self._apply(e, c, k * self.dt)
                if mocap or edge:
                    self._events(e, mocap, edge, k)
        self.k += self.K
        self.trace = np.concatenate(self._trace, axis=1)
        self.tensions[:] = sens[:, self.ix.tension_sensor]
        return StepInfo(self.diverged.copy(), self.tensions.copy(), self.k * self.dt)

    def _apply(self, e: int, nu_e: np.ndarray, t: float | None = None) -> None:
        """Inputs nu (n, 4) on environment e from now (a fault scales its thrust)."""
        t = self.k[e] * self.dt if t is None else t
        self.held[e] = nu_e
        self.nu[e] = self.dist[e].faulted(nu_e, t) if self.dist[e].faults else nu_e

    def _events(self, e: int, mocap: bool, edge: bool, k: int = 0) -> None:
        """The non-command events of environment e at its step k, in the runner's order."""
        t = k * self.dt
        if edge and self.dist[e].faults:
            self._apply(e, self.held[e].copy(), t)
        if self.external[e]:
            self.forces[e].apply(self._views[e], self.ix.payload_body, self.ix.robot_body, t, mocap)
        if not mocap:
            return
        st = self.states[e]
        if not np.isfinite(st).all() or st[0] < t - 0.5 * self.block:
            self.diverged[e] = True
        q = self.qpos(e)
        mc = self.mocap[e]
        mc.sample(q[self._robot_cols])
        mc.sample_payload(q[self._pq : self._pq + 3].reshape(1, 3))
        self.payload_quat_measured[e] = _noisy_quat(
            q[self._pq + 3 : self._pq + 7], self._att_noise[e].next()
        )

    def _command(self, residual: np.ndarray | None) -> np.ndarray:
        """The paper's controller for every environment at its clock: nu (E, n, 4)."""
        s, E, n = self.s, self.E, self.n
        pos = np.concatenate([mc.pos for mc in self.mocap])
        vel = np.concatenate([mc.vel for mc in self.mocap])
        yaw = np.concatenate([mc.yaw for mc in self.mocap])
        target = np.empty((E, n, 3))
        tv, ta, ff = np.empty((E, n, 3)), np.empty((E, n, 3)), np.empty((E, n, 3))
        integrate = np.empty(E, dtype=bool)
        for e in range(E):
            t = self.k[e] * self.dt
            ref = s.schedule.reference(t)
            if s.payload_aware.enabled:
                from aerotow.sim.runner import _payload_aware

                ref = _payload_aware(s, ref, t, self.mocap[e])
            target[e], tv[e], ta[e], ff[e] = ref
            integrate[e] = not ref.velocity.any()
        if residual is not None:
            target = target + np.asarray(residual, dtype=float).reshape(E, n, 3)
        nu = np.empty((E, n, 4))
        for flag in (True, False):
            sel = np.flatnonzero(integrate == flag)
            if len(sel) == 0:
                continue
            rows = (sel[:, None] * n + np.arange(n)).ravel()
            ref = Reference(
                target[sel].reshape(-1, 3), tv[sel].reshape(-1, 3), ta[sel].reshape(-1, 3),
                ff[sel].reshape(-1, 3),
            )  # fmt: skip
            out, cs = self.loop.command(
                ControllerState(self.integral[rows]), pos[rows], vel[rows], yaw[rows], ref,
                integrate=bool(flag),
            )  # fmt: skip
            nu[sel] = out.reshape(len(sel), n, 4)
            self.integral[rows] = cs.integral
        return nu

    def _physics(self, nstep: int) -> np.ndarray:
        """nstep physics steps of every environment with its inputs and forces held; returns the
        sensor data of the last step (E, nsensordata)."""
        E, m = self.E, self.m
        ctrl = self.nu.reshape(E, 1, -1)
        spec = mujoco.mjtState.mjSTATE_CTRL
        if self.external.any():
            spec |= mujoco.mjtState.mjSTATE_XFRC_APPLIED
            ctrl = np.concatenate([ctrl, self.xfrc.reshape(E, 1, -1)], axis=2)
        ctrl = np.repeat(ctrl, nstep, axis=1)
        out, sens = rollout.rollout(
            m, self.datas, self.states, ctrl, control_spec=spec, nstep=nstep,
            persistent_pool=True,
        )  # fmt: skip
        self.states[:] = out[:, -1, :]
        self._trace.append(out)
        return sens[:, -1, :]


def _noisy_quat(q: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """The payload's orientation as measured: the true quaternion w x y z turned by a small
    rotation vector ``noise`` (rad)."""
    from aerotow.model.pose import quaternion_from_rotvec, quaternion_multiply

    return quaternion_multiply(quaternion_from_rotvec(noise), q)
