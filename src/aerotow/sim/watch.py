"""What watches a run while it steps: divergence (MuJoCo's warnings, a reset state, a payload the
team lost) and the progress bar.

``DivergenceWatch`` follows dm_control's ``Physics.check_invalid_state()``: a context manager that
collects MuJoCo's warnings during the stepping instead of printing them, turns them into one line
naming when and what diverged, and shows any other warning once, after the stepping.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

import mujoco
import numpy as np

if TYPE_CHECKING:
    from aerotow.sim.setup import Setup


def divergence_message(
    model: mujoco.MjModel, data: mujoco.MjData, t: float, warnings: list[str]
) -> str:
    """One line: when and what diverged (MuJoCo's warning, the degree of freedom's joint)."""
    what = "the state was reset by MuJoCo"
    for kind, label in (
        (mujoco.mjtWarning.mjWARN_BADQACC, "acceleration"),
        (mujoco.mjtWarning.mjWARN_BADQVEL, "velocity"),
        (mujoco.mjtWarning.mjWARN_BADQPOS, "position"),
    ):
        w = data.warning[kind]
        if w.number:
            dof = int(w.lastinfo)
            joint = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, int(model.dof_jntid[dof]))
            what = f"NaN, Inf or huge {label} at degree of freedom {dof} (joint {joint})"
            break
    else:
        if warnings:
            what = warnings[0].split(". ")[0]
    return f"physics diverged by t = {t:.3f} s: {what}; check forces, masses and the timestep"


def payload_lost(s: Setup, t: float, payload: np.ndarray) -> str | None:
    """Why the run must stop, if the payload (3,) m left the room or is ``s.away_m`` from its
    commanded position at time t (s): the team cannot hold it (a wind beyond what it can reject).
    None while it holds."""
    if s.room is not None and (np.any(payload < s.room[0]) or np.any(payload > s.room[1])):
        return f"the payload left the room at t = {t:.2f} s (at {np.round(payload, 2).tolist()} m)"
    dist = float(np.linalg.norm(payload - s.schedule.payload_position(t)))
    if dist > s.away_m:
        return (
            f"payload {dist:.1f} m from its reference at t = {t:.2f} s (away_m = {s.away_m:g}): "
            "the team cannot hold it"
        )
    return None


class DivergenceWatch:
    """The run's divergence checks, and MuJoCo's warnings held for the time of the stepping.

    Attributes:
        warnings: MuJoCo's warnings so far (kept for the error line, not printed).
        reason: the line that stopped the run (None while it runs on).
    """

    def __init__(self, s: Setup, data: mujoco.MjData, period: float):
        """Args:
        s: the run's set-up (model, room, ``away_m``, schedule).
        data: the run's MuJoCo data.
        period: s between motion-capture samples (MuJoCo resetting the state sets its time back
            by more than half of one).
        """
        self.s, self.m, self.d = s, s.model, data
        self._half = 0.5 * period
        pq = s.index.payload_qpos
        self._payload = data.qpos[pq : pq + 3]  # a view
        self.warnings: list[str] = []
        self.reason: str | None = None
        self._saved = None

    def __enter__(self) -> DivergenceWatch:
        self._saved = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(self.warnings.append)
        return self

    def __exit__(self, *exc) -> None:
        mujoco.set_mju_user_warning(self._saved)
        if self.warnings and self.reason is None:
            # other warnings (e.g. a full constraint buffer) are shown once, after the stepping
            sys.stderr.write(
                f"warning: MuJoCo: {self.warnings[0].strip()} ({len(self.warnings)}x)\n"
            )

    def physics(self, t: float) -> str | None:
        """At a motion-capture sample at ``t`` (s): why the physics diverged, if MuJoCo warned
        (a non-finite or huge acceleration) or reset the state; else None."""
        if self.warnings or self.d.time < t - self._half:
            self.reason = divergence_message(self.m, self.d, t, self.warnings)
        return self.reason

    def hold(self, t: float) -> str | None:
        """At a command at ``t`` (s): why the run must stop if the team lost the payload
        (``payload_lost``); else None."""
        self.reason = payload_lost(self.s, t, self._payload)
        return self.reason


class ProgressBar:
    """A transient rich progress bar over the steps of a run (nothing when not shown); a context
    manager. ``update`` redraws at most every 500 steps."""

    def __init__(self, label: str, total: int, shown: bool = True):
        self._prog = None
        self._next = 0
        if shown:
            from rich.progress import Progress

            self._prog = Progress(transient=True)
            self._task = self._prog.add_task(label, total=total)

    def __enter__(self) -> ProgressBar:
        if self._prog is not None:
            self._prog.start()
        return self

    def __exit__(self, *exc) -> None:
        if self._prog is not None:
            self._prog.stop()

    def update(self, k: int) -> None:
        """The run has done ``k`` steps."""
        if self._prog is not None and k >= self._next:
            self._prog.update(self._task, completed=k)
            self._next = k + 500
