"""The sections of a scenario: configuration, rates, noise, estimation, control gains, faults,
pushes, wind, model mismatch, pose-sequence steps, avoidance, physics.

Pydantic schemas (``aerotow.io.Strict``: unknown fields refused, numbers finite and bounded),
every field with a default, SI units. ``aerotow.sim.scenario.Scenario`` holds one of each; the
names are importable from there.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Annotated, Literal

from pydantic import Field, model_validator

from aerotow.io import Strict, Vec3, Vec6
from aerotow.limits import MAX_NORMALIZED, MAX_TIME

#: Upper bounds of the schema (every number is also finite: NaN and inf are refused). Times: a
#: day of simulated time, seeds and normalized coordinates: ``aerotow.limits``. Forces: 100 N, 40
#: times the paper's payload weight. Noise: 1 m / 1 rad.
MAX_FORCE = 100.0
MAX_ITEMS = 10_000

Time = Annotated[float, Field(ge=0, le=MAX_TIME)]
Force = Annotated[float, Field(ge=-MAX_FORCE, le=MAX_FORCE)]
ForceVec = Annotated[list[Force], Field(min_length=3, max_length=3)]
NormalizedVec = Annotated[
    list[Annotated[float, Field(ge=-MAX_NORMALIZED, le=MAX_NORMALIZED)]],
    Field(min_length=3, max_length=3),
]
Gain = Annotated[float, Field(ge=0, le=1e4)]
GainVec = Annotated[list[Gain], Field(min_length=3, max_length=3)]


class _RobotSource(Strict):
    """Robots given by normalized coordinates (three robots) or by their positions, not both."""

    @model_validator(mode="after")
    def _one_source(self):
        if (self.normalized is None) == (self.robots is None):
            raise ValueError("give exactly one of normalized (three robots) or robots")
        return self


class Configuration(_RobotSource):
    """The configuration the team starts in and holds: the payload's pose and the robots.

    Give exactly one of ``normalized`` (three robots, the paper's closed form) or ``robots``.

    Attributes:
        pose: (6,) the payload's pose, centre-of-mass position (m, world) then roll, pitch, yaw
            (rad).
        normalized: (3,) the free normalized coordinates (x_hat1, y_hat1, y_hat2) of the closed
            form, dimensionless (three robots only), or None.
        robots: (n, 3) robot positions, world frame, m (one per cable), or None.
    """

    pose: Vec6 = [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]
    normalized: NormalizedVec | None = [-0.2724, -0.3054, -0.3054]
    robots: list[Vec3] | None = Field(None, max_length=MAX_ITEMS)


@dataclass(frozen=True)
class RateSteps:
    """The rates as whole numbers of physics steps: motion capture, commands, log, and the
    command latency (0: a command applies at the step it is computed)."""

    mocap: int
    command: int
    log: int
    latency: int


#: the slowest rate of the loop, Hz (a period of 1000 s; a slower one, down to 5e-324 Hz, overflowed
#: the period's step count)
MIN_RATE_HZ = 1e-3


class Rates(Strict):
    """The rates of the loop; each period must be a whole number of physics steps.

    Attributes:
        mocap_hz: motion-capture sample rate, Hz.
        command_hz: rate at which the controller computes commands, Hz.
        latency_s: delay from a command's computation to its application, s (0: the same step).
        log_hz: rate of the log's rows, Hz.
    """

    mocap_hz: float = Field(100.0, ge=MIN_RATE_HZ, le=1e4)
    command_hz: float = Field(20.0, ge=MIN_RATE_HZ, le=1e4)
    latency_s: float = Field(0.0, ge=0, le=10.0)
    log_hz: float = Field(100.0, ge=MIN_RATE_HZ, le=1e4)

    def steps(self, dt: float) -> RateSteps:
        """Physics steps per period at timestep ``dt``; the scenario checks they are whole.

        Args:
            dt: the physics timestep, s.

        Returns:
            The periods of motion capture, commands, log and the latency, in physics steps (at
            least 1, the latency at least 0).
        """
        return RateSteps(
            mocap=max(1, round(1 / (self.mocap_hz * dt))),
            command=max(1, round(1 / (self.command_hz * dt))),
            log=max(1, round(1 / (self.log_hz * dt))),
            latency=round(self.latency_s / dt),
        )


class Noise(Strict):
    """Motion-capture noise: zero-mean normal, seeded by the scenario's seed.

    Attributes:
        position_m: standard deviation of each measured position component, m.
        attitude_rad: standard deviation of the measured yaw, rad.
    """

    position_m: float = Field(0.001, ge=0, le=1.0)
    attitude_rad: float = Field(0.0087, ge=0, le=1.0)


class Estimation(Strict):
    """Velocity estimation from the motion capture.

    Attributes:
        velocity_tau_s: time constant of the first-order filter of the motion-capture finite
            differences that estimates the velocities, s (with 1 mm noise at 100 Hz raw
            differences are 0.1 m/s).
    """

    velocity_tau_s: float = Field(0.08, gt=0, allow_inf_nan=False)


class ControlMode(StrEnum):
    """How the team is controlled: the paper's configuration-only control, or with the
    payload-aware outer loop (``PayloadAware``). A scenario's mode is ``Scenario.control_mode``
    (its ``control.payload_aware.enabled``); a run's summary records it."""

    CONFIGURATION_ONLY = "configuration_only"
    PAYLOAD_AWARE = "payload_aware"

    @property
    def label(self) -> str:
        """The mode in words ("configuration only", "payload aware")."""
        return self.value.replace("_", " ")


class PayloadAware(Strict):
    """Outer loop on the measured payload.

    Every robot's setpoint moves by kp * (payload position error) + kd * (payload velocity),
    horizontal components only.

    Attributes:
        enabled: whether the outer loop acts.
        kp: gain on the payload's position error, dimensionless (m of setpoint per m).
        kd: gain on the payload's velocity, s (m of setpoint per m/s).
        limit_m: bound on each robot's setpoint shift, m.
    """

    enabled: bool = False
    kp: float = Field(0.0, ge=0, le=100)
    kd: float = Field(0.2, ge=0, le=100)
    limit_m: float = Field(0.3, gt=0, le=10)

    @property
    def mode(self) -> ControlMode:
        """The control mode these settings give."""
        return ControlMode.PAYLOAD_AWARE if self.enabled else ControlMode.CONFIGURATION_ONLY


class Gains(Strict):
    """The robots' position PID and yaw gain (``aerotow.control.position.PIDGains``).

    Anti-windup by clamping: the integrals also stop growing while the command saturates.

    Attributes:
        kp: (3,) proportional gains per axis (x, y, z), 1/s^2.
        kd: (3,) derivative gains per axis, 1/s.
        ki: (3,) integral gains per axis, 1/s^3.
        yaw: yaw gain.
        i_limit: bound on each integral, m s (ki i_limit: the steady acceleration the
            integrators can supply).
        max_acc: bound on the feedback acceleration, m/s^2.
        i_rate: the error the integrals integrate is clamped to +-i_rate, m.
        payload_aware: the outer loop on the measured payload.
    """

    kp: GainVec = [3.0, 3.0, 4.0]
    kd: GainVec = [3.0, 3.0, 3.5]
    ki: GainVec = [0.6, 0.6, 1.0]
    yaw: Gain = 1.5
    i_limit: float = Field(4.0, ge=0, le=1e3)
    max_acc: float = Field(4.0, gt=0, le=1e3)
    i_rate: float = Field(0.15, ge=0, le=1e3)
    payload_aware: PayloadAware = PayloadAware()


class Fault(Strict):
    """An actuator fault: one robot's thrust scaled for an interval.

    Attributes:
        robot: index of the robot (0 to n - 1; the scenario checks it against the team).
        start: when the fault begins, s.
        end: when it ends, s (after ``start``).
        thrust_scale: factor on the robot's thrust meanwhile, 0 to 1 (0: no thrust).
    """

    robot: int = Field(ge=0, le=MAX_ITEMS)
    start: Time
    end: Time
    thrust_scale: float = Field(0.0, ge=0, le=1)

    @model_validator(mode="after")
    def _ordered(self):
        if not self.end > self.start:
            raise ValueError(f"end ({self.end}) must be after start ({self.start})")
        return self


class Disturbance(Strict):
    """A push: a constant force on the payload for a while.

    Attributes:
        time: when the push begins, s.
        duration: how long it lasts, s.
        force: (3,) the force, world frame, N.
        target: what is pushed (only "payload").
    """

    time: Time
    duration: float = Field(0.05, gt=0, le=MAX_TIME)
    force: ForceVec
    target: Literal["payload"] = "payload"


class Wind(Strict):
    """Wind on every robot: a constant force plus a gust (Ornstein-Uhlenbeck, seeded).

    Attributes:
        force: (3,) constant force on every robot, world frame, N.
        gust_std: standard deviation of the gust force, N (0: no gust).
        gust_tau: correlation time of the gust, s.
    """

    force: ForceVec = [0.0, 0.0, 0.0]
    gust_std: float = Field(0.0, ge=0, le=MAX_FORCE)
    gust_tau: float = Field(1.0, gt=0, le=MAX_TIME)


class Mismatch(Strict):
    """What the controller believes differs from the simulated team (model error).

    Attributes:
        payload_mass_factor: the believed payload mass (and inertia) over the true one.
        cable_length_factor: the believed cable lengths over the true ones.
    """

    payload_mass_factor: float = Field(1.0, gt=0, le=10)
    cable_length_factor: float = Field(1.0, gt=0, le=10)


class Step(_RobotSource):
    """One stop of a pose sequence: move there in ``move_s``, then hold it for ``hold_s``.

    Give exactly one of ``normalized`` (three robots) or ``robots``.

    Attributes:
        pose: (6,) the payload's pose, centre-of-mass position (m, world) then roll, pitch, yaw
            (rad).
        normalized: (3,) the free normalized coordinates (x_hat1, y_hat1, y_hat2), or None.
        robots: (n, 3) robot positions, world frame, m, or None.
        move_s: duration of the move from the previous stop, s.
        hold_s: duration of the hold, s.
    """

    pose: Vec6
    normalized: NormalizedVec | None = None
    robots: list[Vec3] | None = Field(None, max_length=MAX_ITEMS)
    move_s: float = Field(4.0, gt=0, le=MAX_TIME)
    hold_s: Time = 5.0


class Avoidance(Strict):
    """Collision avoidance between robots (``aerotow.control.avoidance.repulsion``).

    Attributes:
        enabled: whether the repulsive field acts.
        influence_m: clearance below which the field acts, m (default: d_min - 2R = 1 - 0.6 m,
            so a configuration that satisfies the paper's separation bound feels nothing at
            rest).
        gain: the barrier's gain k, m^4/s^2.
    """

    enabled: bool = True
    influence_m: float = Field(0.4, gt=0, le=100)
    gain: float = Field(0.3, ge=0, le=1e3)


class Physics(Strict):
    """The MuJoCo model's physics options.

    Attributes:
        timestep: the physics timestep, s (every rate's period must be a multiple of it).
        integrator: MuJoCo's integrator.
        skip_far_contacts: skip MuJoCo's contact work while no contact pair can touch before the
            next motion-capture sample (same results, fewer operations per step).
        drag: the vehicle's and the team's aerodynamic drag (false: none).
        contact: robots collide with each other and with the payload (the ground always).
    """

    timestep: float = Field(0.001, gt=0, le=0.01)
    integrator: Literal["implicitfast", "implicit", "Euler", "RK4"] = "implicitfast"
    skip_far_contacts: bool = True
    drag: bool = True
    contact: bool = True
