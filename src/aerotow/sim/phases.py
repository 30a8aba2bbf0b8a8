"""The team's schedules: take-off, holds, moves between poses, set-down and landing.

Each is a list of ``aerotow.sim.schedule.Segment`` (rest-to-rest transitions and holds of robot
positions and cable feedforward); the simulator follows any such schedule through its
``reference(t)``. Configurations come from the statics (the closed form for three robots, or
explicit robot positions), feedforward from the statics of the team the controller believes in.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from aerotow.errors import AerotowError
from aerotow.model import Pose, Team
from aerotow.model.payload import Payload
from aerotow.sim.schedule import Schedule, Segment
from aerotow.statics import solve_normalized, tensions_from_positions

if TYPE_CHECKING:
    from aerotow.sim.scenario import Scenario
    from aerotow.statics.elastic import ElasticRest
    from aerotow.vehicle.params import QuadrotorParams


def configuration(team: Team, spec, field_name: str) -> tuple[Pose, np.ndarray]:
    """Pose and robot positions of a configuration or plan step (``normalized`` for three robots
    through the closed form, or explicit ``robots``)."""
    pose = Pose.from_vector(np.array(spec.pose))
    if spec.robots is not None:
        q = np.array(spec.robots, dtype=float)
        if q.shape != (team.n, 3):
            raise AerotowError(f"{field_name}.robots: needs {team.n} positions, one per cable")
        return pose, q
    return pose, solve_normalized(team, pose.position, pose.rotation, *spec.normalized).robots


def feedforward(team: Team, pose: Pose, robots: np.ndarray, field_name: str) -> np.ndarray:
    """(n, 3) N: the cable forces the robots carry at a configuration, by the statics of ``team``."""
    att = pose.to_world(team.payload.attachments, team.payload.com)
    lam, res = tensions_from_positions(robots, att, pose.position, team.payload.mass, team.gravity)
    if res > 1e-6 or np.any(lam < 0):
        raise AerotowError(
            f"{field_name}: the robot positions do not hold the payload at the pose "
            f"(relative residual {res:.1e}, tensions {np.round(lam, 4).tolist()} N)"
        )
    u = (robots - att) / np.linalg.norm(robots - att, axis=1, keepdims=True)
    return lam[:, None] * u


def ground_pose(team: Team, pose: Pose) -> Pose:
    """The payload resting level on the ground under ``pose`` (same x, y, yaw): its lowest contact
    sphere (15 mm radius, at an attachment point) touches the floor. Also the ground start of a run."""
    yaw = np.arctan2(pose.rotation[1, 0], pose.rotation[0, 0])
    level = Pose.from_euler([0.0, 0.0, 0.0], 0.0, 0.0, yaw)
    a = (team.payload.attachments - team.payload.com) @ level.rotation.T
    return Pose(
        np.array([pose.position[0], pose.position[1], 0.015 - a[:, 2].min()]), level.rotation
    )


def ground_attachments(team: Team, pose: Pose) -> np.ndarray:
    """World attachment points of the payload resting on the ground under ``pose``."""
    return ground_pose(team, pose).to_world(team.payload.attachments, team.payload.com)


def believed_team(team: Team, mismatch) -> Team:
    """The team the controller believes in: payload mass (and inertia) and cable lengths scaled by
    the scenario's mismatch factors."""
    p = team.payload
    payload = Payload(
        p.attachments,
        p.mass * mismatch.payload_mass_factor,
        p.com,
        p.inertia * mismatch.payload_mass_factor,
        p.name,
    )
    return Team(
        payload, team.cable_lengths * mismatch.cable_length_factor, team.robots, team.gravity
    )


