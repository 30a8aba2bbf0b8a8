"""The summary of a plan, the object of ``plan.json`` (``PlanSummary``): typed, with its keys in
the order the file has them; ``aerotow.plan.run.plan_mission`` fills it in."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class PlanSummary:
    """What a plan achieved, the object of ``plan.json`` (``to_dict()``, keys in this order).

    A field is one line here and one keyword where ``plan_mission`` builds the summary; a field
    that is None and named in ``OPTIONAL`` is left out of ``plan.json`` (not computed).

    Attributes:
        mission: the mission's name.
        solved: a plan was found.
        robots: robots in the team.
        free_coordinates: free force coordinates per state, 3n - 6.
        planner: the OMPL planner.
        seed: the planner's seed.
        planning_time_s: OMPL's solve and simplify, s.
        edges_checked: edges the motion validator checked.
        waypoints: waypoints of the geometric path.
        timing_model: ``dynamic`` (the cables carry the payload's motion) or ``quasi-static``.
        duration_s: the timed plan's length, s.
        duration_lower_bound_s: the least time the robot limits allow, s.
        time_scale: the factor by which the timing was slowed until every sample passed (1 where
            the dynamic timing's local repair found a law).
        path_length: the geometric path's length, state units.
        payload_path_length_m: the payload's path, m.
        min_separation_m: smallest robot separation along the plan, m.
        min_tension_n: smallest tension, N.
        max_tension_n: largest tension, N.
        lambda_max_n: the tension bound, N.
        max_thrust_n: largest thrust a robot needs, N.
        f_max_n: the vehicle's thrust limit, N.
        min_clearance_m: smallest clearance from the room and obstacles, m.
        clearance_m: the mission's clearance, m.
        tracking_margin_m: the margin planned beyond it for the flight's tracking error, m.
        min_natural_frequency_hz: smallest natural frequency of the payload, Hz (None: rigid).
        acceleration_bound_m_s2: the smallest robots' acceleration bound the timing used, m/s^2
            (dynamic: the local bound where the repair lowered it most).
        max_speed_m_s: fastest robot speed, m/s.
        max_acceleration_m_s2: largest robot acceleration, m/s^2.
        max_payload_acceleration_m_s2: largest payload acceleration, m/s^2.
        corner_blend: size of the corner blends, state units.
        start: the start state (payload pose, m and rad, then the free coordinates).
        goal: the goal state, as ``start``.
        room: the room, ``{"min": [x, y, z], "max": [x, y, z]}``, m.
        obstacles: the obstacles, ``[{"center": [...], "size": [...]}]``, m.
        robot_radius_m: the largest robot radius, m.
        radius: each robot's radius, m (what the replay draws).
        team: the team file, or None for the paper's.
        unique_stable_fraction: share of the checked samples where the planned rest is the only
            stable one (None: not checked).
        unique_checked_samples: samples checked by the direct problem (None: not checked).
        unique_checked_times_s: their times, s (None: not checked).
        flight_duration_s: the flight scenario's length with take-off and landing, s (set by
            ``write_plan``; None before).
    """

    mission: str
    solved: bool
    robots: int
    free_coordinates: int
    planner: str
    seed: int
    planning_time_s: float
    edges_checked: int
    waypoints: int
    timing_model: str
    duration_s: float
    duration_lower_bound_s: float
    time_scale: float
    path_length: float
    payload_path_length_m: float
    min_separation_m: float
    min_tension_n: float
    max_tension_n: float
    lambda_max_n: float
    max_thrust_n: float
    f_max_n: float
    min_clearance_m: float
    clearance_m: float
    tracking_margin_m: float
    min_natural_frequency_hz: float | None
    acceleration_bound_m_s2: float
    max_speed_m_s: float
    max_acceleration_m_s2: float
    max_payload_acceleration_m_s2: float
    corner_blend: float
    start: list[float]
    goal: list[float]
    room: dict[str, list[float]]
    obstacles: list[dict[str, list[float]]]
    robot_radius_m: float
    radius: list[float]
    team: str | None
    unique_stable_fraction: float | None = None
    unique_checked_samples: int | None = None
    unique_checked_times_s: list[float] | None = None
    flight_duration_s: float | None = None

    #: Fields left out of ``plan.json`` while None (not computed for this plan).
    OPTIONAL = frozenset(
        {
            "unique_stable_fraction",
            "unique_checked_samples",
            "unique_checked_times_s",
            "flight_duration_s",
        }
    )

    def to_dict(self) -> dict[str, Any]:
        """The object of ``plan.json``: every field in order, the unset optional ones left out."""
        return {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if not (f.name in self.OPTIONAL and getattr(self, f.name) is None)
        }
