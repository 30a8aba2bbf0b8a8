"""Recording a run: raw samples at the logging rate, converted and summarised a chunk at a time.

Capturing a sample copies a few arrays; turning samples into the log's columns (quaternions of
the robots, taut flags) and updating the statistics (errors, separations, slack and snap events)
happens vectorised per chunk, off the stepping loop's critical path.
"""

from __future__ import annotations

import mujoco
import numpy as np

from aerotow.model.pose import quaternion_from_euler
from aerotow.sim.columns import columns
from aerotow.sim.index import ModelIndex, contact_kinds
from aerotow.sim.log import RunLog
from aerotow.sim.schedule import Schedule

__all__ = ["Recorder", "columns"]


class Recorder:
    """Samples (t, payload state, robot positions and angles, inputs, tensions) into a buffer."""

    def __init__(
        self,
        model: mujoco.MjModel,
        index: ModelIndex,
        n: int,
        schedule: Schedule,
        log: RunLog | None,
        chunk: int = 500,
    ):
        self.m, self.ix, self.n, self.log, self.chunk = model, index, n, log, chunk
        # a sample is one mj_getState (time, qpos, qvel, ctrl and mocap positions, in MuJoCo's
        # order) and a copy of sensordata: two calls; the columns are picked out per chunk
        self._spec = int(
            mujoco.mjtState.mjSTATE_TIME
            | mujoco.mjtState.mjSTATE_QPOS
            | mujoco.mjtState.mjSTATE_QVEL
            | mujoco.mjtState.mjSTATE_CTRL
            | mujoco.mjtState.mjSTATE_MOCAP_POS
        )
        self._nstate = mujoco.mj_stateSize(model, self._spec)
        nq, nv, nu = model.nq, model.nv, model.nu
        self._slices = np.cumsum(
            [1, nq, nv, nu, 3 * model.nmocap]
        )  # time | qpos | qvel | ctrl | mocap
        self.raw = np.empty((chunk, self._nstate))
        self.sens = np.empty((chunk, model.nsensordata))
        self.j = 0
        self.rows = 0
        self.schedule = schedule
        nh = 1 + max(s.hold for s in schedule.segments)
        # per hold: samples, sums of position error, orientation error, worst robot error, max tension
        self.hold_acc = np.zeros((nh, 5))
        self.prev_taut: np.ndarray | None = None
        self.tension_max, self.sep_min, self.pos_err2, self.ang_err2 = 0.0, np.inf, 0.0, 0.0
        self.tension_max_t, self.sep_min_t = 0.0, 0.0  # s: when they were reached
        self.slack_events = self.snap_events = 0
        self.snaps: list[dict] = []
        self._iu = np.triu_indices(n, 1)
        self._series: list[np.ndarray] = []  # (k, 2): t, payload position error (m)
        self._poses: list[np.ndarray] = []  # robots held: (k, 8) t, payload x y z qw qx qy qz
        # contacts per kind (robot-floor, payload-floor, robot-payload, robot-robot): samples in
        # contact, onsets, first onset time
        self._in_contact = np.zeros(4, dtype=bool)
        self._touching = False  # any of _in_contact
        self.contact_samples = np.zeros(4, dtype=int)
        self.contact_onsets = np.zeros(4, dtype=int)
        self.contact_first = [None] * 4

    def record(self, t: float, d: mujoco.MjData) -> None:
        """Capture a sample at simulated time t (s; the step count times the timestep, exact
        where ``d.time`` carries the rounding of many additions)."""
        j = self.j
        row = self.raw[j]
        mujoco.mj_getState(self.m, d, row, self._spec)
        row[0] = t
        self.sens[j] = d.sensordata
        # (in the air no contact is active: nothing to count, and nothing to do, a third of
        # this call's time at 100 Hz inside a 100x real-time loop)
        if d.ncon:
            self._contacts(t, contact_kinds(self.m, d, self.ix))
        elif self._touching:
            self._contacts(t, np.zeros(4, dtype=bool))
        self.j = j + 1
        if self.j == self.chunk:
            self.flush()

    def _contacts(self, t: float, now: np.ndarray) -> None:
        """Count the sample's contacts (``now``: (4,) bool per kind) and their onsets."""
        for k in np.flatnonzero(now & ~self._in_contact):
            self.contact_onsets[k] += 1
            if self.contact_first[k] is None:
                self.contact_first[k] = t
        self.contact_samples += now
        self._in_contact = now
        self._touching = bool(now.any())

    def _columns(self, raw: np.ndarray, sens: np.ndarray):
        """Raw samples -> (t, payload qpos (k, 7), payload qvel (k, 6), robot positions (k, n, 3),
        angles (k, n, 3) yaw pitch roll, inputs (k, n, 4), tensions (k, n))."""
        ix, n, (a, b, c, e, f) = self.ix, self.n, self._slices
        qpos, qvel, ctrl = raw[:, a:b], raw[:, b:c], raw[:, c:e]
        pay_q = qpos[:, ix.payload_qpos : ix.payload_qpos + 7]
        pay_v = qvel[:, ix.payload_qvel : ix.payload_qvel + 6]
        tens = sens[:, ix.tension_sensor]
        if ix.fixed:
            pos = raw[:, e:f].reshape(len(raw), -1, 3)[:, ix.robot_mocap]
            ang = np.zeros_like(pos)
            nu = np.zeros((len(raw), n, 4))
        else:
            q = qpos[:, ix.robot_qpos]  # (k, n, 6): x y z yaw pitch roll
            pos, ang = q[..., :3], q[..., 3:]
            nu = ctrl.reshape(len(raw), n, 4)
        return raw[:, 0], pay_q, pay_v, pos, ang, nu, tens

    def flush(self) -> None:
        if self.j == 0:
            return
        raw, n = self.raw[: self.j], self.n
        t, pay_q, pay_v, pos, ang, nu, tens = self._columns(raw, self.sens[: self.j])
        self.j = 0
        taut = tens > 1e-9
        quat = (
            np.tile([1.0, 0, 0, 0], (len(raw), n, 1))
            if self.ix.fixed
            else quaternion_from_euler(ang[..., 2], ang[..., 1], ang[..., 0])
        )
        robot = np.concatenate([pos, quat, nu, tens[..., None], taut[..., None]], axis=2)
        want_pos, want_quat, want_robots, hold = self.schedule.commanded(t)
        table = np.concatenate(
            [
                t[:, None],
                pay_q,
                pay_v,
                robot.reshape(len(raw), -1),
                want_pos,
                want_quat,
                want_robots.reshape(len(raw), -1),
            ],
            axis=1,
        )
        if self.log is not None:
            self.log.append_block(table)
        # statistics
        prev = taut[:1] if self.prev_taut is None else self.prev_taut[None]
        before = np.concatenate([prev, taut[:-1]])
        self.slack_events += int(np.sum(before & ~taut))
        snaps = ~before & taut
        self.snap_events += int(np.sum(snaps))
        for k in np.flatnonzero(snaps.any(axis=1))[: max(0, 1000 - len(self.snaps))]:
            self.snaps.append({"t": float(t[k]), "cables": np.flatnonzero(snaps[k]).tolist()})
        self.prev_taut = taut[-1]
        k_max = int(np.argmax(tens.max(axis=1)))
        if float(tens[k_max].max()) > self.tension_max:
            self.tension_max, self.tension_max_t = float(tens[k_max].max()), float(t[k_max])
        diff = pos[:, self._iu[0]] - pos[:, self._iu[1]]
        if diff.shape[1]:
            sep = np.sqrt(np.min(np.sum(diff * diff, axis=-1), axis=1))
            k_sep = int(np.argmin(sep))
            if float(sep[k_sep]) < self.sep_min:
                self.sep_min, self.sep_min_t = float(sep[k_sep]), float(t[k_sep])
        perr = np.linalg.norm(pay_q[:, :3] - want_pos, axis=1)
        dq = np.minimum(np.abs(np.sum(pay_q[:, 3:] * want_quat, axis=1)), 1.0)
        aerr = 2.0 * np.arccos(dq)
        self.pos_err2 += float(np.sum(perr**2))
        self._series.append(np.stack([t, perr], axis=1))
        if self.ix.fixed:
            self._poses.append(np.concatenate([t[:, None], pay_q], axis=1))
        self.ang_err2 += float(np.sum(aerr**2))
        rerr = np.linalg.norm(pos - want_robots, axis=2).max(axis=1)
        for h in np.unique(hold[hold >= 0]):
            sel = hold == h
            acc = self.hold_acc[h]
            acc[0] += sel.sum()
            acc[1] += perr[sel].sum()
            acc[2] += aerr[sel].sum()
            acc[3] += rerr[sel].sum()
            acc[4] = max(acc[4], float(tens[sel].max()))
        self.rows += len(raw)

    def stats(self) -> dict:
        self.flush()
        rows = max(self.rows, 1)
        return {
            "payload_position_error_rms_m": float(np.sqrt(self.pos_err2 / rows)),
            "payload_orientation_error_rms_rad": float(np.sqrt(self.ang_err2 / rows)),
            "max_tension_n": self.tension_max,
            "max_tension_t_s": self.tension_max_t,
            "max_tension_phase": self.schedule.phase(self.tension_max_t),
            "max_tension_holds_n": float(self.hold_acc[:, 4].max())
            if self.hold_acc[:, 0].any()
            else None,
            "min_separation_m": float(self.sep_min),
            "min_separation_t_s": self.sep_min_t if np.isfinite(self.sep_min) else None,
            "slack_events": self.slack_events,
            "snap_events": self.snap_events,
            "snaps": self.snaps,
            "log_rows": self.rows,
            "contacts": {
                kind: {
                    "onsets": int(self.contact_onsets[k]),
                    "samples": int(self.contact_samples[k]),
                    "first_s": self.contact_first[k],
                }
                for k, kind in enumerate(
                    ("robot_floor", "payload_floor", "robot_payload", "robot_robot")
                )
            },
        }

    def error_series(self) -> np.ndarray:
        """(k, 2): time (s) and payload position error from the commanded pose (m), every row."""
        self.flush()
        return np.concatenate(self._series) if self._series else np.zeros((0, 2))

    def pose_series(self) -> np.ndarray:
        """(k, 8): t (s), payload position (m) and quaternion (w x y z), every row of a run with
        the robots held (empty otherwise)."""
        self.flush()
        return np.concatenate(self._poses) if self._poses else np.zeros((0, 8))

    def hold_poses(self) -> dict[int, list[float]]:
        """Hold index -> its commanded pose [x, y, z, roll, pitch, yaw] (m, rad)."""
        return {
            s.hold: [*s.pose.position.tolist(), *s.pose.euler().tolist()]
            for s in self.schedule.segments
            if s.hold >= 0
        }
