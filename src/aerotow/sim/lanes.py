"""The lock-step loop's physics: its teams in lanes, each lane with its own ``mujoco.rollout``
on its own thread (a rollout releases the GIL, so one lane's physics runs while another lane's
Python work does), one rollout call per motion-capture period, a team's call cut only at its own
events. ``Lockstep`` (``aerotow.sim.lockstep``) holds the state these methods read and write."""

from __future__ import annotations

import time

import mujoco
import numpy as np
from mujoco import rollout

_SPEC = int(mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_XFRC_APPLIED)


def _no_clock() -> float:
    return 0.0


class Lane:
    """A contiguous block of teams [a, b) with its own rollout (on the calling thread) and data."""

    def __init__(self, m: mujoco.MjModel, a: int, b: int, k_mocap: int, ncontrol: int):
        self.a, self.b = a, b
        self.rows = np.arange(a, b)
        self.roller = rollout.Rollout(nthread=0)
        self.data = [mujoco.MjData(m)]
        self.models = [m] * (b - a)
        self.ctrl = np.zeros((b - a, k_mocap, ncontrol))
        self.sens = np.empty((b - a, k_mocap, m.nsensordata))
        self.cpu_s = 0.0  # CPU time of the lane's thread in ``_run_lane``, s
        self.physics_cpu_s = 0.0  # of which in its rollouts (the GIL released), s


class LaneStepping:
    """The physics of one command period, lane by lane (mixed into ``Lockstep``)."""

    def _events(self) -> dict[int, list[int]]:
        """Per environment with an event inside this period other than the motion capture (a
        push or fault edge, a command whose latency elapses): its offsets from the period's
        start, 1..K, sorted."""
        k0, K = self.k, self.K
        out: dict[int, set[int]] = {}
        if self._edge_k.shape[1]:
            ed = self._edge_k
            inside = (ed > k0[:, None]) & (ed <= (k0 + K)[:, None])
            for e in np.flatnonzero(inside.any(axis=1)).tolist():
                out[e] = set((ed[e][inside[e]] - k0[e]).tolist())
        if self.k_lat:
            for e in range(self.E):
                end = int(k0[e]) + K
                for due, _ in self.pending[e]:
                    if due <= end:
                        out.setdefault(e, set()).add(due - int(k0[e]))
        return {e: sorted(v) for e, v in out.items()}

    def _run_lane(self, lane: Lane, events: dict[int, list[int]]) -> None:
        """One command period of the lane's teams: per motion-capture period one rollout of all
        of them (a team with an event inside it: again, cut at its events), then the events at
        its end, the forces and the motion-capture sample."""
        clock = time.thread_time if self.timing else _no_clock
        c0 = clock()
        a, b, km, dt = lane.a, lane.b, self.k_mocap, self.dt
        mine = {e: offs for e, offs in events.items() if a <= e < b}
        for j in range(self.n_blocks):
            b0, b1 = j * km, (j + 1) * km
            inner = {e: [o for o in offs if b0 < o < b1] for e, offs in mine.items()}
            starts = {e: self.states[e].copy() for e, offs in inner.items() if offs}
            self._roll(lane, j)
            for e, st in starts.items():
                self._roll_cut(lane, e, j, st, inner[e])
            for e, offs in mine.items():
                if b1 in offs:
                    self._event(e, b1)
            t = (self.k[a:b] + b1) * dt
            self._forces(lane.rows, t, advance=True)
            st = self.states[a:b]
            self.diverged[a:b] |= ~np.isfinite(st).all(axis=1) | (st[:, 0] < t - 0.5 * self.block)
            self._sample(a, b)
        lane.cpu_s += clock() - c0

    def _roll(self, lane: Lane, j: int) -> None:
        """Motion-capture period j of the lane's teams with their inputs and forces held."""
        a, b = lane.a, lane.b
        c = lane.ctrl
        c[:, :, : self._nctrl] = self.nu[a:b].reshape(b - a, 1, -1)
        c[:, :, self._nctrl :] = self.xfrc[a:b].reshape(b - a, 1, -1)
        out = self._blocks[j, a:b]
        clock = time.thread_time if self.timing else _no_clock
        c0 = clock()
        lane.roller.rollout(
            lane.models, lane.data, self.states[a:b], c, control_spec=_SPEC, skip_checks=True,
            nstep=self.k_mocap, state=out, sensordata=lane.sens,
        )  # fmt: skip
        lane.physics_cpu_s += clock() - c0
        self.states[a:b] = out[:, -1]
        self._sens_last[a:b] = lane.sens[:, -1]

    def _roll_cut(self, lane: Lane, e: int, j: int, start: np.ndarray, cuts: list[int]) -> None:
        """Motion-capture period j of team e again from its start, cut at its events inside it
        (offsets ``cuts`` from the period's start, each followed by that event)."""
        km = self.k_mocap
        b0, b1 = j * km, (j + 1) * km
        clock = time.thread_time if self.timing else _no_clock
        done, st = b0, start[None]
        models = lane.models[:1]
        for o in [*cuts, b1]:
            nstep = o - done
            c = np.empty((1, nstep, lane.ctrl.shape[2]))
            c[:, :, : self._nctrl] = self.nu[e].reshape(1, 1, -1)
            c[:, :, self._nctrl :] = self.xfrc[e].reshape(1, 1, -1)
            out = np.empty((1, nstep, len(start)))
            sens = np.empty((1, nstep, self.m.nsensordata))
            c0 = clock()
            lane.roller.rollout(
                models, lane.data, st, c, control_spec=_SPEC, skip_checks=True, nstep=nstep,
                state=out, sensordata=sens,
            )  # fmt: skip
            lane.physics_cpu_s += clock() - c0
            self._blocks[j, e, done - b0 : o - b0] = out[0]
            st = np.ascontiguousarray(out[:, -1])
            self.states[e] = st[0]
            done = o
            if o < b1 and self._event(e, o):
                t = (self.k[e] + o) * self.dt
                self._forces(np.array([e]), np.array([t]), advance=False)
        self._sens_last[e] = sens[0, -1]