def start_placement(
    sc: Scenario, team: Team, pose: Pose, targets: np.ndarray
) -> tuple[Pose, np.ndarray, ElasticRest | None]:
    """Where a run of ``sc`` starts (``setup``'s start; the schedule's pick-up starts there too):
    the payload's pose, the robots' positions (n, 3) m, and the elastic rest under the targets
    (None for a ground start), whose cable forces set the integrators' hold."""
    from aerotow.model.pose import rotation_from_euler
    from aerotow.statics.elastic import elastic_rest, restretch

    offset = np.array(sc.payload_offset)
    start = Pose(
        pose.position + offset[:3],
        rotation_from_euler(*offset[3:]) @ pose.rotation,
    )
    initial_robots = targets
    rest = None
    if sc.start == "ground":
        # payload resting level on the ground under its design position (its contact spheres of
        # 15 mm radius touch the floor), robots landed under their targets, cables slack
        start = ground_pose(team, pose)
        initial_robots = targets.copy()
        initial_robots[:, 2] = 0.03
        if sc.robots_fixed:
            raise AerotowError("start = 'ground': needs flying robots (robots_fixed: false)")
    else:
        # start at rest in equilibrium: the payload where the elastic statics put it under the
        # robots at their targets, every cable already stretched by T l / EA (a start at the
        # rigid pose has every cable at its natural length, slack, and the payload drops onto
        # them: a snap of 1.8 times the hold tension), the integrators at the hold
        rest = elastic_rest(team, targets, pose)
        start = Pose(
            rest.pose.position + offset[:3], rotation_from_euler(*offset[3:]) @ rest.pose.rotation
        )
        att_off = start.to_world(team.payload.attachments, team.payload.com)
        if np.any(
            np.linalg.norm(targets - att_off, axis=1) > team.cable_lengths + rest.stretch + 1e-12
        ):
            # the offset stretches some cable further: move the pose the least distance back onto
            # the set where every cable carries its rest stretch, so the release starts without a
            # snap (an offset that only slackens cables, such as a lift, is kept: the payload then
            # falls onto them)
            start = restretch(team, targets, start, rest.stretch)
    att0 = start.to_world(team.payload.attachments, team.payload.com)
    if sc.start == "ground" and np.any(
        np.linalg.norm(initial_robots - att0, axis=1) >= team.cable_lengths
    ):
        raise AerotowError(
            "start = 'ground': a landed robot would stretch its cable; the configuration "
            "needs cables leaning less from the vertical"
        )
    return start, initial_robots, rest


def trajectory_lead(sc: Scenario, vehicle: QuadrotorParams) -> float:
    """How far ahead the robots' references of the planned trajectory are read, s: the
    scenario's ``trajectory_lead_s``, ``attitude`` being the vehicle's tilt delay."""
    lead = sc.trajectory_lead_s
    return vehicle.tilt_delay_s if lead == "attitude" else float(lead)


def schedule_start(sc: Scenario, team: Team):
    """What the schedule starts from, for ``setup`` and ``schedule_of`` alike: (pose, targets
    (n, 3) m, the believed team, its feedforward (n, 3) N at the configuration, the start pose,
    the initial robots (n, 3) m, the elastic rest or None)."""
    pose, targets = configuration(team, sc.configuration, "configuration")
    believed = believed_team(team, sc.mismatch)
    ff = feedforward(believed, pose, targets, "configuration")
    start, initial, rest = start_placement(sc, team, pose, targets)
    return pose, targets, believed, ff, start, initial, rest


def schedule_of(sc: Scenario) -> Schedule:
    """The schedule of a run of ``sc``, as ``aerotow.sim.setup.setup`` builds it (the same
    ``schedule_start`` and ``build_schedule``), without the MuJoCo model (and without importing
    MuJoCo): the segments, their times and the track with its lead."""
    from aerotow.sim.scenario import scenario_team, scenario_vehicle

    team = scenario_team(sc)
    pose, targets, believed, ff, start, initial, _ = schedule_start(sc, team)
    lead = trajectory_lead(sc, scenario_vehicle(sc))
    return build_schedule(sc, team, believed, pose, targets, ff, initial, start, lead)


