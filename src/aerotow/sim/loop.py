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

from aerotow.sim.disturbances import ExternalForces
from aerotow.sim.gate import ContactGate
from aerotow.sim.interrupts import Interrupts
from aerotow.sim.kernels import load_compiled, use_compiled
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
    compiled: bool | None = None,
) -> LoopResult:
    """The event loop of one run of ``s`` for ``duration`` s; ``log``: a ``RunLog`` (closed here).

    The loop visits only the steps where something happens (``event_steps``) and lets MuJoCo run
    the steps between them in C; per visit its parts do a handful of array operations, so the
    physics dominates the wall time (see bench/sim.py). ``compiled``: numba's kernels or their
    pure-Python twins, the same numbers (None: by the duration, ``kernels.use_compiled``).
    """
    m, ix, dt = s.model, s.index, s.model.opt.timestep
    compiled = use_compiled(duration, compiled)
    d = mujoco.MjData(m)
    nu, state = start_state(s, d, compiled)
    steps, period, flying = round(duration / dt), s.steps.mocap * dt, not ix.fixed
    streams = noise_streams(seed)
    pilot = Pilot(s, d, streams, state, compiled)
    forces = ExternalForces(s.disturbances, s.team.n, streams[2], period, ix, compiled)
    external = s.disturbances.external(flying) or ix.has_quadratic_drag
    robot_body = ix.robot_body if flying else None
    link = CommandLink(m, d, s.disturbances, s.steps.latency, nu, flying)
    gate = ContactGate(m, d, s.skip_far_contacts, s.boxes, period, compiled)
    watch = DivergenceWatch(s, d, period)
    if compiled:
        load_compiled(s)  # from numba's cache on first use: not in the timing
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
