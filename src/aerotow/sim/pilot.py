"""The team's flight computer in a run: motion capture in, commands out.

At each motion-capture sample the ``Pilot`` samples the robots (and, for the payload-aware outer
loop, the payload) with noise and filters their velocities (``sensors.MotionCapture``); at each
command it takes the schedule's reference, shifts it against the payload's swing in the
payload-aware mode (``payload_aware_reference``) and runs the closed loop (``closed_loop``:
avoidance, position control) on the latest estimate. What it computes goes out on the command
link (``link.CommandLink``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from aerotow.control.position import ControllerState, Reference
from aerotow.errors import AerotowError
from aerotow.sim.closed_loop import ClosedLoop
from aerotow.sim.sensors import MotionCapture

if TYPE_CHECKING:
    from aerotow.sim.index import ModelIndex
    from aerotow.sim.setup import Setup


def payload_aware_reference(s: Setup, ref: Reference, t: float, mocap: MotionCapture) -> Reference:
    """The payload-aware outer loop: every setpoint shifted horizontally against the payload's
    offset and with its swing (its motion relative to the commanded motion), at most
    ``s.payload_aware.limit_m``.

    Args:
        s: the run's set-up (its ``payload_aware`` gains and schedule).
        ref: the schedule's reference at ``t``.
        t: time, s.
        mocap: the motion capture (its payload estimate).

    Returns:
        ``ref`` with its targets shifted.
    """
    aware = s.payload_aware
    cmd_pos = s.schedule.commanded(np.array([t - 0.01, t, t + 0.01]))[0]
    want, want_vel = cmd_pos[1], (cmd_pos[2] - cmd_pos[0]) / 0.02
    shift = -aware.kp * (mocap.payload_pos[0] - want) + aware.kd * (mocap.payload_vel[0] - want_vel)
    shift[2] = 0.0
    norm = np.linalg.norm(shift)
    if norm > aware.limit_m:
        shift *= aware.limit_m / norm
    return ref._replace(target=ref.target + shift)


def robot_qpos_view(d: mujoco.MjData, ix: ModelIndex) -> np.ndarray:
    """(n, 6) x y z yaw pitch roll of every robot: a view into ``d.qpos`` (the robots' joints are
    laid out one after another, as ``build_mjcf`` writes them)."""
    q0 = int(ix.robot_qpos[0, 0])
    n = len(ix.robot_qpos)
    if np.array_equal(ix.robot_qpos, q0 + np.arange(6 * n).reshape(n, 6)):
        return d.qpos[q0 : q0 + 6 * n].reshape(n, 6)
    raise AerotowError(
        "robot joints are not contiguous in qpos; the model was not built by build_mjcf"
    )


class Pilot:
    """Motion capture and the closed loop of one run.

    Attributes:
        mocap: the motion capture (``sensors.MotionCapture``): the latest estimate.
        state: the position controller's state (integrators).
    """

    def __init__(
        self,
        s: Setup,
        data: mujoco.MjData,
        streams: list[np.random.SeedSequence],
        state: ControllerState,
        compiled: bool = True,
    ):
        """Args:
        s: the run's set-up.
        data: the run's MuJoCo data (the truth the motion capture samples).
        streams: the run's noise streams (``sensors.noise_streams``): robots' and payload's.
        state: the controller's state at the start (``setup.start_state``).
        compiled: numba's kernels or their pure-Python twins (``aerotow.sim.kernels``).
        """
        ix, dt = s.index, s.model.opt.timestep
        self.s, self.d, self.state = s, data, state
        pq = ix.payload_qpos
        self._payload = data.qpos[pq : pq + 3].reshape(1, 3)  # a view
        self.mocap = MotionCapture(
            s.initial_robots,
            self._payload,
            s.noise.position_m,
            s.noise.attitude_rad,
            s.steps.mocap * dt,
            s.velocity_tau_s,
            streams[0],
            streams[1],
            compiled=compiled,
        )
        self.loop = ClosedLoop(
            s.vehicle, s.gains, s.team.gravity, s.team.radii, s.avoidance, s.steps.command * dt,
            compiled,
        )  # fmt: skip
        self._robots = None if ix.fixed else robot_qpos_view(data, ix)  # x y z yaw pitch roll
        self._held = ix.robot_mocap
        self._aware = s.payload_aware.enabled

    def observe(self) -> None:
        """A motion-capture sample of the robots (and of the payload in the payload-aware mode)."""
        # in place: the arrays handed to the controller are not kept by it
        self.mocap.sample(
            self._robots if self._robots is not None else self.d.mocap_pos[self._held]
        )
        if self._aware:
            self.mocap.sample_payload(self._payload)

    def command(self, t: float) -> np.ndarray:
        """The inputs nu (n, 4) at time ``t`` (s), from the latest estimate; the integrators
        integrate only while the reference is at rest."""
        s, mocap = self.s, self.mocap
        ref = s.schedule.reference(t)
        if self._aware:
            ref = payload_aware_reference(s, ref, t, mocap)
        cmd, self.state = self.loop.command(
            self.state, mocap.pos, mocap.vel, mocap.yaw, ref, integrate=not ref.velocity.any()
        )
        return cmd
