"""A scenario's team and vehicle, the checks that need the team, and the scenario as run.

``scenario_team`` and ``scenario_vehicle`` build what a scenario names; ``check_scenario_team``
refuses what only the team can tell (a fault on a robot it lacks, one position per cable, a
thrust beyond f_max); ``resolved`` writes the scenario with the team and vehicle in full, the
mapping a run folder's ``scenario.yaml`` holds. The names are importable from
``aerotow.sim.scenario``.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import TYPE_CHECKING, Any

from aerotow.errors import AerotowError
from aerotow.model.team import Team
from aerotow.model.team_file import TeamSpec
from aerotow.vehicle.params import QuadrotorParams

if TYPE_CHECKING:
    from aerotow.sim.scenario import Scenario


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
