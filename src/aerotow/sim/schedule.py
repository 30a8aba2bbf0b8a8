"""The team's reference over time: configurations joined by rest-to-rest transitions, and holds.

A schedule is a list of segments; in each the robots' reference moves from configuration A to B
along a quintic smoothstep w(s) = s^3 (10 - 15 s + 6 s^2) (zero velocity and acceleration at both
ends) and the cable feedforward blends with the same weight. Holds keep a configuration; metrics
are taken over the second half of each hold, after the transition's transient.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aerotow.control.position import Reference
from aerotow.model.pose import (
    Pose,
    quaternion_from_rotation,
    quaternion_from_rotvec,
    quaternion_inverse,
    quaternion_multiply,
    rotvec_from_quaternion,
)


def smoothstep(s: np.ndarray | float) -> np.ndarray | float:
    """w(s) clipped to [0, 1]; arrays or Python floats (the 20 Hz reference: no numpy overhead)."""
    s = np.clip(s, 0.0, 1.0) if isinstance(s, np.ndarray) else min(max(s, 0.0), 1.0)
    return s**3 * (10 - 15 * s + 6 * s * s)


def smoothstep_rates(s: float) -> tuple[float, float]:
    """dw/ds and d2w/ds2 of the quintic smoothstep (zero outside [0, 1])."""
    if s <= 0.0 or s >= 1.0:
        return 0.0, 0.0
    return 30 * s * s * (1 - s) ** 2, 60 * s * (1 - s) * (1 - 2 * s)


@dataclass(frozen=True)
class Segment:
    t0: float
    t1: float
    q_from: np.ndarray  # (n, 3) m
    q_to: np.ndarray
    ff_from: np.ndarray  # (n, 3) N
    ff_to: np.ndarray
    pose: Pose  # the payload pose commanded during this segment (its end pose)
    hold: int  # index of the hold, or -1 for a transition
    ff_span: float = 0.0  # m: if > 0, the feedforward is complete once the robots rose this much
    pose_from: Pose | None = None  # payload pose at the start (moves): the command is interpolated
    motors_off: bool = False  # landed: the robots' thrust is cut
    track: object | None = None  # a planned trajectory (aerotow.sim.trajectory.PlannedTrack)


@dataclass(frozen=True)
class Schedule:
    segments: tuple[Segment, ...]

    @property
    def end(self) -> float:
        return self.segments[-1].t1 if self.segments else 0.0

    def _index(self, t: float) -> int:
        for k, seg in enumerate(self.segments):
            if t < seg.t1:
                return k
        return len(self.segments) - 1

    def motors_off(self, t: float) -> bool:
        """True while the schedule has the robots landed with their motors off."""
        return self.segments[self._index(t)].motors_off

    def reference(self, t: float) -> Reference:
        """The robots' reference at time t (s): targets (n, 3) m, velocities (n, 3) m/s,
        accelerations (n, 3) m/s^2, feedforward (n, 3) N (a named tuple, in that order)."""
        seg = self.segments[self._index(t)]
        if seg.track is not None:
            return seg.track.reference(t)
        T = max(seg.t1 - seg.t0, 1e-12)
        x = float((t - seg.t0) / T)
        w = smoothstep(x)
        dw, ddw = smoothstep_rates(x)
        delta = seg.q_to - seg.q_from
        wf = w if seg.ff_span <= 0 else min(1.0, w * float(np.abs(delta).max()) / seg.ff_span)
        return Reference(
            seg.q_from + w * delta,
            dw / T * delta,
            ddw / T**2 * delta,
            seg.ff_from + wf * (seg.ff_to - seg.ff_from),
        )

    def phase(self, t: float) -> str:
        """The name of the phase at time t (s), as ``aerotow.report.timeline.phases`` names it:
        "take-off", "hold k", "move to pose k", "set-down" or "landing" (the last segment lasts
        to the end of the run)."""
        segs = self.segments
        k = self._index(t)
        s = segs[k]
        if s.hold >= 0:
            return f"hold {s.hold}"
        first = next((j for j, g in enumerate(segs) if g.hold >= 0), len(segs))
        last = max((j for j, g in enumerate(segs) if g.hold >= 0), default=-1)
        if k < first:
            return "take-off"
        if k > last:
            return "set-down" if (s.ff_from.any() or s.ff_to.any()) else "landing"
        return f"move to pose {segs[k + 1].hold}" if k + 1 < len(segs) else "move"

    def payload_position(self, t: float) -> np.ndarray:
        """(3,) m: the payload position commanded at time t (s), as ``commanded`` gives it, for
        one time (cheap enough for every command update)."""
        seg = self.segments[self._index(t)]
        if seg.track is not None:
            return seg.track.commanded(np.array([t]))[0][0]
        if seg.pose_from is None:
            return seg.pose.position
        x = float((t - seg.t0) / max(seg.t1 - seg.t0, 1e-12))
        w = float(smoothstep(x))
        return seg.pose_from.position + w * (seg.pose.position - seg.pose_from.position)

    def commanded(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """For sample times (k,): payload position (k, 3), quaternion w x y z (k, 4), robot
        references (k, n, 3), and the hold index (k,) where the sample lies in the second half of a
        hold (else -1)."""
        ends = np.array([s.t1 for s in self.segments])
        idx = np.minimum(np.searchsorted(ends, times, side="right"), len(self.segments) - 1)
        t0 = np.array([s.t0 for s in self.segments])[idx]
        t1 = ends[idx]
        wk = smoothstep((times - t0) / np.maximum(t1 - t0, 1e-12))
        w = wk[:, None, None]
        qa = np.array([s.q_from for s in self.segments])[idx]
        qb = np.array([s.q_to for s in self.segments])[idx]
        hold = np.array([s.hold for s in self.segments])[idx]
        late = times >= 0.5 * (t0 + t1)
        # payload command: the segment's pose, interpolated (position by w, rotation by slerp) on moves
        pos = np.empty((len(times), 3))
        quats = np.empty((len(times), 4))
        robots = qa + w * (qb - qa)
        for k in np.unique(idx):
            seg = self.segments[k]
            sel = idx == k
            if seg.track is not None:
                pos[sel], quats[sel], robots[sel] = seg.track.commanded(times[sel])
                continue
            end_q = quaternion_from_rotation(seg.pose.rotation)
            if seg.pose_from is None:
                pos[sel] = seg.pose.position
                quats[sel] = end_q
                continue
            ws = wk[sel]
            pos[sel] = seg.pose_from.position + ws[:, None] * (
                seg.pose.position - seg.pose_from.position
            )
            start_q = quaternion_from_rotation(seg.pose_from.rotation)
            rel = rotvec_from_quaternion(quaternion_multiply(end_q, quaternion_inverse(start_q)))
            quats[sel] = quaternion_multiply(quaternion_from_rotvec(ws[:, None] * rel), start_q)
        return pos, quats, robots, np.where(late & (hold >= 0), hold, -1)
