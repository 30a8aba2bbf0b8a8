"""One command update of the closed loop, over a batch of teams: the motion-capture estimate ->
collision avoidance -> position control -> inputs nu. Used by the single run (one team) and the
lock-step batch (many), so both fly the same controller."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aerotow.control.avoidance import repulsion, repulsion_teams
from aerotow.control.position import ControllerState, PIDGains, Reference, position_control
from aerotow.sim.scenario import Avoidance
from aerotow.vehicle.params import QuadrotorParams


@dataclass(frozen=True)
class ClosedLoop:
    """vehicle, gains: every robot's; gravity: m/s^2; radii: (n,) robot radii of one team, m;
    avoidance: the potential field's settings; period: s between command updates; compiled:
    numba's laws, or their pure-Python twins (one team only; the same numbers,
    ``aerotow.sim.kernels``)."""

    vehicle: QuadrotorParams
    gains: PIDGains
    gravity: float
    radii: np.ndarray
    avoidance: Avoidance
    period: float
    compiled: bool = True

    def command(
        self,
        state: ControllerState,
        position: np.ndarray,
        velocity: np.ndarray,
        yaw: np.ndarray,
        reference: Reference,
        integrate: bool = True,
    ) -> tuple[np.ndarray, ControllerState]:
        """nu (E n, 4) and the new controller state for E teams of n robots.

        position, velocity: (E n, 3) estimates, m and m/s, team after team; yaw: (E n,) rad;
        reference: broadcast to (E n, 3) (a single team's or every robot's)."""
        extra = None
        if self.avoidance.enabled:
            n = len(self.radii)
            a = self.avoidance
            if len(position) == n:
                extra = repulsion(
                    position, self.radii, a.influence_m, a.gain, velocity, compiled=self.compiled
                )
            else:
                # every team at once (one compiled call; the same numbers as one per team)
                extra = repulsion_teams(
                    position.reshape(-1, n, 3), self.radii, a.influence_m, a.gain,
                    velocity.reshape(-1, n, 3),
                ).reshape(-1, 3)  # fmt: skip
        nu, state, _ = position_control(
            self.vehicle,
            self.gains,
            state,
            position,
            velocity,
            yaw,
            reference,
            dt=self.period,
            gravity=self.gravity,
            extra_acceleration=extra,
            integrate=integrate,
            compiled=self.compiled,
        )
        return nu, state
