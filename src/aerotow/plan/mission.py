"""Missions (YAML, pydantic): where the payload starts and ends, the room, obstacles and limits.

A mission states only what differs from the defaults; built-in missions ship in
``aerotow/data/missions``. Poses are X Y Z ROLL PITCH YAW (m, rad); obstacles are axis-aligned
boxes (center, size, m). ``normalized`` is (x_hat1, y_hat1, y_hat2) of the three-robot closed form;
left out, the planner picks a valid configuration at that pose (see ``aerotow.plan.space``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from aerotow.io import (
    Strict,
    Vec3,
    Vec6,
    builtin_yaml_names,
    builtin_yaml_text,
    load_named_yaml,
    validate_mapping,
)
from aerotow.model.scene import ObstacleSpec, RoomSpec

PLANNERS = ("RRTConnect", "RRTstar", "BITstar", "AORRTC", "PRMstar")

# Bounds on what a mission file can ask for, refused before any work (each beyond what a
# room-sized transport needs, and each past the size where planning or timing would hang or
# run out of memory; an obstacle's smallest side is model.scene's):
#: most obstacles (each is checked against every state and edge) and goal waypoints (one leg each)
MAX_OBSTACLES = 1000
MAX_WAYPOINTS = 100
#: longest planning time per leg, and for all legs together, s
MAX_TIME_LIMIT_S = 3600.0
MAX_PLANNING_S = 3600.0
MAX_SEED = 2**63 - 1


class Waypoint(Strict):
    pose: Vec6
    normalized: Vec3 | None = None  # three robots: the paper's chart
    free: list[float] | None = None  # any n: the 3n - 6 free force coordinates, units of m g


class Goal(Strict):
    pose: Vec6 | None = None
    normalized: Vec3 | None = None
    free: list[float] | None = None
    waypoints: list[Waypoint] | None = Field(None, max_length=MAX_WAYPOINTS)

    @model_validator(mode="after")
    def _one(self):
        if (self.pose is None) == (self.waypoints is None):
            raise ValueError("goal: give exactly one of pose or waypoints")
        if self.waypoints is not None and not self.waypoints:
            raise ValueError("goal.waypoints: needs at least one waypoint")
        return self


class MissionLimits(Strict):
    lambda_max_frac: float = Field(0.5, gt=0)  # of the payload weight m g
    lambda_min_n: float = Field(0.0, ge=0)
    min_separation_m: float = Field(1.0, ge=0)
    clearance_m: float = Field(0.1, ge=0)
    max_tilt_rad: float = Field(0.5, gt=0, lt=1.5)
    # planned clearance beyond clearance_m, room for the flight's tracking error, m
    tracking_margin_m: float = Field(0.03, ge=0)


class RobotLimits(Strict):
    v_max: float = Field(0.5, ge=1e-3, le=100.0)  # m/s, speed of each robot
    a_max: float = Field(0.5, ge=1e-3, le=1000.0)  # m/s^2, acceleration of each robot
    f_max: float | None = Field(None, gt=0, le=1e4)  # N, thrust of each robot (None: the vehicle's)


class PlannerSpec(Strict):
    name: Literal["RRTConnect", "RRTstar", "BITstar", "AORRTC", "PRMstar"] = "RRTConnect"
    time_limit_s: float = Field(1.0, gt=0, le=MAX_TIME_LIMIT_S)
    seed: int = Field(0, ge=0, le=MAX_SEED)
    simplify: bool = True
    range: float = Field(0.25, ge=0)  # longest edge the planner grows, state units (0: OMPL's)


class Timing(Strict):
    """How the path is timed (see ``aerotow.plan.timing``): ``dynamic`` carries the payload's
    accelerations in the cable forces; ``quasi-static`` keeps the motion slow relative to the
    payload's swing instead (quasi_static_m)."""

    model: Literal["dynamic", "quasi-static"] = "dynamic"
    quasi_static_m: float = Field(0.02, ge=1e-4, le=1.0)  # allowed swing a / omega_min^2, m
    margin: float = Field(0.9, ge=0.01, le=1)  # of the limits, for the time-optimal pass
    rate_hz: float = Field(100.0, ge=1.0, le=1000.0)  # plan samples per second
    # dynamic model: vertex moves per leg that re-shape the path before timing (0: none;
    # ``aerotow.plan.pathopt``: about 30 ms of planning each)
    reshape_moves: int = Field(0, ge=0, le=2000)


