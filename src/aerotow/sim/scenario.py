"""Scenarios: YAML validated with pydantic; built-in ones ship in ``aerotow/data/scenarios``.

Every field has a default, so a scenario file states only what differs. Times in s, forces in N,
angles in rad, positions in m. See ``aerotow scenarios show hover`` for a complete example.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import ConfigDict, Field, field_validator, model_validator

from aerotow.errors import AerotowError
from aerotow.io import (
    Strict,
    Vec6,
    builtin_yaml_names,
    builtin_yaml_text,
    load_named_yaml,
    validate_mapping,
)
from aerotow.limits import MAX_SEED, MAX_TIME
from aerotow.model.scene import ObstacleSpec, RoomSpec
from aerotow.model.team import Team
from aerotow.model.team_file import TeamSpec
from aerotow.sim.scenario_sections import (
    MAX_FORCE,
    MAX_ITEMS,
    Avoidance,
    Configuration,
    ControlMode,
    Disturbance,
    Estimation,
    Fault,
    Gains,
    Mismatch,
    Noise,
    PayloadAware,
    Physics,
    Rates,
    RateSteps,
    Step,
    Time,
    Wind,
)
from aerotow.sim.scenario_team import (
    check_scenario_team,
    resolved,
    scenario_team,
    scenario_vehicle,
    team_to_dict,
)
from aerotow.vehicle.params import QuadrotorParams

# the sections and the team's functions live in scenario_sections and scenario_team; every
# name stays importable from here
__all__ = [
    "MAX_FORCE",
    "MAX_ITEMS",
    "MAX_SEED",
    "Avoidance",
    "Configuration",
    "ControlMode",
    "Disturbance",
    "Estimation",
    "Fault",
    "Gains",
    "Mismatch",
    "Noise",
    "PayloadAware",
    "Physics",
    "RateSteps",
    "Rates",
    "Scenario",
    "Step",
    "Wind",
    "as_scenario",
    "builtin_names",
    "builtin_text",
    "check_scenario_team",
    "load_scenario",
    "resolved",
    "scenario_from_dict",
    "scenario_team",
    "scenario_vehicle",
    "team_to_dict",
]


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
        trajectory_lead_s: how far ahead the robots' references are read while the
            trajectory is flown, s, or ``attitude`` (the vehicle's tilt delay).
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
    # how far ahead of the schedule the robots' references are read while the trajectory is
    # flown, s, or ``attitude``: the vehicle's tilt delay (QuadrotorParams.tilt_delay_s), so that
    # robots that follow their commands that late are where the plan is (``aerotow plan`` writes
    # ``attitude``); the payload's commanded pose, which the errors are measured against, is not
    # shifted
    trajectory_lead_s: Annotated[float, Field(ge=0, le=1.0)] | Literal["attitude"] = 0.0
    obstacles: list[ObstacleSpec] = Field([], max_length=MAX_ITEMS)
    room: RoomSpec | None = None
    # the run stops, reported like a divergence, once the payload is this far from its commanded
    # position (a team that cannot hold against a wind), m
    away_m: float = Field(2.0, gt=0, le=1e4)

    @property
    def control_mode(self) -> ControlMode:
        """The control mode: payload-aware when ``control.payload_aware.enabled``, else the
        paper's configuration-only control."""
        return self.control.payload_aware.mode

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
            # (a subnormal timestep makes k infinite: no whole number of steps, not a crash)
            if (
                not math.isfinite(k)
                or abs(k - round(k)) > 1e-6 * max(1.0, k)
                or (name != "latency_s" and round(k) < 1)
            ):
                raise ValueError(
                    f"rates.{name}: {period:g} s is not a whole number of physics steps "
                    f"(physics.timestep {dt:g} s)"
                )
        return self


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
