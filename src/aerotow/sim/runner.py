"""Running a scenario: the event loop between MuJoCo steps, at the real rates, in simulated time.

Physics steps at ``physics.timestep`` with the attitude loop inside it (MuJoCo actuators). Between
steps, events happen at integer step counts: motion capture samples (100 Hz, Gaussian noise on
position and yaw), the 20 Hz command link (controller on the latest estimate, zero-order hold,
applied after the latency), faults (thrust scaled on one robot for an interval), pushes on the
payload, wind on the robots (constant plus an Ornstein-Uhlenbeck gust, seeded), and logging.
Wall-clock time is measured only to report the real-time factor.
"""

from __future__ import annotations

import json
import time
from collections import deque
from dataclasses import dataclass, field, replace
from pathlib import Path

import mujoco
import numpy as np
from rich.progress import Progress
from scipy.spatial.transform import Rotation

from aerotow.control.avoidance import repulsion
from aerotow.control.position import ControllerState, PIDGains, position_control
from aerotow.errors import AerotowError
from aerotow.io import atomic_write
from aerotow.model import Pose, Team, load_team, paper_team
from aerotow.model.payload import Payload
from aerotow.sim._estimate_kernel import floor_contact_possible, mocap_update
from aerotow.sim.log import ParquetLog
from aerotow.sim.mjcf import ModelIndex, PhysicsConfig, build_model, set_robot_state
from aerotow.sim.modes import free_oscillation_report
from aerotow.sim.obstacles import ObstacleGate, scenario_boxes
from aerotow.sim.record import Recorder, columns
from aerotow.sim.scenario import Scenario
from aerotow.sim.schedule import Schedule, Segment
from aerotow.sim.trajectory import flight_report, trajectory_segments
from aerotow.statics import solve_normalized, tensions_from_positions
from aerotow.vehicle.params import QuadrotorParams, load_quadrotor


@dataclass(frozen=True)
class Setup:
    """Everything fixed for a run: team, vehicle, target configuration, feedforward, model."""

    scenario: Scenario
    team: Team
    believed: Team
    vehicle: QuadrotorParams
    pose: Pose
    targets: np.ndarray  # (n, 3) robot positions, m
    tensions: np.ndarray  # (n,) statics tensions at the target, N
    feedforward: np.ndarray  # (n, 3) N, from the believed team
    model: mujoco.MjModel = field(repr=False)
    index: ModelIndex = field(repr=False)
    initial_robots: np.ndarray = field(default=None, repr=False)  # (n, 3) m where the robots start
    schedule: Schedule = field(default=None, repr=False)
    boxes: object = field(default=None, repr=False)  # obstacles and walls (sim/obstacles.py)


def _believed(team: Team, mismatch) -> Team:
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


def _configuration(team: Team, spec, field_name: str) -> tuple[Pose, np.ndarray]:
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


def _feedforward(team: Team, pose: Pose, robots: np.ndarray, field_name: str) -> np.ndarray:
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


def _ground_pose(team: Team, pose: Pose) -> Pose:
    """The payload resting level on the ground under ``pose`` (same x, y, yaw): its lowest contact
    sphere (15 mm radius, at an attachment point) touches the floor. Also ``setup``'s ground start."""
    yaw = np.arctan2(pose.rotation[1, 0], pose.rotation[0, 0])
    level = Pose.from_euler([0.0, 0.0, 0.0], 0.0, 0.0, yaw)
    a = (team.payload.attachments - team.payload.com) @ level.rotation.T
    return Pose(
        np.array([pose.position[0], pose.position[1], 0.015 - a[:, 2].min()]), level.rotation
    )


def _ground_attachments(team: Team, pose: Pose) -> np.ndarray:
    """World attachment points of the payload resting on the ground under ``pose``."""
    return _ground_pose(team, pose).to_world(team.payload.attachments, team.payload.com)


