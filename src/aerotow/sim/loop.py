"""The event loop of a run: MuJoCo steps in C between the steps where something happens.

Physics steps at ``physics.timestep`` with the attitude loop inside it (MuJoCo actuators). Between
steps, events happen at integer step counts (``event_steps``): motion-capture samples, commands,
the edges of faults and pushes, and log rows. Each part owns its update, as in rotorpy's
``simulate.py``: the command link (``link.CommandLink``: the queue, the latency, the faults), the
flight computer (``pilot.Pilot``: motion capture and the closed loop), outside forces
(``disturbances.ExternalForces``), the contact gate (``gate.ContactGate``), the divergence checks
(``watch.DivergenceWatch``), the recorder (``record.Recorder``) and the progress bar; the loop only
says in what order they act. How a run ended is one ``RunEnd`` with the reason kept beside it.
Wall-clock time is measured only to report the real-time factor, over the stepping alone.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from enum import StrEnum

import mujoco
import numpy as np

from aerotow.control.position import ControllerState, Reference
from aerotow.sim._contact_kernel import pair_contact_possible
from aerotow.sim._drag_kernel import add_quadratic_drag
from aerotow.sim._estimate_kernel import mocap_update
from aerotow.sim.disturbances import ExternalForces
from aerotow.sim.gate import ContactGate
from aerotow.sim.interrupts import Interrupts
from aerotow.sim.link import CommandLink
from aerotow.sim.log import RunLog
from aerotow.sim.pilot import Pilot
from aerotow.sim.record import Recorder
from aerotow.sim.scenario import RateSteps
from aerotow.sim.sensors import noise_streams
from aerotow.sim.setup import Setup, start_state
from aerotow.sim.watch import DivergenceWatch, ProgressBar

#: Bit flags of what happens at an event step: motion capture, log, command, the edge of a fault
#: or a push.
MOCAP, LOG, COMMAND, EDGE = 1, 2, 4, 8


class RunEnd(StrEnum):
    """How a run's stepping ended (the reason, a line, is kept beside it in ``LoopResult``)."""

    #: it ran its whole duration
    COMPLETED = "completed"
    #: Ctrl-C or SIGTERM stopped it at an event
    INTERRUPTED = "interrupted"
    #: the physics produced a non-finite or unstable state (MuJoCo warned or reset it)
    DIVERGED = "diverged"
    #: the payload left the room or got ``away_m`` from its reference: the team could not hold it
    LOST = "lost"

    @property
    def failed(self) -> bool:
        """Whether the run stopped because of its physics (diverged or lost): a ``DivergenceError``."""
        return self in (RunEnd.DIVERGED, RunEnd.LOST)


@dataclass
class LoopResult:
    """What the event loop leaves.

    Attributes:
        steps: physics steps done.
        dt: the physics timestep, s.
        wall: wall-clock time of the stepping, s.
        recorder: the run's ``Recorder`` (its statistics and series).
        end: how the stepping ended.
        reason: the line that says why it stopped (None when it completed or was interrupted).
        obstacle_contacts: log samples in contact with a box (None: no boxes).
    """

    steps: int
    dt: float
    wall: float
    recorder: Recorder
    end: RunEnd
    reason: str | None = None
    obstacle_contacts: int | None = None


def event_steps(steps: int, k: RateSteps, edges: list[float], dt: float):
    """Step counts (sorted) at which something happens, and what (bit flags ``MOCAP | LOG |
    COMMAND | EDGE``): motion capture, log and commands at their periods ``k``, the edges of
    faults and pushes (``edges``, s) at the nearest step; the last step always."""
    flags = np.zeros(steps + 1, dtype=np.int64)
    flags[:: k.mocap] |= MOCAP
    flags[:: k.log] |= LOG
    flags[:: k.command] |= COMMAND
    for t in edges:
        if round(t / dt) <= steps:
            flags[round(t / dt)] |= EDGE
    at = np.flatnonzero(flags)
    if at[-1] != steps:
        at = np.append(at, steps)
    return at.tolist(), flags[at].tolist()


