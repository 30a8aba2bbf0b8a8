"""From a scenario to the plain values a run needs: the team (and the one the controller believes
in), vehicle, MuJoCo model, start state, schedule, gains, rates in steps, noise, disturbances.

This is the one place where a ``Scenario`` is read; the event loop (``loop.event_loop``) receives
a ``Setup``. The schedule's take-off, moves, holds and landing come from
``aerotow.sim.phases`` (the scenario names a schedule; phases.py builds it).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from aerotow.control.position import ControllerState, PIDGains, Reference, position_control
from aerotow.errors import AerotowError
from aerotow.model import Pose, Team
from aerotow.sim.disturbances import Disturbances
from aerotow.sim.index import ModelIndex, set_robot_state
from aerotow.sim.mjcf import PhysicsConfig, build_model
from aerotow.sim.scenario import (
    Avoidance,
    Noise,
    PayloadAware,
    RateSteps,
    Scenario,
    scenario_team,
    scenario_vehicle,
)
from aerotow.sim.schedule import Schedule
from aerotow.vehicle.params import QuadrotorParams


@dataclass(frozen=True)
class Setup:
    """Everything fixed for a run: team, vehicle, target configuration, feedforward, model, and
    the scenario's settings as plain values."""

    name: str
    team: Team
    believed: Team
    vehicle: QuadrotorParams
    pose: Pose  # where the payload starts
    targets: np.ndarray  # (n, 3) robot positions, m
    tensions: np.ndarray  # (n,) statics tensions at the target, N
    feedforward: np.ndarray  # (n, 3) N, from the believed team
    model: mujoco.MjModel = field(repr=False)
    index: ModelIndex = field(repr=False)
    initial_robots: np.ndarray = field(default=None, repr=False)  # (n, 3) m where the robots start
    # (n, 3) m s: the position integrators at the start (the hold's values: they carry the
    # difference between the cables' pull at the elastic rest and the feedforward)
    initial_integral: np.ndarray = field(default=None, repr=False)
    schedule: Schedule = field(default=None, repr=False)
    gains: PIDGains = field(default_factory=PIDGains)
    steps: RateSteps = field(default_factory=lambda: RateSteps(10, 50, 10, 0))
    noise: Noise = field(default_factory=Noise)
    velocity_tau_s: float = 0.08
    avoidance: Avoidance = field(default_factory=Avoidance)
    payload_aware: PayloadAware = field(default_factory=PayloadAware)
    disturbances: Disturbances = field(default_factory=Disturbances)
    from_ground: bool = False
    skip_far_contacts: bool = True
    boxes: object = field(default=None, repr=False)  # obstacles and walls (sim/obstacles.py)
    away_m: float = 2.0  # the run stops once the payload is this far from its commanded position
    room: tuple | None = None  # ((3,), (3,)) m: the room's min and max corners, or None


def pid_gains(sc: Scenario) -> PIDGains:
    """The scenario's position-controller gains."""
    c = sc.control
    return PIDGains(tuple(c.kp), tuple(c.kd), tuple(c.ki), c.yaw, c.i_limit, c.max_acc, c.i_rate)


def setup(sc: Scenario, team: Team | None = None, vehicle: QuadrotorParams | None = None) -> Setup:
    """The run's fixed values from ``sc`` (``team``, ``vehicle``: already resolved from it)."""
    from aerotow.sim.phases import (
        build_schedule,
        configuration,
        feedforward,
        schedule_start,
        trajectory_lead,
    )

    team = scenario_team(sc) if team is None else team
    vehicle = scenario_vehicle(sc) if vehicle is None else vehicle
    pose, targets = configuration(team, sc.configuration, "configuration")
    # the real team must hold the payload there (statics tensions, also for the summary); the
    # feedforward comes from what the controller believes about the payload and cables
    true_ff = _held(feedforward, team, pose, targets, "configuration")
    for j, step in enumerate(sc.plan):
        p_j, q_j = configuration(team, step, f"plan.{j}")
        _held(feedforward, team, p_j, q_j, f"plan.{j}")
    lam = np.linalg.norm(true_ff, axis=1)
    pose, targets, believed, ff, start, initial_robots, rest = schedule_start(sc, team)
    integral = np.zeros((team.n, 3))
    if rest is not None and not sc.robots_fixed:
        integral = hold_integral(rest.cable_forces - ff, vehicle.mass, pid_gains(sc))
    boxes = obstacle_boxes(sc)
    model, index = build_model(
        team,
        vehicle,
        targets,
        start,
        PhysicsConfig(
            sc.physics.timestep,
            sc.physics.integrator,
            drag=sc.physics.drag,
            contact=sc.physics.contact,
        ),
        sc.robots_fixed,
        boxes,
    )
    lead = trajectory_lead(sc, vehicle)
    schedule = build_schedule(sc, team, believed, pose, targets, ff, initial_robots, start, lead)
    return Setup(
        sc.name,
        team,
        believed,
        vehicle,
        start,
        targets,
        lam,
        ff,
        model,
        index,
        initial_robots,
        integral,
        schedule,
        gains=pid_gains(sc),
        steps=sc.rates.steps(sc.physics.timestep),
        noise=sc.noise,
        velocity_tau_s=sc.estimation.velocity_tau_s,
        avoidance=sc.avoidance,
        payload_aware=sc.control.payload_aware,
        disturbances=Disturbances.from_scenario(sc),
        from_ground=sc.start == "ground",
        skip_far_contacts=sc.physics.skip_far_contacts,
        boxes=boxes,
        away_m=sc.away_m,
        room=None if sc.room is None else (np.array(sc.room.min), np.array(sc.room.max)),
    )