def _schedule(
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
        att = _ground_attachments(team, pose)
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
        p, q = _configuration(team, step, f"plan.{j}")
        _feedforward(team, p, q, f"plan.{j}")  # the real team must be able to hold it
        f = _feedforward(believed, p, q, f"plan.{j}")
        segs.append(Segment(t, t + step.move_s, q_prev, q, ff_prev, f, p, -1, pose_from=p_prev))
        t += step.move_s
        segs.append(Segment(t, t + max(step.hold_s, 1e-9), q, q, f, f, p, j + 1))
        t = segs[-1].t1
        q_prev, ff_prev, p_prev = q, f, p
    if sc.trajectory is not None:
        segs += trajectory_segments(sc, team, believed, t, q_prev, p_prev, ff_prev, _feedforward)
        t = segs[-1].t1
        q_prev, ff_prev, p_prev = segs[-1].q_to, segs[-1].ff_to, segs[-1].pose
    if sc.land:
        segs += _landing(team, believed, p_prev, q_prev, ff_prev, t, sc.hold_s)
    return Schedule(tuple(segs))


def _landing(
    team: Team, believed: Team, pose: Pose, q: np.ndarray, ff: np.ndarray, t: float, rest_s: float
) -> list[Segment]:
    """Set the payload down and land: lower the configuration (level, same yaw, same cables) until
    the payload is 1 cm above the ground, lower the robots 10 cm more while the feedforward fades
    (the payload settles, the cables go slack), descend to the ground, cut the motors."""
    ground = _ground_pose(team, pose)
    above = Pose(ground.position + [0.0, 0.0, 0.01], ground.rotation)
    # keep each cable's offset from its attachment point, over the lowered, level payload
    offsets = q - pose.to_world(team.payload.attachments, team.payload.com)
    q_above = above.to_world(team.payload.attachments, team.payload.com) + offsets
    ff_above = _feedforward(believed, above, q_above, "land")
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


def setup(sc: Scenario) -> Setup:
    team = paper_team() if sc.team is None else load_team(sc.team)
    vehicle = load_quadrotor(**sc.vehicle)
    pose, targets = _configuration(team, sc.configuration, "configuration")
    believed = _believed(team, sc.mismatch)
    # the real team must hold the payload there (statics tensions, also for the summary); the
    # feedforward comes from what the controller believes about the payload and cables
    true_ff = _feedforward(team, pose, targets, "configuration")
    lam = np.linalg.norm(true_ff, axis=1)
    ff = _feedforward(believed, pose, targets, "configuration")
    offset = np.array(sc.payload_offset)
    start = Pose(
        pose.position + offset[:3],
        Rotation.from_euler("ZYX", offset[3:][::-1]).as_matrix() @ pose.rotation,
    )
    initial_robots = targets
    if sc.start == "ground":
        # payload resting level on the ground under its design position (its contact spheres of
        # 15 mm radius touch the floor), robots landed under their targets, cables slack
        start = _ground_pose(team, pose)
        initial_robots = targets.copy()
        initial_robots[:, 2] = 0.03
        if sc.robots_fixed:
            raise AerotowError("start = 'ground': needs flying robots (robots_fixed: false)")
    att0 = start.to_world(team.payload.attachments, team.payload.com)
    if sc.start == "ground" and np.any(
        np.linalg.norm(initial_robots - att0, axis=1) >= team.cable_lengths
    ):
        raise AerotowError(
            "start = 'ground': a landed robot would stretch its cable; the configuration "
            "needs cables leaning less from the vertical"
        )
    if sc.start != "ground" and np.any(
        np.linalg.norm(targets - att0, axis=1) > team.cable_lengths + 1e-12
    ):
        # the offset stretches some cable: move the pose the least distance back onto the set where
        # every cable is at its length, so the release starts without a snap (an offset that only
        # slackens cables, such as a lift, is kept: the payload then falls onto them)
        start = project_onto_cables(team, targets, start)
    boxes = scenario_boxes(sc.obstacles, sc.room) if sc.obstacles or sc.room else None
    model, index = build_model(
        team,
        vehicle,
        targets,
        start,
        PhysicsConfig(sc.physics.timestep, sc.physics.integrator),
        sc.robots_fixed,
        boxes,
    )
    schedule = _schedule(sc, team, believed, pose, targets, ff, initial_robots, start)
    made = Setup(
        sc, team, believed, vehicle, start, targets, lam, ff, model, index, initial_robots, schedule
    )
    return replace(made, boxes=boxes)


_MOCAP, _LOG, _CMD, _EDGE = 1, 2, 4, 8


def pid_gains(sc: Scenario) -> PIDGains:
    """The scenario's position-controller gains."""
    c = sc.control
    return PIDGains(tuple(c.kp), tuple(c.kd), tuple(c.ki), c.yaw)


def hover_inputs(s: Setup, gains: PIDGains) -> tuple[np.ndarray, ControllerState]:
    """Inputs nu (n, 4) and controller state for robots at rest at their targets: gravity and the
    cable feedforward alone (what a run starting in equilibrium applies before its first command)."""
    n = s.team.n
    nu, state, _ = position_control(
        s.vehicle,
        gains,
        ControllerState(np.zeros((n, 3))),
        s.targets,
        np.zeros((n, 3)),
        np.zeros(n),
        s.targets,
        s.feedforward,
        0.0,
        s.team.gravity,
    )
    return nu, state


def velocity_filter(period: float, tau: float = 0.08) -> tuple[float, float]:
    """(a, c) of the motion-capture velocity estimate v <- a v + c (x_k - x_{k-1}), a first-order
    filter (time constant tau, s) of finite differences at the sample period (s): with 1 mm noise
    at 100 Hz raw differences are 0.1 m/s."""
    a = float(np.exp(-period / tau))
    return a, (1.0 - a) / period


def _events(sc: Scenario, steps: int, k_mocap: int, k_log: int, k_cmd: int, dt: float):
    """Step counts (sorted) at which something happens, and what (bit flags): motion capture, log,
    command, the edge of a fault or a disturbance."""
    flags = np.zeros(steps + 1, dtype=np.int64)
    flags[::k_mocap] |= _MOCAP
    flags[::k_log] |= _LOG
    flags[::k_cmd] |= _CMD
    for t in [x for f in sc.faults for x in (f.start, f.end)] + [
        x for dist in sc.disturbances for x in (dist.time, dist.time + dist.duration)
    ]:
        if round(t / dt) <= steps:
            flags[round(t / dt)] |= _EDGE
    at = np.flatnonzero(flags)
    if at[-1] != steps:
        at = np.append(at, steps)
    return at.tolist(), flags[at].tolist()


class _Normals:
    """Zero-mean normals of a fixed shape and standard deviation (``scale``, broadcast to it) from
    one generator, drawn a chunk at a time (one call per chunk instead of one per sample; the
    sequence depends only on the seed)."""

    def __init__(self, rng: np.random.Generator, shape: tuple[int, ...], scale=1.0, chunk=1000):
        self.rng, self.shape, self.chunk = rng, shape, chunk
        self.scale = np.broadcast_to(np.asarray(scale, dtype=float), shape)
        self.buf, self.i = np.empty((0, *shape)), 0

    def next(self) -> np.ndarray:
        if self.i == len(self.buf):
            self.buf = self.rng.standard_normal((self.chunk, *self.shape)) * self.scale
            self.i = 0
        self.i += 1
        return self.buf[self.i - 1]


@dataclass
class RunResult:
    summary: dict
    log_path: Path | None


def run(
    sc: Scenario,
    out: Path | None,
    progress: bool = True,
    duration: float | None = None,
    seed: int | None = None,
) -> RunResult:
    """Simulate ``sc``; write ``out/log.parquet`` and ``out/summary.json`` when ``out`` is given.

    The loop visits only the steps where something happens (``_events``) and lets MuJoCo run the
    steps between them in C; per visit it does a handful of array operations, so the physics
    dominates the wall time (see bench/sim.py).
    """
    s = setup(sc)
    m, ix, n = s.model, s.index, s.team.n
    d = mujoco.MjData(m)
    set_robot_state(d, ix, s.initial_robots)
    mujoco.mj_forward(m, d)
    dt = m.opt.timestep
    T = sc.duration if duration is None else duration
    streams = np.random.SeedSequence(sc.seed if seed is None else seed).spawn(3)
    sig_p, sig_a = sc.noise.position_m, sc.noise.attitude_rad
    mocap_noise = _Normals(np.random.default_rng(streams[0]), (n, 4), [sig_p] * 3 + [sig_a])
    payload_noise = _Normals(np.random.default_rng(streams[1]), (1, 3), sig_p)
    gust_noise = _Normals(np.random.default_rng(streams[2]), (n, 3))
    steps = round(T / dt)
    k_log = max(1, round(1 / (sc.rates.log_hz * dt)))
    k_mocap = max(1, round(1 / (sc.rates.mocap_hz * dt)))
    k_cmd = max(1, round(1 / (sc.rates.command_hz * dt)))
    k_lat = round(sc.rates.latency_s / dt)
    gains = pid_gains(sc)
    ctrl_state = ControllerState(np.zeros((n, 3)))
    flying = not ix.fixed
    # hover inputs at the start: the feedforward alone (nothing while landed)
    nu = np.zeros((n, 4))
    if flying and sc.start != "ground":
        nu, ctrl_state = hover_inputs(s, gains)
        d.ctrl[:] = nu.ravel()
        # motors with lag start spun up to the hover inputs, not from rest
        lagged = np.flatnonzero(m.actuator_actadr >= 0)
        d.act[m.actuator_actadr[lagged]] = d.ctrl[lagged]
    pending: deque[tuple[int, np.ndarray]] = deque()  # (step when it applies, nu) in flight
    aware = sc.control.payload_aware
    pq = ix.payload_qpos
    payload_q = d.qpos[pq : pq + 3].reshape(1, 3)  # a view
    pay_last = payload_q.copy()
    pay_vel = np.zeros((1, 3))
    no_yaw = np.zeros(0)
    est_pos = s.initial_robots.copy()
    est_vel = np.zeros((n, 3))
    est_yaw = np.zeros(n)
    gust = np.zeros((n, 3))
    has_faults, use_aware = bool(sc.faults), aware.enabled
    external = bool(sc.disturbances) or (flying and (any(sc.wind.force) or sc.wind.gust_std > 0))
    robots_q = _robot_qpos_view(d, ix) if flying else None  # (n, 6) view: x y z yaw pitch roll
    block = k_mocap * dt
    a, c_v = velocity_filter(block)

    def apply(nu_now: np.ndarray, t_now: float) -> None:
        if flying:
            d.ctrl[:] = (_apply_faults(nu_now, sc.faults, t_now) if sc.faults else nu_now).ravel()

    # ground contact: MuJoCo's contact work is skipped while nothing can reach the floor before
    # the next motion-capture sample (decided there; 10 cm margin): identical results (test)
    gate = sc.physics.skip_far_contacts and m.npair > 0
    contact_ids = np.unique(m.pair_geom2) if gate else np.zeros(0, dtype=int)
    contact_rb = m.geom_rbound[contact_ids]
    contact_arm = float(np.linalg.norm(m.geom_pos[contact_ids], axis=1).max()) if gate else 0.0
    geom_xpos, qvel = d.geom_xpos, d.qvel
    contacts_on = True
    obst = ObstacleGate(m, s.boxes) if s.boxes is not None else None
    obstacle_contacts = 0
    # compiled code loads from numba's cache on first use: not inside the timing
    _load_kernels(s.vehicle)
    log = ParquetLog(out / "log.parquet", columns(n)) if out is not None else None
    recorder = Recorder(m, ix, n, s.schedule, log)
    t_wall = time.perf_counter()
    at, what = _events(sc, steps, k_mocap, k_log, k_cmd, dt)
    prog = Progress(transient=True) if progress and T > 1.0 else None
    task = prog.add_task(f"simulating {sc.name}", total=steps) if prog else None
    next_update = 0
    interrupted = False
    k = 0
    try:
        if prog:
            prog.start()
        for ev, flag in zip(at, what, strict=True):
            # commands whose latency elapses before this event take effect at their own step
            while pending and pending[0][0] <= ev:
                due, cmd = pending.popleft()
                if due > k:
                    mujoco.mj_step(m, d, nstep=due - k)
                    k = due
                nu = cmd
                apply(nu, k * dt)
            if ev > k:
                mujoco.mj_step(m, d, nstep=ev - k)
                k = ev
            t = k * dt
            if flag & _EDGE and has_faults:
                apply(nu, t)
            if external and flag & (_MOCAP | _EDGE):
                gust = _external_forces(d, ix, sc, t, gust, gust_noise, block, flag & _MOCAP)
            if gate and flag & _MOCAP:
                need = floor_contact_possible(
                    geom_xpos, contact_ids, contact_rb, qvel, block, contact_arm, 0.1
                )
                if obst is not None and not need:
                    need = obst.near(geom_xpos, float(np.abs(qvel).max()) * 2.0, block)
                if need != contacts_on:
                    m.opt.disableflags ^= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
                    contacts_on = need
            if flag & _MOCAP:
                # in place: the arrays handed to the controller are not kept by it
                if flying:
                    mocap_update(robots_q, mocap_noise.next(), est_pos, est_vel, est_yaw, a, c_v)
                else:
                    truth = d.mocap_pos[ix.robot_mocap]
                    mocap_update(
                        truth, mocap_noise.next()[:, :3], est_pos, est_vel, est_yaw, a, c_v
                    )
                if use_aware:
                    mocap_update(payload_q, payload_noise.next(), pay_last, pay_vel, no_yaw, a, c_v)
            if flag & _CMD and flying and k > 0:
                if s.schedule.motors_off(t):
                    nu = np.zeros((n, 4))
                    pending.clear()
                    d.ctrl[:] = 0.0
                else:
                    cmd, ctrl_state = _team_command(
                        s,
                        gains,
                        ctrl_state,
                        t,
                        k_cmd * dt,
                        est_pos,
                        est_vel,
                        est_yaw,
                        pay_last[0] if use_aware else None,
                        pay_vel[0],
                    )
                    if k_lat == 0:
                        nu = cmd
                        apply(nu, t)
                    else:
                        pending.append((k + k_lat, cmd))
            if flag & _LOG:
                recorder.record(t, d)
                if obst is not None and contacts_on and obst.touching(d):
                    obstacle_contacts += 1
            if prog and k >= next_update:
                prog.update(task, completed=k)
                next_update = k + 500
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if prog:
            prog.stop()
        stats = recorder.stats()
        series = recorder.error_series()
        poses = recorder.pose_series()
        if log is not None:
            log.close()
    wall = time.perf_counter() - t_wall
    sim_t = k * dt
    summary = {
        "scenario": sc.name,
        "interrupted": interrupted,
        "sim_time_s": sim_t,
        "wall_time_s": wall,
        "real_time_factor": sim_t / max(wall, 1e-12),
        **stats,
        "recoveries": _recoveries(sc, series),
        "statics_tensions_n": s.tensions.tolist(),
    }
    if obst is not None:
        summary["obstacle_contact_samples"] = obstacle_contacts
    if out is not None and (sc.trajectory is not None or s.boxes is not None):
        summary.update(flight_report(s, out / "log.parquet"))
    if ix.fixed and not interrupted:
        # robots held: the payload swings freely; its measured frequencies against the analysis
        report = free_oscillation_report(
            s.team, s.targets, poses[:, 0], poses[:, 1:4], poses[:, 4:8]
        )
        if report is not None:
            summary["natural_frequencies_hz"] = report
    if out is not None:
        atomic_write(out / "summary.json", lambda f: f.write(json.dumps(summary, indent=2)), "w")
    if interrupted:
        raise KeyboardInterrupt
    return RunResult(summary, None if out is None else out / "log.parquet")


def _load_kernels(vehicle: QuadrotorParams) -> None:
    z = np.zeros((2, 3))
    mocap_update(z, z, z.copy(), z.copy(), np.zeros(0), 0.5, 1.0)
    floor_contact_possible(z, np.zeros(1, dtype=np.int64), np.ones(1), np.zeros(3), 0.01, 1.0, 0.1)
    repulsion(z, np.ones(2), velocities=z)
    position_control(vehicle, PIDGains(), ControllerState(), z, z, np.zeros(2), z, z, 0.05, 9.81)


def _robot_qpos_view(d: mujoco.MjData, ix: ModelIndex) -> np.ndarray:
    """(n, 6) x y z yaw pitch roll of every robot: a view into ``d.qpos`` (the robots' joints are
    laid out one after another, as ``build_mjcf`` writes them)."""
    q0 = int(ix.robot_qpos[0, 0])
    n = len(ix.robot_qpos)
    if np.array_equal(ix.robot_qpos, q0 + np.arange(6 * n).reshape(n, 6)):
        return d.qpos[q0 : q0 + 6 * n].reshape(n, 6)
    raise AerotowError(
        "robot joints are not contiguous in qpos; the model was not built by build_mjcf"
    )


def _external_forces(
    d, ix, sc: Scenario, t: float, gust: np.ndarray, noise: _Normals, block: float, advance: bool
) -> np.ndarray:
    """Pushes on the payload and wind (constant + Ornstein-Uhlenbeck gust, advanced by one
    motion-capture period when ``advance``) on the robots, held until the next call. Returns the
    gust state (n, 3), N."""
    d.xfrc_applied[:] = 0.0
    for dist in sc.disturbances:
        if dist.time <= t < dist.time + dist.duration:
            d.xfrc_applied[ix.payload_body, :3] += dist.force
    if not ix.fixed and (any(sc.wind.force) or sc.wind.gust_std > 0):
        if advance:
            a = np.exp(-block / sc.wind.gust_tau)
            gust = a * gust + sc.wind.gust_std * np.sqrt(1 - a * a) * noise.next()
        d.xfrc_applied[ix.robot_body, :3] += np.asarray(sc.wind.force) + gust
    return gust


def _team_command(
    s: Setup,
    gains: PIDGains,
    state: ControllerState,
    t: float,
    dt: float,
    est_pos: np.ndarray,
    est_vel: np.ndarray,
    est_yaw: np.ndarray,
    payload_pos: np.ndarray | None,
    payload_vel: np.ndarray,
) -> tuple[np.ndarray, ControllerState]:
    """One 20 Hz update of every robot: schedule reference (+ payload-aware shift when
    ``payload_pos`` is given), collision avoidance, PID with feedforward. Returns (nu, state)."""
    sc = s.scenario
    ref, ref_v, ref_a, ff = s.schedule.reference(t)
    if payload_pos is not None:
        # payload-aware outer loop: shift every setpoint horizontally against the payload's offset
        # and with its swing (its motion relative to the commanded motion)
        aware = sc.control.payload_aware
        cmd_pos = s.schedule.commanded(np.array([t - 0.01, t, t + 0.01]))[0]
        want, want_vel = cmd_pos[1], (cmd_pos[2] - cmd_pos[0]) / 0.02
        shift = -aware.kp * (payload_pos - want) + aware.kd * (payload_vel - want_vel)
        shift[2] = 0.0
        norm = np.linalg.norm(shift)
        if norm > aware.limit_m:
            shift *= aware.limit_m / norm
        ref = ref + shift
    extra = None
    if sc.avoidance.enabled:
        extra = repulsion(
            est_pos, s.team.radii, sc.avoidance.influence_m, sc.avoidance.gain, est_vel
        )
    cmd, state, _ = position_control(
        s.vehicle,
        gains,
        state,
        est_pos,
        est_vel,
        est_yaw,
        ref,
        ff,
        dt,
        s.team.gravity,
        extra,
        ref_v,
        ref_a,
        integrate=not ref_v.any(),
    )
    return cmd, state


def recovery(t: np.ndarray, err: np.ndarray, t_event: float, window: float = 8.0) -> dict:
    """How the payload comes back after an event ending at ``t_event`` (s).

    err: payload position error from the commanded pose (m) at times t. Reports the peak error in
    the 3 s after the event, the time constant of the decay of its envelope (a least-squares fit of
    log(envelope - baseline), the envelope being the running maximum over the next second, fitted
    from the peak until it falls below 10% of the excursion), and when the error last left 5 cm
    and 1 cm (or twice the pre-event error, if larger).
    """
    base_sel = (t >= t_event - 2.0) & (t < t_event)
    baseline = float(np.median(err[base_sel])) if base_sel.any() else 0.0
    after = t >= t_event
    if not after.any():
        return {"t": t_event}
    ta, ea = t[after], err[after]
    early = ta <= t_event + 3.0
    k = int(np.argmax(np.where(early, ea, -np.inf)))
    peak, t_peak = float(ea[k]), float(ta[k])
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.01
    span = max(1, round(1.0 / dt))
    tail = ea[k:]
    env = np.array([tail[j : j + span].max() for j in range(len(tail))]) - baseline
    tt = ta[k:] - t_peak
    fit = (tt <= window) & (env > 0.1 * (peak - baseline)) & (env > 0)
    tau = None
    if fit.sum() > 10:
        slope = np.polyfit(tt[fit], np.log(env[fit]), 1)[0]
        tau = float(-1.0 / slope) if slope < 0 else None
    out_5cm = np.flatnonzero(ea > 0.05)
    settle = float(ta[out_5cm[-1]] - t_event) if out_5cm.size else 0.0
    out_1cm = np.flatnonzero(ea > max(0.01, 2 * baseline))
    settle_1cm = float(ta[out_1cm[-1]] - t_event) if out_1cm.size else 0.0
    return {
        "t": t_event,
        "baseline_error_m": baseline,
        "peak_error_m": peak,
        "peak_time_s": t_peak - t_event,
        "time_constant_s": tau,
        "within_5cm_after_s": settle,
        "within_1cm_after_s": settle_1cm,
        "returned_within_5cm": bool(out_5cm.size == 0 or out_5cm[-1] < len(ea) - 1),
    }


def _recoveries(sc: Scenario, series: np.ndarray) -> list[dict]:
    if len(series) == 0:
        return []
    t, err = series[:, 0], series[:, 1]
    events = [(f"robot {f.robot} thrust x{f.thrust_scale:g}", f.end) for f in sc.faults]
    events += [(f"push {d.force} N on the payload", d.time + d.duration) for d in sc.disturbances]
    return [{"event": name, **recovery(t, err, te)} for name, te in events if te < t[-1]]


def _apply_faults(nu: np.ndarray, faults, t: float) -> np.ndarray:
    out = nu.copy()
    for f in faults:
        if f.start <= t < f.end and f.robot < len(out):
            out[f.robot, 3] *= f.thrust_scale
    return out
