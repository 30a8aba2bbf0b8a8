"""From a scenario to the plain values a run needs: the team (and the one the controller believes
in), vehicle, MuJoCo model, start state, schedule, gains, rates in steps, noise, disturbances.

This is the one place where a ``Scenario`` is read; the event loop (``runner.event_loop``) receives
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
from aerotow.model.payload import Payload
from aerotow.model.pose import rotation_from_euler
from aerotow.sim.disturbances import Disturbances
from aerotow.sim.mjcf import ModelIndex, PhysicsConfig, build_model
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


def pid_gains(sc: Scenario) -> PIDGains:
    """The scenario's position-controller gains."""
    c = sc.control
    return PIDGains(tuple(c.kp), tuple(c.kd), tuple(c.ki), c.yaw)


def setup(sc: Scenario, team: Team | None = None, vehicle: QuadrotorParams | None = None) -> Setup:
    """The run's fixed values from ``sc`` (``team``, ``vehicle``: already resolved from it)."""
    from aerotow.sim.phases import (
        build_schedule,
        configuration,
        feedforward,
        ground_pose,
        project_onto_cables,
    )

    team = scenario_team(sc) if team is None else team
    vehicle = scenario_vehicle(sc) if vehicle is None else vehicle
    pose, targets = configuration(team, sc.configuration, "configuration")
    believed = believed_team(team, sc.mismatch)
    # the real team must hold the payload there (statics tensions, also for the summary); the
    # feedforward comes from what the controller believes about the payload and cables
    true_ff = feedforward(team, pose, targets, "configuration")
    lam = np.linalg.norm(true_ff, axis=1)
    ff = feedforward(believed, pose, targets, "configuration")
    offset = np.array(sc.payload_offset)
    start = Pose(
        pose.position + offset[:3],
        rotation_from_euler(*offset[3:]) @ pose.rotation,
    )
    initial_robots = targets
    if sc.start == "ground":
        # payload resting level on the ground under its design position (its contact spheres of
        # 15 mm radius touch the floor), robots landed under their targets, cables slack
        start = ground_pose(team, pose)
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
    schedule = build_schedule(sc, team, believed, pose, targets, ff, initial_robots, start)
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
    )


def obstacle_boxes(sc: Scenario):
    """The scenario's obstacles and room walls as boxes (``aerotow.sim.obstacles.Boxes``), or None
    when it has neither."""
    if not sc.obstacles and sc.room is None:
        return None
    from aerotow.sim.obstacles import scenario_boxes

    return scenario_boxes(sc.obstacles, sc.room)


def hover_inputs(s: Setup, gains: PIDGains | None = None) -> tuple[np.ndarray, ControllerState]:
    """Inputs nu (n, 4) and controller state for robots at rest at their targets: gravity and the
    cable feedforward alone (what a run starting in equilibrium applies before its first command)."""
    n = s.team.n
    nu, state, _ = position_control(
        s.vehicle,
        s.gains if gains is None else gains,
        ControllerState(np.zeros((n, 3))),
        s.targets,
        np.zeros((n, 3)),
        np.zeros(n),
        Reference(s.targets, feedforward=s.feedforward),
        dt=0.0,
        gravity=s.team.gravity,
    )
    return nu, state
