"""Scenarios: YAML validated with pydantic; built-in ones ship in ``aerotow/data/scenarios``.

Every field has a default, so a scenario file states only what differs. Times in s, forces in N,
angles in rad, positions in m. See ``aerotow scenarios show hover`` for a complete example.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import ConfigDict, Field, field_validator, model_validator

from aerotow.errors import AerotowError
from aerotow.io import (
    Strict,
    Vec3,
    Vec6,
    builtin_yaml_names,
    builtin_yaml_text,
    load_named_yaml,
    validate_mapping,
)
from aerotow.limits import MAX_NORMALIZED, MAX_SEED, MAX_TIME
from aerotow.model.scene import ObstacleSpec, RoomSpec
from aerotow.model.team import Team
from aerotow.model.team_file import TeamSpec
from aerotow.vehicle.params import QuadrotorParams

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


class Rates(Strict):
    """The rates of the loop; each period must be a whole number of physics steps.

    Attributes:
        mocap_hz: motion-capture sample rate, Hz.
        command_hz: rate at which the controller computes commands, Hz.
        latency_s: delay from a command's computation to its application, s (0: the same step).
        log_hz: rate of the log's rows, Hz.
    """

    mocap_hz: float = Field(100.0, gt=0, le=1e4)
    command_hz: float = Field(20.0, gt=0, le=1e4)
    latency_s: float = Field(0.0, ge=0, le=10.0)
    log_hz: float = Field(100.0, gt=0, le=1e4)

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


class Scenario(Strict):
    """A run: team, vehicle, physics, configuration and schedule, rates, noise, control,
    disturbances.

    Every field has a default, so a scenario file states only what differs
    (``aerotow scenarios show hover`` prints a complete one). Validation refuses unknown fields,
    out-of-range or non-finite numbers, a duration shorter than one log period and rates whose
    periods are not whole numbers of physics steps (pydantic's ``ValidationError``;
    ``scenario_from_dict`` and ``load_scenario`` turn it into one ``AerotowError`` line).

    Attributes:
        name: the run's name.
        description: free text.
        duration: simulated time, s.
        seed: seed of every random stream of the run (noise, gusts).
        team: None (the paper's team), a team YAML file, an inline team mapping (as in a team
            file) or a ``Team`` built in Python.
        paper_inertia_model: the built-in paper team's payload (team: null): the paper's
            "frame" or a uniform "plate".
        vehicle: overrides of the built-in vehicle's parameters, or a ``QuadrotorParams``.
        physics: the MuJoCo model's options.
        configuration: the pose and robots the team holds first.
        robots_fixed: robots held still in space (no vehicle dynamics).
        start: "configuration" (at rest in equilibrium there) or "ground" (payload on the
            ground, robots landed under their targets: a pick-up first).
        hold_s: duration of the first hold at the configuration, s.
        plan: the stops of a pose sequence flown after the first hold.
        land: set the payload down and land at the end.
        avoidance: collision avoidance between robots.
        payload_offset: (6,) offset of the payload's start from the configuration's pose,
            position (m) then roll, pitch, yaw (rad).
        rates: motion-capture, command and log rates, command latency.
        noise: motion-capture noise.
        estimation: velocity estimation.
        control: the position loop's gains.
        faults: actuator faults.
        disturbances: pushes on the payload.
        wind: wind on the robots.
        mismatch: the controller's model error.
        trajectory: a planned trajectory (``aerotow plan`` output, plan.parquet or its
            directory, relative to the scenario file) flown after the first hold and the
            ``plan`` steps, or None.
        obstacles: obstacles in the room.
        room: the room's bounds, or None.
        away_m: the run stops, reported like a divergence, once the payload is this far from
            its commanded position, m (a team that cannot hold against a wind).
    """

    model_config = ConfigDict(extra="forbid", arbitrary_types_allowed=True)

    name: str = "scenario"
    description: str = ""
    duration: float = Field(10.0, gt=0, le=MAX_TIME)
    seed: int = Field(0, ge=0, le=MAX_SEED)
    team: str | TeamSpec | Team | None = None
    # the built-in paper team's payload (team: null): the paper's "rigid frame" or a uniform plate
    paper_inertia_model: Literal["plate", "frame"] = "frame"
    vehicle: dict[str, Any] | QuadrotorParams = {}
    physics: Physics = Physics()
    configuration: Configuration = Configuration()
    robots_fixed: bool = False
    start: Literal["configuration", "ground"] = "configuration"
    hold_s: Time = 0.0
    plan: list[Step] = Field([], max_length=MAX_ITEMS)
    land: bool = False
    avoidance: Avoidance = Avoidance()
    payload_offset: Vec6 = [0.0] * 6
    rates: Rates = Rates()
    noise: Noise = Noise()
    estimation: Estimation = Estimation()
    control: Gains = Gains()
    faults: list[Fault] = Field([], max_length=MAX_ITEMS)
    disturbances: list[Disturbance] = Field([], max_length=MAX_ITEMS)
    wind: Wind = Wind()
    mismatch: Mismatch = Mismatch()
    # a planned trajectory (``aerotow plan`` output, plan.parquet or its directory, relative to
    # the scenario file), flown after the first hold and the ``plan`` steps; obstacles and a room
    trajectory: str | None = Field(None, min_length=1, max_length=4096)
    obstacles: list[ObstacleSpec] = Field([], max_length=MAX_ITEMS)
    room: RoomSpec | None = None
    # the run stops, reported like a divergence, once the payload is this far from its commanded
    # position (a team that cannot hold against a wind), m
    away_m: float = Field(2.0, gt=0, le=1e4)

    @field_validator("vehicle")
    @classmethod
    def _vehicle_overrides(cls, v):
        # the same strict schema as the vehicle file: names, shapes, finiteness, positivity
        # (parameters built in Python are taken as they are)
        if isinstance(v, QuadrotorParams):
            return v
        from aerotow.vehicle.params import check_overrides

        return check_overrides(v, "vehicle")

    @model_validator(mode="after")
    def _long_enough(self):
        # a run shorter than one log period logs nothing and summarises nothing
        if self.duration < 1 / self.rates.log_hz:
            raise ValueError(
                f"duration = {self.duration:g}: shorter than one log period "
                f"(1 / rates.log_hz = {1 / self.rates.log_hz:g} s)"
            )
        return self

    @model_validator(mode="after")
    def _rates_fit_the_timestep(self):
        # events happen at whole physics steps: a rate whose period is not a multiple of the
        # timestep would silently run at another rate
        dt = self.physics.timestep
        for name, period in (
            ("mocap_hz", 1 / self.rates.mocap_hz),
            ("command_hz", 1 / self.rates.command_hz),
            ("log_hz", 1 / self.rates.log_hz),
            ("latency_s", self.rates.latency_s),
        ):
            k = period / dt
            if abs(k - round(k)) > 1e-6 * max(1.0, k) or (name != "latency_s" and round(k) < 1):
                raise ValueError(
                    f"rates.{name}: {period:g} s is not a whole number of physics steps "
                    f"(physics.timestep {dt:g} s)"
                )
        return self


def check_scenario_team(sc: Scenario, team=None, source: str = "scenario") -> None:
    """Checks that need the team (the runner's set-up can call it too): a fault names a robot the
    team has, explicit robot positions number one per cable, normalized coordinates only for three
    robots. team: a ``Team`` (default: the scenario's team file, or the paper's team); source:
    the scenario's name or file, for the message."""
    if team is None:
        try:
            team = scenario_team(sc)
        except AerotowError as err:
            raise AerotowError(f"{source}: team: {err}") from None
    n = team.n
    for j, f in enumerate(sc.faults):
        if f.robot >= n:
            raise AerotowError(
                f"{source}: faults.{j}.robot = {f.robot}: the team has {n} robots (0 to {n - 1})"
            )
    specs = [("configuration", sc.configuration)] + [
        (f"plan.{j}", step) for j, step in enumerate(sc.plan)
    ]
    for name, spec in specs:
        if spec.robots is not None and len(spec.robots) != n:
            raise AerotowError(
                f"{source}: {name}.robots: {len(spec.robots)} positions given; the team has {n} robots, "
                "one per cable"
            )
        if spec.normalized is not None and n != 3:
            raise AerotowError(
                f"{source}: {name}.normalized: normalized coordinates need three robots; the team has "
                f"{n} (give {name}.robots instead)"
            )
    _check_thrust(sc, team, specs, source)


def _check_thrust(sc: Scenario, team, specs, source: str) -> None:
    """Refuse a configuration whose statics ask a robot for more thrust than its f_max: its own
    weight plus the pull of its cable (the run could only fall)."""
    import numpy as np

    from aerotow.model import Pose
    from aerotow.statics import solve_normalized, tensions_from_positions

    vehicle = scenario_vehicle(sc)
    p = team.payload
    for name, spec in specs:
        try:
            pose = Pose.from_vector(np.array(spec.pose))
            if spec.robots is not None:
                q = np.array(spec.robots, dtype=float)
            else:
                q = solve_normalized(team, pose.position, pose.rotation, *spec.normalized).robots
        except AerotowError as err:
            raise AerotowError(f"{source}: {name}: {err}") from None
        att = pose.to_world(p.attachments, p.com)
        lam, res = tensions_from_positions(q, att, pose.position, p.mass, team.gravity)
        if res > 1e-6 or np.any(lam < 0):
            continue  # the run's set-up names positions that do not hold the payload
        u = (q - att) / np.linalg.norm(q - att, axis=1, keepdims=True)
        thrust = np.linalg.norm(lam[:, None] * u + [0.0, 0.0, vehicle.mass * team.gravity], axis=1)
        i = int(np.argmax(thrust))
        if thrust[i] > vehicle.f_max:
            raise AerotowError(
                f"{source}: {name}: robot {i} would need {thrust[i]:.4g} N of thrust (cable "
                f"tension {lam[i]:.4g} N plus its weight); vehicle.f_max is {vehicle.f_max:g} N"
            )


def scenario_from_dict(data: object, source: str = "scenario") -> Scenario:
    """A scenario from a mapping of its fields (as a scenario YAML file holds them).

    Args:
        data: the mapping of scenario fields.
        source: the scenario's name or file, for the message.

    Returns:
        The validated scenario (a team file or trajectory it names is not resolved here; see
        ``load_scenario``).

    Raises:
        AerotowError: ``data`` is not a mapping, or a field is unknown, missing or invalid (one
            line naming the field and why).
    """
    return validate_mapping(Scenario, data, source, "of scenario fields")


def builtin_names() -> list[str]:
    """The names of the built-in scenarios (``aerotow/data/scenarios``).

    Returns:
        The names, each one ``load_scenario`` accepts.
    """
    return builtin_yaml_names("scenarios")


def builtin_text(name: str) -> str:
    return builtin_yaml_text("scenarios", "scenario", name)


def load_scenario(name_or_path: str) -> Scenario:
    """A built-in scenario by name, or a scenario YAML file.

    A team file or trajectory the file names is found relative to it.

    Args:
        name_or_path: a built-in name (``builtin_names``) or a path to a YAML file.

    Returns:
        The validated scenario, with its team file and trajectory paths resolved.

    Raises:
        AerotowError: no such built-in scenario or file, a file that is not YAML, or a field
            that is unknown or invalid (one line naming it and why).
    """
    doc = load_named_yaml(name_or_path, "scenarios", "scenario")
    sc = scenario_from_dict(doc.data, doc.source)
    update = {}
    if isinstance(sc.team, str):
        update["team"] = doc.beside(sc.team)
    if sc.trajectory is not None:
        update["trajectory"] = doc.beside(sc.trajectory)
    return sc.model_copy(update=update) if update else sc


def as_scenario(scenario: Scenario | str | Path) -> Scenario:
    """A ``Scenario`` as given, a built-in scenario by name, or a scenario YAML file."""
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, (str, Path)):
        return load_scenario(str(scenario))
    raise AerotowError(
        f"scenario = {type(scenario).__name__}: needs a Scenario, a built-in name or a YAML file"
    )