def _held(feedforward, team: Team, pose: Pose, robots: np.ndarray, name: str) -> np.ndarray:
    """``feedforward(team, pose, robots, name)`` once every cable reaches its attachment point
    (to 0.1% of its length: robot positions typed to four decimals pass); else the error names
    each cable that does not: too long (the robot is nearer than the cable's length, so it would
    hang slack) or too short (farther: the pose cannot be reached), and by how much."""
    att = pose.to_world(team.payload.attachments, team.payload.com)
    dist = np.linalg.norm(robots - att, axis=1)
    gap = dist - team.cable_lengths
    bad = np.flatnonzero(np.abs(gap) > 1e-3 * team.cable_lengths)
    if bad.size:
        said = "; ".join(
            f"cable {i} is {abs(gap[i]):.4g} m too {'long' if gap[i] < 0 else 'short'} (robot "
            f"{i} is {dist[i]:.4g} m from attachment point {i}, the cable {team.cable_lengths[i]:.4g} m)"
            for i in bad
        )
        raise AerotowError(f"{name}: the robots do not hold the payload at the pose: {said}")
    return feedforward(team, pose, robots, name)


def obstacle_boxes(sc: Scenario):
    """The scenario's obstacles and room walls as boxes (``aerotow.sim.obstacles.Boxes``), or None
    when it has neither."""
    if not sc.obstacles and sc.room is None:
        return None
    from aerotow.sim.obstacles import scenario_boxes

    return scenario_boxes(sc.obstacles, sc.room)


def hover_inputs(
    s: Setup, gains: PIDGains | None = None, compiled: bool = True
) -> tuple[np.ndarray, ControllerState]:
    """Inputs nu (n, 4) and controller state for robots at rest at their targets: gravity and the
    cable feedforward alone (what a run starting in equilibrium applies before its first command;
    ``compiled``: numba's law, else its pure-Python twin, the same numbers)."""
    n = s.team.n
    nu, state, _ = position_control(
        s.vehicle,
        s.gains if gains is None else gains,
        ControllerState(np.zeros((n, 3)) if s.initial_integral is None else s.initial_integral),
        s.targets,
        np.zeros((n, 3)),
        np.zeros(n),
        Reference(s.targets, feedforward=s.feedforward),
        dt=0.0,
        gravity=s.team.gravity,
        compiled=compiled,
    )
    return nu, state


def hold_integral(extra_force: np.ndarray, mass: float, gains: PIDGains) -> np.ndarray:
    """(n, 3) m s: the integrators that add ``extra_force`` (n, 3) N to robots of ``mass`` kg at
    zero error (F = m ki s per axis; an axis without integral gain gets none), within the
    integrators' bound."""
    ki = np.asarray(gains.ki, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(ki > 0, extra_force / (mass * np.where(ki > 0, ki, 1.0)), 0.0)
    return np.clip(s, -gains.i_limit, gains.i_limit)


def start_state(
    s: Setup, d: mujoco.MjData, compiled: bool = True
) -> tuple[np.ndarray, ControllerState]:
    """Put ``d`` in the run's initial state and return the inputs nu (n, 4) applied before the
    first command and the controller's state.

    In the air, the robots start at their targets, at rest, tilted as the hold tilts them
    (roll = alpha_max nu1, pitch = beta_max nu2: the attitude loop's equilibrium), with the
    hold's inputs applied and motors with lag already spun up to them; the payload (placed by
    the model at ``s.pose``) rests on stretched cables. Landed, or with the robots held, nothing
    is applied. ``compiled``: the controller's law compiled (numba) or its twin."""
    m, ix, n = s.model, s.index, s.team.n
    set_robot_state(d, ix, s.initial_robots)
    nu, state = np.zeros((n, 4)), ControllerState(np.zeros((n, 3)))
    if not ix.fixed and not s.from_ground:
        nu, state = hover_inputs(s, compiled=compiled)
        v = s.vehicle
        d.qpos[ix.robot_qpos[:, 4]] = v.beta_max * nu[:, 1]  # pitch
        d.qpos[ix.robot_qpos[:, 5]] = v.alpha_max * nu[:, 0]  # roll
        d.ctrl[:] = nu.ravel()
        lagged = np.flatnonzero(m.actuator_actadr >= 0)
        d.act[m.actuator_actadr[lagged]] = d.ctrl[lagged]
    mujoco.mj_forward(m, d)
    return nu, state
