"""A mission end to end for any team: validity, OMPL, timing, and the plan's files.

``plan_mission`` returns a ``Plan`` (samples and the summary of ``plan.json``); ``write_plan``
writes ``plan.parquet``, ``plan.json`` and ``scenario.yaml`` (a scenario that takes off, flies the
plan with its feedforward, sets down and lands), each through a temporary file; the figure
``plan.png`` is drawn by the caller (``aerotow.report.plan_figures.plan_figure``).

``write_plan`` is steps that ``aerotow plan`` runs apart, so that the slow ones run in helper
processes beside it (their imports done while it plans): ``uniqueness_summary`` (the uniqueness
of the planned rest, the direct problem: started as soon as the plan is timed),
``write_table`` (plan.parquet), ``flight_duration`` (the end of the simulator's schedule for
scenario.yaml, from the plan's values) and ``write_documents`` (scenario.yaml, plan.json).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from aerotow.errors import AerotowError
from aerotow.model import load_team, paper_team
from aerotow.model.pose import quaternion_from_rotation
from aerotow.model.team import Team
from aerotow.plan.forces import ForceChecker, geometry, load_kernels, min_clearance
from aerotow.plan.mission import Mission
from aerotow.plan.planner import GeometricPath, plan_path
from aerotow.plan.space import check_tilt, initial_states, space_bounds
from aerotow.plan.summary import PlanSummary
from aerotow.plan.timing import TimedPlan, duration_lower_bound, time_path
from aerotow.plan.uniqueness import UNIQUE_SAMPLES, unique_samples_of, uniqueness_summary
from aerotow.statics.validity import min_separation


@dataclass(frozen=True)
class Plan:
    """A planned, timed mission (``plan_mission``): what ``write_plan`` writes.

    Attributes:
        mission: the mission planned.
        team: the team it plans for.
        checker: the planner's validity checker (clearance_m + tracking_margin_m).
        path: the geometric path OMPL found (waypoints in the planning space).
        timed: the time-scaled plan (samples of states, robots, tensions, thrust).
        summary: what the plan achieved (planner, duration, bounds met, clearance): plan.json.
        clearance: (k,) smallest clearance at each sample (dynamic robots), m.
    """

    mission: Mission
    team: Team
    checker: ForceChecker  # the planner's: clearance_m + tracking_margin_m
    path: GeometricPath
    timed: TimedPlan
    summary: PlanSummary
    clearance: np.ndarray  # (k,) smallest clearance at each sample (dynamic robots), m


def mission_team(mission: Mission) -> Team:
    return paper_team() if mission.team is None else load_team(mission.team)


def _import_timing() -> None:
    """Load what the smoothing and the timing need (scipy's spline and filter routines,
    ``aerotow.plan.splines``), while the planner's child searches."""
    from aerotow.plan.splines import load_routines

    load_routines()