def pickup(
    team: Team,
    pose: Pose,
    targets: np.ndarray,
    ff: np.ndarray,
    initial: np.ndarray,
    start_pose: Pose,
) -> list[Segment]:
    """The take-off of a ground start (``build_schedule``'s first segments): the robots rise from
    ``initial`` to the taut height over the payload resting at ``start_pose``, take up its load
    ``ff`` (n, 3) N and lift it to the configuration (``pose``, ``targets``)."""
    segs: list[Segment] = []
    # Pick-up (measured, tests/test_fidelity.py): once taut, a cable is a spring far stiffer
    # than the robot's position loop, so its tension follows the force the robot pushes
    # with, not its position; and a robot hovering just below the taut height jitters by
    # about 1 mm at 1 cm/s (motion-capture noise through the loop), so a slow approach taps
    # the cable again and again. Hence: (A) rise briskly, cables slack, to 3 cm below the
    # taut height; (B) slowly to 3 mm below it; (C) fade the feedforward in over 0.6 s with
    # the references held: the robots take up the last 3 mm under a force that grows past
    # the jitter at once, each cable goes taut once, and the payload leaves the ground
    # when the cables carry its weight; (D) rise to the target (peak 0.35 m/s).
    ground = start_pose  # the payload at rest on the ground
    q_taut = _taut_positions(team, pose, targets)
    far, near = q_taut - [0.0, 0.0, 0.03], q_taut - [0.0, 0.0, _PICKUP_GAP_M]
    far[:, 2] = np.maximum(far[:, 2], initial[:, 2])
    t1 = max(2.0, 1.875 * float(np.abs(far - initial).max()) / 0.6)
    segs.append(Segment(0.0, t1, initial, far, 0.0 * ff, 0.0 * ff, ground, -1))
    t2 = t1 + 2.0
    segs.append(Segment(t1, t2, far, near, 0.0 * ff, 0.0 * ff, ground, -1))
    t3 = t2 + _LOAD_S
    segs.append(Segment(t2, t3, near, near, 0.0 * ff, ff, ground, -1))
    t4 = t3 + max(4.0, 1.875 * float(np.abs(targets - near).max()) / 0.35)
    segs.append(Segment(t3, t4, near, targets, ff, ff, pose, -1, pose_from=ground))
    return segs


def ground_flight_end(
    team: Team,
    pose: Pose,
    targets: np.ndarray,
    track_s: float,
    end_pose: Pose,
    end_robots: np.ndarray,
    hold_s: float,
    land: bool,
) -> float:
    """s: the end of the schedule ``build_schedule`` makes for a ground start that lifts the
    payload to (``pose``, ``targets`` (n, 3) m), holds ``hold_s``, flies a planned track of
    ``track_s`` s that ends at (``end_pose``, ``end_robots``), holds ``hold_s`` and, if
    ``land``, sets down and lands (a plan's flight, ``aerotow.plan.run.flight_scenario``). The
    same segment functions and the same sums in the same order as ``build_schedule``, from
    plain values: no scenario to validate, no plan file to read, no MuJoCo model (the
    segments' times do not depend on the feedforward, which is left at zero here)."""
    zero = np.zeros_like(np.asarray(targets, dtype=float))
    initial = np.array(targets, dtype=float)
    initial[:, 2] = 0.03  # landed under their targets, as ``start_placement``
    t = pickup(team, pose, targets, zero, initial, ground_pose(team, pose))[-1].t1
    t = t + max(hold_s, 1e-9)  # the hold at the configuration
    t = t + track_s  # the track (``trajectory_segments``)
    t = t + max(hold_s, 1e-9)  # the hold at its end
    if land:
        t = landing(team, team, end_pose, end_robots, zero, t, hold_s)[-1].t1
    return t


def build_schedule(
    sc: Scenario,
    team: Team,
    believed: Team,
    pose: Pose,
    targets: np.ndarray,
    ff: np.ndarray,
    initial: np.ndarray,
    start_pose: Pose,
    lead: float = 0.0,
) -> Schedule:
    """The run's schedule: pick-up from the ground (``start: ground``), the first hold, the
    ``plan`` steps, the planned trajectory (its robots' references ``lead`` s ahead) and the
    landing."""
    segs: list[Segment] = []
    t = 0.0
    if sc.start == "ground":
        segs += pickup(team, pose, targets, ff, initial, start_pose)
        t = segs[-1].t1
    segs.append(Segment(t, t + max(sc.hold_s, 1e-9), targets, targets, ff, ff, pose, 0))
    t = segs[-1].t1
    q_prev, ff_prev, p_prev = targets, ff, pose
    for j, step in enumerate(sc.plan):
        p, q = configuration(team, step, f"plan.{j}")
        feedforward(team, p, q, f"plan.{j}")  # the real team must be able to hold it
        f = feedforward(believed, p, q, f"plan.{j}")
        segs.append(Segment(t, t + step.move_s, q_prev, q, ff_prev, f, p, -1, pose_from=p_prev))
        t += step.move_s
        segs.append(Segment(t, t + max(step.hold_s, 1e-9), q, q, f, f, p, j + 1))
        t = segs[-1].t1
        q_prev, ff_prev, p_prev = q, f, p
    if sc.trajectory is not None:
        from aerotow.sim.trajectory import trajectory_segments

        segs += trajectory_segments(
            sc, team, believed, t, q_prev, p_prev, ff_prev, feedforward, lead
        )
        t = segs[-1].t1
        q_prev, ff_prev, p_prev = segs[-1].q_to, segs[-1].ff_to, segs[-1].pose
    if sc.land:
        segs += landing(team, believed, p_prev, q_prev, ff_prev, t, sc.hold_s)
    return Schedule(tuple(segs))


