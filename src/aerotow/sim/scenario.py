"""Scenarios: YAML validated with pydantic; built-in ones ship in ``aerotow/data/scenarios``.

Every field has a default, so a scenario file states only what differs. Times in s, forces in N,
angles in rad, positions in m. See ``aerotow scenarios show hover`` for a complete example.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Literal

from pydantic import Field, ValidationError, model_validator

from aerotow.errors import AerotowError
from aerotow.io import Strict, Vec3, Vec6, parse_yaml, pydantic_message


class _RobotSource(Strict):
    """Robots given by normalized coordinates (three robots) or by their positions, not both."""

    @model_validator(mode="after")
    def _one_source(self):
        if (self.normalized is None) == (self.robots is None):
            raise ValueError("give exactly one of normalized (three robots) or robots")
        return self


class Configuration(_RobotSource):
    pose: Vec6 = [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]
    normalized: Vec3 | None = [-0.2724, -0.3054, -0.3054]
    robots: list[Vec3] | None = None


class Rates(Strict):
    mocap_hz: float = Field(100.0, gt=0)
    command_hz: float = Field(20.0, gt=0)
    latency_s: float = Field(0.0, ge=0)
    log_hz: float = Field(100.0, gt=0)


class Noise(Strict):
    position_m: float = Field(0.001, ge=0)
    attitude_rad: float = Field(0.0087, ge=0)


class PayloadAware(Strict):
    """Outer loop on the measured payload: every robot's setpoint moves by
    kp * (payload position error) + kd * (payload velocity), horizontal components only."""

    enabled: bool = False
    kp: float = Field(0.0, ge=0)
    kd: float = Field(0.2, ge=0)
    limit_m: float = Field(0.3, gt=0)


class Gains(Strict):
    kp: Vec3 = [3.0, 3.0, 4.0]
    kd: Vec3 = [3.0, 3.0, 3.5]
    ki: Vec3 = [0.6, 0.6, 1.0]
    yaw: float = 1.5
    payload_aware: PayloadAware = PayloadAware()


class Fault(Strict):
    robot: int = Field(ge=0)
    start: float = Field(ge=0)
    end: float
    thrust_scale: float = Field(0.0, ge=0, le=1)

    @model_validator(mode="after")
    def _ordered(self):
        if not self.end > self.start:
            raise ValueError(f"end ({self.end}) must be after start ({self.start})")
        return self


class Disturbance(Strict):
    time: float = Field(ge=0)
    duration: float = Field(0.05, gt=0)
    force: Vec3
    target: Literal["payload"] = "payload"


class Wind(Strict):
    force: Vec3 = [0.0, 0.0, 0.0]
    gust_std: float = Field(0.0, ge=0)
    gust_tau: float = Field(1.0, gt=0)


class Mismatch(Strict):
    payload_mass_factor: float = Field(1.0, gt=0)
    cable_length_factor: float = Field(1.0, gt=0)


class Step(_RobotSource):
    """One stop of a pose sequence: move there in move_s, then hold it for hold_s."""

    pose: Vec6
    normalized: Vec3 | None = None
    robots: list[Vec3] | None = None
    move_s: float = Field(4.0, gt=0)
    hold_s: float = Field(5.0, ge=0)


class Avoidance(Strict):
    enabled: bool = True
    influence_m: float = Field(1.2, gt=0)
    gain: float = Field(0.3, ge=0)


class Box(Strict):
    """An axis-aligned box obstacle: center and size, m."""

    center: Vec3
    size: Vec3

    @model_validator(mode="after")
    def _positive(self):
        if not all(v > 0 for v in self.size):
            raise ValueError(f"size {self.size}: every side must be positive")
        return self


class Room(Strict):
    """Walls and ceiling (the floor is the ground) as boxes outside min..max, m."""

    min: Vec3
    max: Vec3


class Physics(Strict):
    """skip_far_contacts: skip MuJoCo's ground-contact work while nothing can reach the ground
    before the next motion-capture sample (same results, fewer operations per step)."""

    timestep: float = Field(0.001, gt=0, le=0.01)
    integrator: Literal["implicitfast", "implicit", "Euler", "RK4"] = "implicitfast"
    skip_far_contacts: bool = True


class Scenario(Strict):
    name: str = "scenario"
    description: str = ""
    duration: float = Field(10.0, gt=0)
    seed: int = 0
    team: str | None = None
    vehicle: dict[str, float | list[float]] = {}
    physics: Physics = Physics()
    configuration: Configuration = Configuration()
    robots_fixed: bool = False
    start: Literal["configuration", "ground"] = "configuration"
    hold_s: float = Field(0.0, ge=0)
    plan: list[Step] = []
    land: bool = False
    avoidance: Avoidance = Avoidance()
    payload_offset: Vec6 = [0.0] * 6
    rates: Rates = Rates()
    noise: Noise = Noise()
    control: Gains = Gains()
    faults: list[Fault] = []
    disturbances: list[Disturbance] = []
    wind: Wind = Wind()
    mismatch: Mismatch = Mismatch()
    # a planned trajectory (``aerotow plan`` output, plan.parquet or its directory, relative to
    # the scenario file), flown after the first hold and the ``plan`` steps; obstacles and a room
    trajectory: str | None = None
    obstacles: list[Box] = []
    room: Room | None = None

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


def scenario_from_dict(data: object, source: str = "scenario") -> Scenario:
    if not isinstance(data, dict):
        raise AerotowError(f"{source}: top level must be a mapping of scenario fields")
    try:
        return Scenario.model_validate(data)
    except ValidationError as err:
        raise AerotowError(pydantic_message(err, source)) from None


def builtin_names() -> list[str]:
    files = resources.files("aerotow.data").joinpath("scenarios")
    return sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".yaml"))


def builtin_text(name: str) -> str:
    if name not in builtin_names():
        raise AerotowError(
            f"scenario = {name!r}: not a built-in scenario (have: {', '.join(builtin_names())})"
        )
    return resources.files("aerotow.data").joinpath("scenarios", f"{name}.yaml").read_text()


def load_scenario(name_or_path: str) -> Scenario:
    """A built-in scenario by name, or a YAML file."""
    path = Path(name_or_path)
    if name_or_path in builtin_names() and not path.is_file():
        text, source = builtin_text(name_or_path), name_or_path
    else:
        try:
            text, source = path.read_text(), str(path)
        except OSError as err:
            names = ", ".join(builtin_names())
            raise AerotowError(
                f"{name_or_path}: not a built-in scenario ({names}) and cannot read it as a file: "
                f"{err.strerror}"
            ) from None
    data = parse_yaml(text, source)
    sc = scenario_from_dict(data, source)
    if sc.team is not None and path.is_file() and not Path(sc.team).is_absolute():
        # a team file named in a scenario file is found beside it
        sc = sc.model_copy(update={"team": str((path.parent / sc.team).resolve())})
    if sc.trajectory is not None and path.is_file() and not Path(sc.trajectory).is_absolute():
        sc = sc.model_copy(update={"trajectory": str((path.parent / sc.trajectory).resolve())})
    return sc