def plan_mission(
    mission: Mission,
    unique_samples: int = UNIQUE_SAMPLES,
    on_stage: Callable[[str, Any], object] | None = None,
) -> Plan:
    """Plan, time and summarise a mission: validity, OMPL, time scaling.

    Args:
        mission: the mission (``load_mission``).
        unique_samples: how many evenly spaced samples are checked to be the only stable rest
            (the direct problem; 0: none, no ``unique_stable_fraction`` in the summary).
        on_stage: called as each stage ends, with its name and result: ``("kernels", checker)``
            once the compiled kernels are loaded (a process forked from here on starts with
            them), ``("path", GeometricPath)`` after the search, ``("timed", TimedPlan)`` after
            the timing (``aerotow plan`` starts its helpers and their work there, and shows the
            stage).

    Returns:
        The plan: path, timed samples, summary (plan.json) and clearance.

    Raises:
        PlanningFailedError: a leg has no exact solution within the planner's time limit.
        InfeasibleError: a start, goal or waypoint pose with no valid configuration (naming
            the binding constraint).
        AerotowError: a team of fewer than three robots, a tilt beyond the bounds, start and
            goal that coincide, or a planner failure.
    """
    team = mission_team(mission)
    if team.n < 3:
        raise AerotowError(f"team: has {team.n} robots; planning needs at least 3")
    lim = mission.limits
    checker = ForceChecker.of(team, mission, lim.tracking_margin_m)
    load_kernels(checker)
    stage = on_stage if on_stage is not None else (lambda name, value: None)
    stage("kernels", checker)
    check_tilt(mission)
    states = initial_states(checker, mission)
    space = space_bounds(checker, mission, np.array([s[:6] for s in states]))
    p = mission.planner
    path = plan_path(
        checker, space, states, p.name, p.time_limit_s, p.simplify, p.seed, p.range,
        while_searching=_import_timing,
    )  # fmt: skip
    stage("path", path)
    rl, tm = mission.robot_limits, mission.timing
    timed = time_path(
        checker,
        path.waypoints,
        rl.v_max,
        rl.a_max,
        tm.model,
        tm.quasi_static_m,
        tm.margin,
        tm.rate_hz,
        path.leg_ends,
        reshape=tm.reshape_moves,
    )
    stage("timed", timed)
    g = geometry(checker, timed.states, timed.wrenches)
    clear = min_clearance(checker, g)
    stops = geometry(checker, np.array(states)).robots
    fmin = timed.fmin_hz
    unique = (
        uniqueness_summary(team, *unique_samples_of(timed, unique_samples))
        if unique_samples
        else {}
    )
    summary = PlanSummary(
        mission=mission.name,
        solved=True,
        robots=team.n,
        free_coordinates=checker.fm.dim,
        planner=path.planner,
        seed=p.seed,
        planning_time_s=path.planning_time_s,
        edges_checked=path.edges_checked,
        waypoints=len(path.waypoints),
        timing_model=timed.model,
        duration_s=float(timed.t[-1]),
        duration_lower_bound_s=duration_lower_bound(stops, rl.v_max, rl.a_max),
        time_scale=timed.scale,
        path_length=float(np.linalg.norm(np.diff(path.waypoints, axis=0), axis=1).sum()),
        payload_path_length_m=float(
            np.linalg.norm(np.diff(timed.states[:, :3], axis=0), axis=1).sum()
        ),
        min_separation_m=float(min_separation(timed.robots).min()),
        min_tension_n=float(timed.tensions.min()),
        max_tension_n=float(timed.tensions.max()),
        lambda_max_n=checker.lambda_max,
        max_thrust_n=float(timed.thrust.max()),
        f_max_n=checker.f_max,
        min_clearance_m=float(clear.min()),
        clearance_m=lim.clearance_m,
        tracking_margin_m=lim.tracking_margin_m,
        min_natural_frequency_hz=float(np.nanmin(fmin)) if np.isfinite(fmin).any() else None,
        acceleration_bound_m_s2=timed.a_bound,
        max_speed_m_s=float(np.linalg.norm(timed.velocities, axis=2).max()),
        max_acceleration_m_s2=float(np.linalg.norm(timed.accelerations, axis=2).max()),
        max_payload_acceleration_m_s2=float(
            np.linalg.norm(timed.payload_acceleration, axis=1).max()
        ),
        corner_blend=timed.blend,
        start=timed.states[0].tolist(),
        goal=timed.states[-1].tolist(),
        room={"min": list(mission.room.min), "max": list(mission.room.max)},
        obstacles=[{"center": o.center, "size": o.size} for o in mission.obstacles],
        robot_radius_m=float(team.radii.max()),
        radius=team.radii.tolist(),  # per robot, m (what the replay draws)
        team=mission.team,
        **unique,
    )
    return Plan(mission, team, checker, path, timed, summary, clear)


