"""Planned robot trajectories as a schedule segment: the simulator follows a plan.

``PlannedTrack`` holds a plan's samples (``aerotow plan`` writes them to ``plan.parquet``): robot
positions, velocities and accelerations, and the cable feedforward lambda_i u_i from the planned
tensions along the planned cables (u_i from the attachment point to the robot). The reference at
time t is the linear interpolation of the samples (100 Hz) shifted to the segment's start; the
payload command is the planned pose. The robots' ends are at rest (the planner's start and goal).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from aerotow.control.position import Reference
from aerotow.errors import AerotowError
from aerotow.model.pose import rotation_from_quaternion, slerp


@dataclass(frozen=True)
class PlannedTrack:
    """t: (k,) s from 0; robots, velocities, accelerations, feedforward: (k, n, 3);
    payload_position: (k, 3) m; payload_quat: (k, 4) w x y z."""

    t: np.ndarray
    robots: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    feedforward: np.ndarray
    payload_position: np.ndarray
    payload_quat: np.ndarray
    t0: float = 0.0
    lead: float = 0.0  # the robots' references are read this far ahead, s (not the payload's)

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def at(self, t0: float, lead: float = 0.0) -> PlannedTrack:
        """The same track starting at schedule time t0 (s), the robots' references read lead
        (s) ahead."""
        return replace(self, t0=t0, lead=lead)

    def reference(self, t: float) -> Reference:
        """The robots' reference at schedule time t: targets, velocities, accelerations,
        feedforward, each (n, 3), read ``lead`` ahead (held at the track's ends)."""
        x = min(max(t - self.t0 + self.lead, 0.0), self.duration)
        k = min(int(np.searchsorted(self.t, x, side="right")) - 1, len(self.t) - 2)
        k = max(k, 0)
        w = (x - self.t[k]) / (self.t[k + 1] - self.t[k])

        def lerp(a: np.ndarray) -> np.ndarray:
            return a[k] + w * (a[k + 1] - a[k])

        return Reference(
            lerp(self.robots),
            lerp(self.velocities),
            lerp(self.accelerations),
            lerp(self.feedforward),
        )

    def commanded(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Payload position (k, 3), quaternion w x y z (k, 4) and robots (k, n, 3) at times."""
        x = np.clip(np.asarray(times) - self.t0, 0.0, self.duration)
        pos = np.stack([np.interp(x, self.t, self.payload_position[:, j]) for j in range(3)], 1)
        quat = slerp(self.t, self.payload_quat, x)
        n = self.robots.shape[1]
        rob = np.stack(
            [
                np.stack([np.interp(x, self.t, self.robots[:, i, j]) for j in range(3)], 1)
                for i in range(n)
            ],
            axis=1,
        )
        return pos, quat, rob


def load_track(path: Path, n: int, attachments_of) -> PlannedTrack:
    """Read ``plan.parquet`` (or a directory holding one) for a team of n robots.

    attachments_of: callable (positions (k, 3), quats (k, 4)) -> (k, n, 3) world attachment points,
    used for the directions of the feedforward."""
    from aerotow.sim.log import column, read_parquet

    path = Path(path)
    if path.is_dir():
        path = path / "plan.parquet"
    try:
        # read_parquet and column: neither pyarrow.dataset nor pandas is loaded for the plan
        tab = read_parquet(path)
    except (OSError, ValueError) as err:
        raise AerotowError(f"trajectory = {str(path)!r}: cannot read the plan: {err}") from None
    cols = set(tab.column_names)
    need = ["t"] + [f"payload_{k}" for k in ("x", "y", "z", "qw", "qx", "qy", "qz")]
    for i in range(n):
        need += [f"robot{i}_{k}" for k in ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az")]
        need.append(f"tension{i}")
    missing = [c for c in need if c not in cols]
    if missing:
        raise AerotowError(
            f"trajectory = {str(path)!r}: not a plan for {n} robots (missing column {missing[0]})"
        )
    import pyarrow as pa

    try:
        tab = tab.select(need).cast(pa.schema([(c, pa.float64()) for c in need]))
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError) as err:
        raise AerotowError(f"trajectory = {str(path)!r}: a column is not numeric: {err}") from None
    d = {c: np.array(column(tab, c), dtype=float) for c in need}
    t = d["t"] - d["t"][0]
    if len(t) < 2 or np.any(np.diff(t) <= 0):
        raise AerotowError(f"trajectory = {str(path)!r}: times must increase")

    def block(suffix: tuple[str, str, str]) -> np.ndarray:
        return np.stack([np.stack([d[f"robot{i}_{s}"] for s in suffix], 1) for i in range(n)], 1)

    q = block(("x", "y", "z"))
    pos = np.stack([d["payload_x"], d["payload_y"], d["payload_z"]], 1)
    quat = np.stack([d["payload_qw"], d["payload_qx"], d["payload_qy"], d["payload_qz"]], 1)
    att = attachments_of(pos, quat)
    u = q - att
    u /= np.linalg.norm(u, axis=2, keepdims=True)
    lam = np.stack([d[f"tension{i}"] for i in range(n)], 1)
    return PlannedTrack(
        t, q, block(("vx", "vy", "vz")), block(("ax", "ay", "az")), lam[..., None] * u, pos, quat
    )


def _attachments_of(team):
    a = team.payload.attachments - team.payload.com

    def f(pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
        R = rotation_from_quaternion(quat)
        return pos[:, None] + np.einsum("kij,nj->kni", R, a)

    return f


def trajectory_segments(
    sc, team, believed, t: float, q_prev, p_prev, ff_prev, feedforward, lead: float = 0.0
):
    """Schedule segments that fly the scenario's planned trajectory from time t (s): the track,
    its robots' references read lead (s) ahead, then a hold at its end. The track must start
    where the schedule is (robots within 1 mm)."""
    from aerotow.model.pose import Pose
    from aerotow.sim.schedule import Segment

    track = load_track(Path(sc.trajectory), team.n, _attachments_of(team)).at(t, lead)
    gap = float(np.abs(track.robots[0] - q_prev).max())
    if gap > 1e-3:
        raise AerotowError(
            f"trajectory = {sc.trajectory!r}: starts {gap:.3g} m from where the robots are before "
            "it (the configuration or the last plan step); it must start there"
        )
    q_end = track.robots[-1]
    R_end = rotation_from_quaternion(track.payload_quat[-1])
    p_end = Pose(track.payload_position[-1].copy(), R_end)
    feedforward(team, p_end, q_end, "trajectory (its end)")
    ff_end = feedforward(believed, p_end, q_end, "trajectory (its end)")
    t1 = t + track.duration
    hold = len(sc.plan) + 1
    return [
        Segment(t, t1, q_prev, q_end, ff_prev, ff_end, p_end, -1, pose_from=p_prev, track=track),
        Segment(t1, t1 + max(sc.hold_s, 1e-9), q_end, q_end, ff_end, ff_end, p_end, hold),
    ]


def flight_report(setup: object, log_path: Path) -> dict:
    """From a run's log: how the payload tracked the planned trajectory (position and orientation
    errors against the plan, the robots' separation, over the track), and the clearance of the
    robots' spheres, cables and plate from the obstacles and walls over the whole flight."""
    import pyarrow.parquet as pq

    from aerotow.sim import columns as logcols
    from aerotow.sim.obstacles import flight_clearance

    n = setup.team.n
    log = pq.read_table(log_path).to_pandas()
    out: dict = {}
    t = log["t"].to_numpy()
    pos = log[logcols.PAYLOAD_POSITION].to_numpy()
    quat = log[logcols.PAYLOAD_QUATERNION].to_numpy()
    rob = np.stack([log[logcols.robot_position(i)].to_numpy() for i in range(n)], 1)
    tracks = [s for s in setup.schedule.segments if s.track is not None]
    sel = np.zeros(len(t), dtype=bool)
    if tracks:
        seg = tracks[0]
        sel = (t >= seg.t0) & (t <= seg.t1)
    if sel.any():  # a run stopped before the track began has nothing to compare
        want_p, want_q, _ = seg.track.commanded(t[sel])
        perr = np.linalg.norm(pos[sel] - want_p, axis=1)
        dq = np.minimum(np.abs(np.sum(quat[sel] * want_q, axis=1)), 1.0)
        aerr = 2 * np.arccos(dq)
        q = rob[sel]
        iu = np.triu_indices(n, 1)
        sep = np.linalg.norm(q[:, iu[0]] - q[:, iu[1]], axis=2).min()
        out["trajectory"] = {
            "t_start_s": seg.t0,
            "t_end_s": seg.t1,
            "samples": int(sel.sum()),
            "payload_position_error_max_m": float(perr.max()),
            "payload_position_error_rms_m": float(np.sqrt(np.mean(perr**2))),
            "payload_orientation_error_max_rad": float(aerr.max()),
            "payload_orientation_error_rms_rad": float(np.sqrt(np.mean(aerr**2))),
            "min_separation_m": float(sep),
        }
    if setup.boxes is not None and len(setup.boxes.lo):
        # airborne rows (payload above its resting height), every 5th: 20 Hz
        k = np.flatnonzero(pos[:, 2] > 0.05)[::5]
        if len(k):
            out["clearance"] = flight_clearance(setup.team, setup.boxes, rob[k], pos[k], quat[k])
    return out