def _taut_positions(team: Team, pose: Pose, q: np.ndarray) -> np.ndarray:
    """(n, 3) m: robots at the horizontal positions of ``q`` at the height where each cable is just
    taut over the payload resting on the ground under ``pose``."""
    att = ground_attachments(team, pose)
    horiz = np.linalg.norm(q[:, :2] - att[:, :2], axis=1)
    out = q.copy()
    out[:, 2] = att[:, 2] + np.sqrt(np.maximum(team.cable_lengths**2 - horiz**2, 0.0))
    return out


#: m: how far below the taut height the robots wait before the feedforward takes the load (more
#: than their jitter, little enough that they meet the cable slowly), and s: how fast it does.
_PICKUP_GAP_M, _LOAD_S = 0.003, 0.6
#: m and s: at set-down the references wait this far below the taut height while the feedforward
#: fades out this fast (the robots then drop away from the cables faster than they jitter).
_SETDOWN_GAP_M, _UNLOAD_S = 0.03, 0.3


def landing(
    team: Team, believed: Team, pose: Pose, q: np.ndarray, ff: np.ndarray, t: float, rest_s: float
) -> list[Segment]:
    """Set the payload down and land, the pick-up in reverse: lower the configuration (level,
    same yaw, same cables) until the payload is 1 cm above the ground, then slowly until the
    robots are at the taut height over the grounded payload (it touches down; the cables still
    carry the feedforward) and hold 1 s while it settles; fade the feedforward out over 0.3 s with
    the references 3 cm below the taut height (each cable goes slack once: the robots drop away
    from it faster than they jitter); lower them 2 cm more; descend; cut the motors."""
    ground = ground_pose(team, pose)
    above = Pose(ground.position + [0.0, 0.0, 0.01], ground.rotation)
    # keep each cable's offset from its attachment point, over the lowered, level payload
    offsets = q - pose.to_world(team.payload.attachments, team.payload.com)
    q_ground = ground.to_world(team.payload.attachments, team.payload.com) + offsets
    q_taut = _taut_positions(team, ground, q_ground)
    q_above = q_taut + [0.0, 0.0, 0.01]
    ff_above = feedforward(believed, above, q_above, "land")
    segs = []
    t1 = t + max(4.0, 1.875 * float(np.abs(q_above - q).max()) / 0.3)
    segs.append(Segment(t, t1, q, q_above, ff, ff_above, above, -1, pose_from=pose))
    t2 = t1 + 2.0
    segs.append(Segment(t1, t2, q_above, q_taut, ff_above, ff_above, ground, -1, pose_from=above))
    t2b = t2 + 1.0  # the payload settles on the ground, the cables still carrying the load
    segs.append(Segment(t2, t2b, q_taut, q_taut, ff_above, ff_above, ground, -1))
    q_near = q_taut - [0.0, 0.0, _SETDOWN_GAP_M]
    t3 = t2b + _UNLOAD_S
    segs.append(Segment(t2b, t3, q_near, q_near, ff_above, 0.0 * ff, ground, -1))
    q_slack = q_taut - [0.0, 0.0, 0.05]
    t4 = t3 + 1.0
    segs.append(Segment(t3, t4, q_near, q_slack, 0.0 * ff, 0.0 * ff, ground, -1))
    q_land = q_slack.copy()
    q_land[:, 2] = 0.03
    t5 = t4 + max(3.0, 1.875 * float(np.abs(q_land - q_slack).max()) / 0.4)
    segs.append(Segment(t4, t5, q_slack, q_land, 0.0 * ff, 0.0 * ff, ground, -1))
    segs.append(
        Segment(
            t5,
            t5 + max(rest_s, 1.0),
            q_land,
            q_land,
            0.0 * ff,
            0.0 * ff,
            ground,
            -1,
            motors_off=True,
        )
    )
    return segs