def plan_table(plan: Plan) -> dict[str, np.ndarray]:
    """The columns of ``plan.parquet``."""
    tp = plan.timed
    n = plan.team.n
    quat = quaternion_from_rotation(tp.rotation)  # w x y z
    cols = {"t": tp.t}
    for j, k in enumerate("xyz"):
        cols[f"payload_{k}"] = tp.states[:, j]
    for j, k in enumerate(("qw", "qx", "qy", "qz")):
        cols[f"payload_{k}"] = quat[:, j]
    for j, k in enumerate(("roll", "pitch", "yaw")):
        cols[f"payload_{k}"] = tp.states[:, 3 + j]
    for i in range(n):
        for j, k in enumerate("xyz"):
            cols[f"robot{i}_{k}"] = tp.robots[:, i, j]
        for j, k in enumerate("xyz"):
            cols[f"robot{i}_v{k}"] = tp.velocities[:, i, j]
        for j, k in enumerate("xyz"):
            cols[f"robot{i}_a{k}"] = tp.accelerations[:, i, j]
    for i in range(n):
        cols[f"tension{i}"] = tp.tensions[:, i]
    for j in range(plan.checker.fm.dim):
        cols[f"z{j}"] = tp.states[:, 6 + j]
    if n == 3:  # the paper's chart of the same configurations
        from aerotow.statics.normalized import normalized_from_robots

        qh = normalized_from_robots(plan.team, tp.states[:, :3], tp.rotation, tp.robots)
        cols["xhat1"], cols["yhat1"], cols["yhat2"] = qh[:, 0, 0], qh[:, 0, 1], qh[:, 1, 1]
    for j, k in enumerate("xyz"):
        cols[f"payload_a{k}"] = tp.payload_acceleration[:, j]
    cols["min_natural_frequency_hz"] = tp.fmin_hz
    return cols


def flight_scenario(plan: Plan, plan_file: str = "plan.parquet") -> dict:
    """A scenario (as a mapping) that takes off into the plan's start, flies it and lands."""
    tp = plan.timed
    s0 = tp.states[0]
    gap = plan.mission.limits.min_separation_m - 2 * float(plan.team.radii.max())
    influence = max(0.05, gap - 0.1)
    return {
        "name": f"fly-{plan.mission.name}",
        "description": f"take off, fly the plan of mission {plan.mission.name}, set down, land",
        "team": plan.mission.team,
        # the built-in team is planned as the paper's plate (its statics); fly the same payload
        # (the frame's centre of mass, on the perimeter's centroid, differs by 0.3 mm)
        "paper_inertia_model": "plate",
        "start": "ground",
        "configuration": {
            "pose": [float(x) for x in s0[:6]],
            "normalized": None,
            "robots": tp.robots[0].tolist(),
        },
        "hold_s": 3.0,
        "trajectory": plan_file,
        # the robots tilt about 80 ms behind their commands (the attitude loop's delay), and
        # lag the plan by as much at speed: fly their references that far ahead (measured on
        # transport-arena-fast seed 0: payload error max 11.8 cm without, 7.6 cm with)
        "trajectory_lead_s": "attitude",
        # the plan keeps the robots min_separation_m apart; collision avoidance acts only below
        # 0.1 m less than that, as a safety net, instead of pushing the planned formation apart
        "avoidance": {"influence_m": influence},
        # landing sets a level payload down: only from a level end pose
        "land": bool(np.allclose(tp.states[-1, 3:5], 0.0, atol=1e-9)),
        "obstacles": [{"center": o.center, "size": o.size} for o in plan.mission.obstacles],
        "room": {"min": list(plan.mission.room.min), "max": list(plan.mission.room.max)},
        "duration": 1.0,  # set from the schedule below
    }


