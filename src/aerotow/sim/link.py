"""The command link: what the controller sends reaches the motors after the latency, faults and all.

A command computed at step k is applied at step k + latency and held (zero-order hold) until the
next one lands. Commands wait in a first-in first-out queue: they are sent in step order and share
one latency, so they land in the order they were sent, each at its own step (the physics is
stepped up to that step first, not to the next event). Faults act at the motors: every command
applied passes through ``Disturbances.faulted`` at the time it is applied, and a fault's start or
end re-applies the command held. Robots held still (MuJoCo mocap bodies) have no motors: the link
applies nothing then.
"""

from __future__ import annotations

from collections import deque

import mujoco
import numpy as np

from aerotow.sim.disturbances import Disturbances


class CommandLink:
    """The link between the controller and the robots' motors of one run.

    Attributes:
        latency: steps from a command's computation to its application (0: the same step).
        nu: (n, 4) the inputs held at the motors (before faults), dimensionless.
        pending: (step it applies at, nu) of the commands in flight, oldest first.
        flying: whether the robots have motors (False: robots held still, nothing applied).
        step: the physics steps done (the link steps the physics: commands land between steps).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        disturbances: Disturbances,
        latency: int,
        nu: np.ndarray,
        flying: bool = True,
    ):
        """Args:
        model, data: the run's MuJoCo model and data (``data.ctrl`` is what the link writes).
        disturbances: the run's faults (``Disturbances.faulted``).
        latency: steps from a command's computation to its application, >= 0.
        nu: (n, 4) the inputs already at the motors (the start state's).
        flying: False for robots held still (the link then applies nothing).
        """
        self.m, self.d = model, data
        self.dist = disturbances
        self.latency = int(latency)
        self.nu = nu
        self.flying = flying
        self.pending: deque[tuple[int, np.ndarray]] = deque()
        self.step = 0
        self._faults = bool(disturbances.faults)
        self._dt = model.opt.timestep

    def advance(self, to: int) -> int:
        """Step the physics from the current step (``step``) to step ``to`` (not before it),
        applying every command whose latency elapses on the way at its own step; returns ``to``.
        """
        pending, m, d = self.pending, self.m, self.d
        while pending and pending[0][0] <= to:
            due, cmd = pending.popleft()
            if due > self.step:
                mujoco.mj_step(m, d, nstep=due - self.step)
                self.step = due
            self.nu = cmd
            self._apply(self.step * self._dt)
        if to > self.step:
            mujoco.mj_step(m, d, nstep=to - self.step)
            self.step = to
        return self.step

    def send(self, k: int, t: float, nu: np.ndarray) -> None:
        """A command (n, 4) computed at step ``k`` (time ``t``, s): applied now without latency,
        else queued for step k + latency."""
        if self.latency == 0:
            self.nu = nu
            self._apply(t)
        else:
            self.pending.append((k + self.latency, nu))

    def fault_edge(self, t: float) -> None:
        """A fault starts or ends at ``t`` (s): the held command is applied again through it."""
        if self._faults:
            self._apply(t)

    def cut(self) -> None:
        """Motors off: the inputs go to zero now and the commands in flight are dropped."""
        self.nu = np.zeros(self.nu.shape)
        self.pending.clear()
        self.d.ctrl[:] = 0.0

    def _apply(self, t: float) -> None:
        if self.flying:
            nu = self.dist.faulted(self.nu, t) if self._faults else self.nu
            self.d.ctrl[:] = nu.ravel()