def scenario_team(sc: Scenario) -> Team:
    """The team a scenario simulates (the paper's team when it names none)."""
    from aerotow.model.team import paper_team
    from aerotow.model.team_file import load_team, team_from_dict

    if sc.team is None:
        return paper_team(sc.paper_inertia_model)
    if isinstance(sc.team, Team):
        return sc.team
    if isinstance(sc.team, TeamSpec):
        return team_from_dict(sc.team.model_dump(exclude_none=True), "team")
    return load_team(sc.team)


def scenario_vehicle(sc: Scenario) -> QuadrotorParams:
    """The vehicle parameters of a scenario: the built-in vehicle with its overrides, or the
    ``QuadrotorParams`` it holds."""
    from aerotow.vehicle.params import load_quadrotor

    if isinstance(sc.vehicle, QuadrotorParams):
        return sc.vehicle
    return load_quadrotor(**sc.vehicle)


def team_to_dict(team: Team, outline: bool = False) -> dict:
    """A team as the mapping of a team file, which ``team_from_dict`` turns back into the same
    team: one length per cable, the cables' stiffness and damping ratio, the robots, gravity, the
    payload's mass, attachments, centre of mass and inertia in full, and a drag that is not the
    one its shape gives. outline: a payload whose inertia follows from its outline (a plate or a
    frame) is written as such instead (its ``inertia_model``, and its ``com`` where it is not the
    outline's), so a campaign that varies ``team.payload.mass`` gets the inertia of that mass."""
    import numpy as np

    from aerotow.model.drag import payload_drag
    from aerotow.model.payload import Payload

    p = team.payload
    payload: dict[str, Any] = {"mass": float(p.mass), "attachments": p.attachments.tolist()}
    if outline and p.inertia_model in ("plate", "frame") and p.n >= 3:
        try:
            outline = Payload.from_outline(p.attachments, p.mass, p.inertia_model)
        except AerotowError:
            outline = None
        if outline is not None:
            com = None if np.array_equal(outline.com, p.com) else p.com
            again = Payload.from_outline(p.attachments, p.mass, p.inertia_model, com)
            if np.array_equal(again.inertia, p.inertia) and np.array_equal(again.com, p.com):
                payload["inertia_model"] = p.inertia_model
                if com is not None:
                    payload["com"] = p.com.tolist()
    if "inertia_model" not in payload:
        payload["com"] = p.com.tolist()
        payload["inertia"] = p.inertia.tolist()
        if p.inertia_model in ("plate", "frame"):
            payload["inertia_model"] = p.inertia_model
    default_drag = payload_drag(p)
    drag = team.payload_drag
    if drag is not None and any(
        not np.array_equal(getattr(drag, k), getattr(default_drag, k))
        for k in ("linear", "quadratic", "rotational", "rotational_quadratic")
    ):
        payload["drag"] = {
            k: [float(x) for x in getattr(drag, k)]
            for k in ("linear", "quadratic", "rotational", "rotational_quadratic")
        }
    robots = [{"mass": float(r.mass), "radius": float(r.radius)} for r in team.robots]
    return {
        "name": p.name,
        "payload": payload,
        "cables": {
            "length": team.cable_lengths.tolist(),
            "axial_stiffness": float(team.cable_stiffness),
            "damping_ratio": float(team.cable_damping_ratio),
        },
        # one mapping when the robots are alike (as a team file usually says it), else one each
        "robots": robots[0] if all(r == robots[0] for r in robots) else robots,
        "gravity": float(team.gravity),
    }


def resolved(sc: Scenario, team: Team, vehicle: QuadrotorParams, **update) -> dict:
    """Every field of the scenario as run (``update``: e.g. the duration and seed of the run), the
    team and the vehicle written out in full: the mapping ``scenario.yaml`` holds, from which
    ``scenario_from_dict`` rebuilds the same run."""
    data = sc.model_dump(mode="python", exclude={"team", "vehicle"}) | update
    data["team"] = team_to_dict(team)
    data["vehicle"] = {
        k: list(v) if isinstance(v, tuple) else v for k, v in asdict(vehicle).items()
    }
    return data