def write_table(plan: Plan, out: Path) -> Path:
    """Write ``out/plan.parquet`` (the columns of ``plan_table``, float64) through a temporary
    file; returns its path. The table is built from the arrays' buffers: ``pa.table`` of a dict
    would first import pandas to ask whether it is a DataFrame (a quarter of a second)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from aerotow.io import atomic_write

    cols = plan_table(plan)
    arrays = []
    for c in cols.values():
        c = np.ascontiguousarray(c, dtype=np.float64)
        arrays.append(pa.Array.from_buffers(pa.float64(), len(c), [None, pa.py_buffer(c)]))
    table = pa.Table.from_arrays(arrays, names=list(cols))
    path = Path(out) / "plan.parquet"
    atomic_write(path, lambda f: pq.write_table(table, f))
    return path


def flight_duration(plan: Plan) -> float:
    """s: how long the flight scenario (``flight_scenario``) of the plan runs: its schedule's end
    (``flight_end``) and half a second, rounded up to a whole second."""
    return float(np.ceil(flight_end(plan) + 0.5))


def flight_end(plan: Plan) -> float:
    """s: the end of the flight scenario's schedule (take-off, the plan, hold, set-down,
    landing). It is the simulator's own schedule (``aerotow.sim.phases.ground_flight_end``:
    its segment functions, the same sums), from the values the scenario and plan.parquet hold:
    the team the scenario flies, its configuration (the pose as written, the plan's first
    robots), the track's length and its end (the pose through plan.parquet's quaternion), so it
    is the number ``aerotow.sim.setup.setup`` gives (test), without reading the file back,
    validating the scenario or importing MuJoCo: a millisecond in the planning process, where
    the set-up cost a helper process 0.3 CPU-s."""
    from aerotow.model.pose import Pose, rotation_from_quaternion
    from aerotow.sim.phases import ground_flight_end

    sc, tp = flight_scenario(plan), plan.timed
    # the team the scenario flies: the paper's as a plate (flight_scenario), or the team file
    team = paper_team(sc["paper_inertia_model"]) if sc["team"] is None else plan.team
    pose = Pose.from_vector(np.array(sc["configuration"]["pose"], dtype=float))
    targets = np.array(sc["configuration"]["robots"], dtype=float)
    quat = quaternion_from_rotation(tp.rotation[-1:])  # plan.parquet's last row
    end_pose = Pose(tp.states[-1, :3].copy(), rotation_from_quaternion(quat[-1]))
    track_s = float(tp.t[-1] - tp.t[0])
    return ground_flight_end(
        team, pose, targets, track_s, end_pose, tp.robots[-1], sc["hold_s"], sc["land"]
    )


def kernels_built() -> bool:
    """Whether every kernel a plan uses is built (``aerotow._aot``); False: the first plan
    builds them (about a minute)."""
    from aerotow._aot import built
    from aerotow.plan.forces import KERNEL_MODULES

    return all(built(m) for m in KERNEL_MODULES)


def write_documents(
    plan: Plan, out: Path, duration: float, extra: dict | None = None
) -> PlanSummary:
    """Write ``out/scenario.yaml`` (the flight, ``duration`` s long) and ``out/plan.json`` (the
    summary with the ``extra`` fields, e.g. the uniqueness of ``finishing``, and
    ``flight_duration_s``), each through a temporary file; returns the summary written."""
    import yaml

    from aerotow.io import atomic_write

    out = Path(out)
    sc = flight_scenario(plan)
    sc["duration"] = float(duration)
    if sc["team"] is not None:
        sc["team"] = str(Path(sc["team"]).resolve())
    text = yaml.safe_dump(sc, sort_keys=False, default_flow_style=None)
    atomic_write(out / "scenario.yaml", lambda f: f.write(text), "w")
    summary = dataclasses.replace(plan.summary, **(extra or {}), flight_duration_s=sc["duration"])
    text = json.dumps(summary.to_dict(), indent=2)
    atomic_write(out / "plan.json", lambda f: f.write(text), "w")
    return summary


def write_plan(plan: Plan, out: Path) -> PlanSummary:
    """Write the plan's data files into ``out`` (plan.parquet, plan.json, scenario.yaml); returns
    the summary written (with ``flight_duration_s``). The figure (plan.png) is the report layer's:
    ``report.plan_figures.plan_figure``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_table(plan, out)
    return write_documents(plan, out, flight_duration(plan))