def event_loop(
    s: Setup,
    duration: float,
    seed: int,
    log: RunLog | None = None,
    progress: bool = True,
    signals: Interrupts | None = None,
) -> LoopResult:
    """The event loop of one run of ``s`` for ``duration`` s; ``log``: a ``RunLog`` (closed here).

    The loop visits only the steps where something happens (``event_steps``) and lets MuJoCo run
    the steps between them in C; per visit its parts do a handful of array operations, so the
    physics dominates the wall time (see bench/sim.py).
    """
    m, ix, dt = s.model, s.index, s.model.opt.timestep
    d = mujoco.MjData(m)
    nu, state = start_state(s, d)
    steps, period, flying = round(duration / dt), s.steps.mocap * dt, not ix.fixed
    streams = noise_streams(seed)
    pilot = Pilot(s, d, streams, state)
    forces = ExternalForces(s.disturbances, s.team.n, streams[2], period, ix)
    external = s.disturbances.external(flying) or ix.has_quadratic_drag
    robot_body = ix.robot_body if flying else None
    link = CommandLink(m, d, s.disturbances, s.steps.latency, nu, flying)
    gate = ContactGate(m, d, s.skip_far_contacts, s.boxes, period)
    watch = DivergenceWatch(s, d, period)
    _load_kernels(s)  # compiled code loads from numba's cache on first use: not in the timing
    recorder = Recorder(m, ix, s.team.n, s.schedule, log)
    at, what = event_steps(steps, s.steps, s.disturbances.edges(), dt)
    bar = ProgressBar(f"simulating {s.name}", steps, progress and duration > 1.0)
    signals = signals or Interrupts()
    end, t_wall = RunEnd.COMPLETED, time.perf_counter()
    try:
        with _flushed(recorder, log), bar, gate, watch:
            for ev, flag in zip(at, what, strict=True):
                k = link.advance(ev)
                t = k * dt
                if flag & EDGE:
                    link.fault_edge(t)
                if external and flag & (MOCAP | EDGE):
                    forces.apply(d, ix.payload_body, robot_body, t, flag & MOCAP)
                if flag & MOCAP:
                    if watch.physics(t) is not None:
                        end = RunEnd.DIVERGED
                        break
                    gate.update()
                    pilot.observe()
                if flag & COMMAND and flying and k > 0:
                    if s.schedule.motors_off(t):
                        link.cut()
                    elif watch.hold(t) is not None:
                        end = RunEnd.LOST
                        break
                    else:
                        link.send(k, t, pilot.command(t))
                if flag & LOG:
                    recorder.record(t, d)
                    gate.count(d)
                if signals.signum is not None:
                    end = RunEnd.INTERRUPTED
                    break
                bar.update(k)
            wall = time.perf_counter() - t_wall
    except KeyboardInterrupt:
        end, wall = RunEnd.INTERRUPTED, time.perf_counter() - t_wall
    reason = watch.reason if end.failed else None
    return LoopResult(link.step, dt, wall, recorder, end, reason, gate.obstacle_contacts)


@contextmanager
def _flushed(recorder: Recorder, log: RunLog | None) -> Iterator[None]:
    """The recorder's last chunk written and the log closed however the stepping ends."""
    try:
        yield
    finally:
        try:
            recorder.flush()
        finally:
            if log is not None:
                log.close()


def _load_kernels(s: Setup) -> None:
    """Every compiled kernel the run calls, called once on small arrays (numba loads them)."""
    from aerotow.control.avoidance import repulsion
    from aerotow.control.position import PIDGains, position_control

    z = np.zeros((2, 3))
    mocap_update(z, z, z.copy(), z.copy(), np.zeros(0), 0.5, 1.0)
    # the types the run passes (MuJoCo's geom ids are int32): one specialisation to load
    ids = np.zeros(1, dtype=np.int32)
    pair_contact_possible(
        z, np.zeros((2, 9)), np.zeros(2, dtype=np.int32), z.copy(), ids, ids, np.ones(2),
        np.zeros(1, dtype=bool), np.zeros(3), 0.01, 1.0, 0.1,
    )  # fmt: skip
    c3 = np.zeros(3)
    add_quadratic_drag(
        np.zeros((2, 6)), np.zeros(7), np.zeros(6), 0, 0, 1, np.zeros(1, dtype=np.int64),
        np.zeros((1, 6), dtype=np.int32), c3, c3, c3,
    )  # fmt: skip
    repulsion(z, np.ones(2), velocities=z)
    position_control(
        s.vehicle, PIDGains(), ControllerState(), z, z, np.zeros(2), Reference(z, z, z, z),
        dt=0.05, gravity=9.81,
    )  # fmt: skip
