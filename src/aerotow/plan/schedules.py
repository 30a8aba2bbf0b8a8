"""The team's schedules: take-off, holds, moves between poses, set-down and landing.

Each is a list of ``aerotow.sim.schedule.Segment`` (rest-to-rest transitions and holds of robot
positions and cable feedforward); the simulator follows any such schedule through its
``reference(t)``. Configurations come from the statics (the closed form for three robots, or
explicit robot positions), feedforward from the statics of the team the controller believes in.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial.transform import Rotation

from aerotow.errors import AerotowError
from aerotow.model import Pose, Team
from aerotow.sim.schedule import Schedule, Segment
from aerotow.statics import solve_normalized, tensions_from_positions

if TYPE_CHECKING:
    from aerotow.sim.scenario import Scenario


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


def project_onto_cables(team: Team, robots: np.ndarray, pose: Pose, iterations: int = 50) -> Pose:
    """The pose nearest ``pose`` (minimum-norm Gauss-Newton in (dr, dtheta)) with every cable at its
    length. robots: (n, 3) m."""
    a = team.payload.attachments - team.payload.com
    r, R = pose.position.copy(), pose.rotation.copy()
    for _ in range(iterations):
        b = a @ R.T
        e = r + b - robots
        dist = np.linalg.norm(e, axis=1)
        g = dist - team.cable_lengths
        if np.abs(g).max() < 1e-13:
            break
        u = e / dist[:, None]
        J = np.concatenate([u, np.cross(b, u)], axis=1)
        step = -np.linalg.pinv(J) @ g
        r = r + step[:3]
        R = Rotation.from_rotvec(step[3:]).as_matrix() @ R
    return Pose(r, R)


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


def build_schedule(
    sc: Scenario,
    team: Team,
    believed: Team,
    pose: Pose,
    targets: np.ndarray,
    ff: np.ndarray,
    initial: np.ndarray,
    start_pose: Pose,
) -> Schedule:
    segs: list[Segment] = []
    t = 0.0
    if sc.start == "ground":
        # Take-off in two moves: up to just below the height where each cable becomes taut (cables
        # slack, brisk), then a slow rest-to-rest rise during which the cables take the load
        # gradually (peak speed 0.25 m/s) and the feedforward fades in: no jerk at pick-up.
        att = ground_attachments(team, pose)
        horiz = np.linalg.norm(targets[:, :2] - att[:, :2], axis=1)
        z_taut = att[:, 2] + np.sqrt(np.maximum(team.cable_lengths**2 - horiz**2, 0.0))
        pre = targets.copy()
        pre[:, 2] = np.maximum(z_taut - 0.015, initial[:, 2])
        t1 = max(2.0, 1.875 * float(np.abs(pre - initial).max()) / 0.6)
        ground = start_pose  # the payload at rest on the ground
        segs.append(Segment(0.0, t1, initial, pre, 0.0 * ff, 0.0 * ff, ground, -1))
        t2 = t1 + max(4.0, 1.875 * float(np.abs(targets - pre).max()) / 0.25)
        # the payload leaves the ground after the first few centimetres: carry its weight by then
        segs.append(
            Segment(t1, t2, pre, targets, 0.0 * ff, ff, pose, -1, ff_span=0.1, pose_from=ground)
        )
        t = t2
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

        segs += trajectory_segments(sc, team, believed, t, q_prev, p_prev, ff_prev, feedforward)
        t = segs[-1].t1
        q_prev, ff_prev, p_prev = segs[-1].q_to, segs[-1].ff_to, segs[-1].pose
    if sc.land:
        segs += landing(team, believed, p_prev, q_prev, ff_prev, t, sc.hold_s)
    return Schedule(tuple(segs))


def landing(
    team: Team, believed: Team, pose: Pose, q: np.ndarray, ff: np.ndarray, t: float, rest_s: float
) -> list[Segment]:
    """Set the payload down and land: lower the configuration (level, same yaw, same cables) until
    the payload is 1 cm above the ground, lower the robots 10 cm more while the feedforward fades
    (the payload settles, the cables go slack), descend to the ground, cut the motors."""
    ground = ground_pose(team, pose)
    above = Pose(ground.position + [0.0, 0.0, 0.01], ground.rotation)
    # keep each cable's offset from its attachment point, over the lowered, level payload
    offsets = q - pose.to_world(team.payload.attachments, team.payload.com)
    q_above = above.to_world(team.payload.attachments, team.payload.com) + offsets
    ff_above = feedforward(believed, above, q_above, "land")
    segs = []
    t1 = t + max(4.0, 1.875 * float(np.abs(q_above - q).max()) / 0.3)
    segs.append(Segment(t, t1, q, q_above, ff, ff_above, above, -1, pose_from=pose))
    q_slack = q_above - [0.0, 0.0, 0.1]
    t2 = t1 + 3.0
    segs.append(Segment(t1, t2, q_above, q_slack, ff_above, 0.0 * ff, ground, -1, pose_from=above))
    q_land = q_slack.copy()
    q_land[:, 2] = 0.03
    t3 = t2 + max(3.0, 1.875 * float(np.abs(q_land - q_slack).max()) / 0.4)
    segs.append(Segment(t2, t3, q_slack, q_land, 0.0 * ff, 0.0 * ff, ground, -1))
    segs.append(
        Segment(
            t3,
            t3 + max(rest_s, 1.0),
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