class Mission(Strict):
    name: str = "mission"
    description: str = ""
    team: str | None = None
    room: RoomSpec = RoomSpec()
    obstacles: list[ObstacleSpec] = Field([], max_length=MAX_OBSTACLES)
    start: Waypoint
    goal: Goal
    limits: MissionLimits = MissionLimits()
    robot_limits: RobotLimits = RobotLimits()
    planner: PlannerSpec = PlannerSpec()
    timing: Timing = Timing()

    @model_validator(mode="after")
    def _planning_time(self):
        legs = 1 if self.goal.waypoints is None else len(self.goal.waypoints)
        total = legs * self.planner.time_limit_s
        if total > MAX_PLANNING_S:
            raise ValueError(
                f"planner.time_limit_s = {self.planner.time_limit_s:g}: {legs} legs of it would "
                f"plan for up to {total:g} s; the limit is {MAX_PLANNING_S:g} s in all"
            )
        return self


@dataclass(frozen=True)
class Scene:
    """Room and obstacles as arrays. room: (2, 3) min, max; boxes: (k, 2, 3) min, max corners, m."""

    room: np.ndarray
    boxes: np.ndarray

    def room_clearance(self, robots: np.ndarray, attachments: np.ndarray, radius) -> np.ndarray:
        """(N,) the smallest distance of a robot sphere (radius, m) or an attachment point from a
        wall, the floor or the ceiling, m (negative: outside). robots, attachments: (N, n, 3) m."""
        lo, hi = self.room
        r_room = np.minimum(robots - lo, hi - robots).min(axis=(1, 2)) - radius
        p_room = np.minimum(attachments - lo, hi - attachments).min(axis=(1, 2))
        return np.minimum(r_room, p_room)

    @classmethod
    def of(cls, mission: Mission) -> Scene:
        room = np.array([mission.room.min, mission.room.max], dtype=float)
        boxes = np.array(
            [
                [
                    np.subtract(o.center, np.divide(o.size, 2)),
                    np.add(o.center, np.divide(o.size, 2)),
                ]
                for o in mission.obstacles
            ],
            dtype=float,
        ).reshape(-1, 2, 3)
        return cls(room, boxes)


def mission_from_dict(data: object, source: str = "mission") -> Mission:
    return validate_mapping(Mission, data, source, "of mission fields")


def builtin_names() -> list[str]:
    return builtin_yaml_names("missions")


def builtin_text(name: str) -> str:
    return builtin_yaml_text("missions", "mission", name)


def load_mission(name_or_path: str) -> Mission:
    """A built-in mission by name, or a mission YAML file.

    A team file the mission names is found relative to the file (a built-in mission's beside it
    in aerotow/data/missions).

    Args:
        name_or_path: a built-in mission's name or a path to a YAML file.

    Returns:
        The validated mission, its team path resolved.

    Raises:
        AerotowError: no such mission or file, a file that is not YAML, or a field that is
            unknown or invalid (one line naming it and why).
    """
    doc = load_named_yaml(name_or_path, "missions", "mission")
    ms = mission_from_dict(doc.data, doc.source)
    if ms.team is None:
        return ms
    team = doc.beside(ms.team)
    if doc.folder is None and not Path(team).is_absolute():
        from importlib import resources

        team = str(resources.files("aerotow.data").joinpath("missions", team))
    return ms.model_copy(update={"team": team})
