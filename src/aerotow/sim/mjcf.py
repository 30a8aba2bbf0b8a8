"""MJCF for a team: payload free body, quadrotors, cables as limited spatial tendons, ground.

Each quadrotor is a body with slide joints x, y, z and hinge joints yaw (z), pitch (y), roll (x)
in that order, so its orientation is exactly R = Rz(yaw) Ry(pitch) Rx(roll) and the hinge angles
are the paper's gamma, beta, alpha. The paper's attitude model (Sect. IV-A) is then four MuJoCo
actuators whose controls are the inputs nu themselves:

    roll:   tau_x = K_p,x alpha_max nu1 - K_p,x alpha - K_v,x d(alpha)/dt   (general, affine bias)
    pitch:  tau_y = K_p,y beta_max nu2  - K_p,y beta  - K_v,y d(beta)/dt
    yaw:    tau_z = -K_p,z gamma_inc nu3 - K_v,z d(gamma)/dt
    thrust: f_z = f_max nu4 along the body z axis (a site actuator)

so the attitude loop runs inside the physics step at its rate. Torques act about the hinge axes,
which for roll and pitch are the body axes up to the small-angle difference between Euler rates
and body rates, the same approximation the paper's model makes.

Cables: ``limited`` spatial tendons from a site at the robot's centre of mass to the attachment
site, range [0, l_i], no tendon damping (it would act while slack), with a stiff constraint
(solref 0.005 s). The slack-to-taut snap is an impulse whose peak depends on that softness. Each
cable has a ``tendonlimitfrc`` sensor: its tension is one read of ``sensordata``.

Contact: only with the ground (the payload's contact spheres and the robots' frames), as explicit
contact pairs, so MuJoCo runs no broad phase; robots do not collide with each other or with the
payload (collision avoidance keeps them apart; runs report the minimum separation). Constraint
island discovery is disabled: a team is one island. Both are about 10% of a step and change
nothing in the dynamics.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from aerotow.model.pose import Pose, quaternion_from_rotation
from aerotow.model.team import Team
from aerotow.vehicle.params import QuadrotorParams


@dataclass(frozen=True)
class PhysicsConfig:
    """timestep: s. integrator: MuJoCo name. cable_solref, cable_solimp: tendon-limit softness."""

    timestep: float = 1e-3
    integrator: str = "implicitfast"
    cable_solref: tuple[float, float] = (0.005, 1.0)
    cable_solimp: tuple[float, float, float] = (0.95, 0.99, 0.001)
    ground: bool = True


def _f(v) -> str:
    return " ".join(f"{x:.12g}" for x in np.atleast_1d(v))


def build_mjcf(
    team: Team,
    vehicle: QuadrotorParams,
    robots: np.ndarray,
    pose: Pose,
    physics: PhysicsConfig = PhysicsConfig(),
    robots_fixed: bool = False,
    boxes=None,
) -> str:
    """MJCF text. robots: (n, 3) initial robot positions, m; pose: initial payload pose; boxes:
    obstacles and walls (``aerotow.sim.obstacles.Boxes``) or None."""
    from aerotow.sim.obstacles import Boxes, obstacle_mjcf

    ob = obstacle_mjcf(team, boxes or Boxes(np.zeros((0, 3)), np.zeros((0, 3)), ()), robots_fixed)
    p = team.payload
    a = p.attachments - p.com
    quat = quaternion_from_rotation(pose.rotation)
    # A flat plate sits exactly on MuJoCo's triangle inequality (I_zz = I_xx + I_yy) and rounding
    # can break it; 1e-6 of the trace added to each moment restores it at no physical cost.
    inertia = p.inertia + 1e-6 * np.trace(p.inertia) * np.eye(3)
    # A handful of constraints: a dense Jacobian and the PGS solver are exact enough (the static
    # tensions still match the statics to 1e-4) and about 1.6 times as fast as the defaults.
    out = [
        f'<mujoco model="aerotow-{p.name}">',
        f'  <option timestep="{physics.timestep}" integrator="{physics.integrator}" '
        f'gravity="0 0 {-team.gravity}" jacobian="dense" solver="PGS" iterations="50">',
        '    <flag island="disable"/>',
        "  </option>",
        *(["  <asset>", *ob.asset, "  </asset>"] if ob.asset else []),
        "  <worldbody>",
        *ob.world,
    ]
    if physics.ground:
        out.append(
            '    <geom name="ground" type="plane" size="50 50 0.1" contype="0" conaffinity="0"/>'
        )
    out.append(f'    <body name="payload" pos="{_f(pose.position)}" quat="{_f(quat)}">')
    out.append('      <freejoint name="payload"/>')
    full = [
        inertia[0, 0],
        inertia[1, 1],
        inertia[2, 2],
        inertia[0, 1],
        inertia[0, 2],
        inertia[1, 2],
    ]
    out.append(f'      <inertial pos="0 0 0" mass="{p.mass:.12g}" fullinertia="{_f(full)}"/>')
    for i in range(team.n):
        out.append(f'      <site name="att{i}" pos="{_f(a[i])}" size="0.01"/>')
        out.append(
            f'      <geom name="payload_foot{i}" type="sphere" size="0.015" pos="{_f(a[i])}" mass="0" '
            'contype="0" conaffinity="0"/>'
        )
    out += ob.payload
    out.append("    </body>")
    for i in range(team.n):
        if robots_fixed:
            out.append(f'    <body name="robot{i}" mocap="true" pos="{_f(robots[i])}">')
        else:
            out.append(f'    <body name="robot{i}" pos="0 0 0">')
            # slide joints measured from the world origin: qpos holds the robot's position
            for ax, name in (("1 0 0", "x"), ("0 1 0", "y"), ("0 0 1", "z")):
                out.append(f'      <joint name="r{i}_{name}" type="slide" axis="{ax}"/>')
            out.append(
                f'      <joint name="r{i}_yaw" type="hinge" axis="0 0 1" damping="{vehicle.kv_att[2]:.12g}"/>'
            )
            out.append(f'      <joint name="r{i}_pitch" type="hinge" axis="0 1 0"/>')
            out.append(f'      <joint name="r{i}_roll" type="hinge" axis="1 0 0"/>')
            out.append(
                f'      <inertial pos="0 0 0" mass="{vehicle.mass:.12g}" diaginertia="{_f(vehicle.inertia)}"/>'
            )
            out.append(
                f'      <geom name="robot{i}_frame" type="box" size="0.17 0.17 0.03" mass="0" '
                'contype="0" conaffinity="0"/>'
            )
            out.append(f'      <site name="thrust{i}" pos="0 0 0" size="0.01"/>')
        out += ob.robot[i]
        out.append(f'      <site name="cab{i}" pos="0 0 0" size="0.01"/>')
        out.append("    </body>")
    out.append("  </worldbody>")
    if physics.ground:
        out.append("  <contact>")
        for i in range(team.n):
            out.append(f'    <pair geom1="ground" geom2="payload_foot{i}"/>')
            if not robots_fixed:
                out.append(f'    <pair geom1="ground" geom2="robot{i}_frame"/>')
        out.append("  </contact>")
    if ob.contact:
        out += ["  <contact>", *ob.contact, "  </contact>"]
    out.append("  <tendon>")
    sr, si = _f(physics.cable_solref), _f(physics.cable_solimp)
    for i in range(team.n):
        out.append(
            f'    <spatial name="cable{i}" limited="true" range="0 {team.cable_lengths[i]:.12g}" '
            f'solreflimit="{sr}" solimplimit="{si}" width="0.003">'
        )
        out.append(f'      <site site="cab{i}"/><site site="att{i}"/>')
        out.append("    </spatial>")
    out.append("  </tendon>")
    out.append("  <sensor>")
    for i in range(team.n):
        out.append(f'    <tendonlimitfrc name="tension{i}" tendon="cable{i}"/>')
    out.append("  </sensor>")
    if not robots_fixed:
        v = vehicle
        out.append("  <actuator>")
        for i in range(team.n):
            out.append(
                f'    <general name="r{i}_nu1" joint="r{i}_roll" ctrllimited="true" ctrlrange="-1 1" '
                f'gainprm="{v.kp_att[0] * v.alpha_max:.12g}" biastype="affine" '
                f'biasprm="0 {-v.kp_att[0]:.12g} {-v.kv_att[0]:.12g}"/>'
            )
            out.append(
                f'    <general name="r{i}_nu2" joint="r{i}_pitch" ctrllimited="true" ctrlrange="-1 1" '
                f'gainprm="{v.kp_att[1] * v.beta_max:.12g}" biastype="affine" '
                f'biasprm="0 {-v.kp_att[1]:.12g} {-v.kv_att[1]:.12g}"/>'
            )
            out.append(
                f'    <general name="r{i}_nu3" joint="r{i}_yaw" ctrllimited="true" ctrlrange="-1 1" '
                f'gainprm="{-v.kp_att[2] * v.gamma_inc:.12g}"/>'
            )
            # thrust; with motor_tau > 0 MuJoCo's filter dynamics lag it behind nu4 (first order)
            lag = f'dyntype="filter" dynprm="{v.motor_tau:.12g}" ' if v.motor_tau > 0 else ""
            out.append(
                f'    <general name="r{i}_nu4" site="thrust{i}" ctrllimited="true" ctrlrange="0 1" '
                f'{lag}gear="0 0 {v.f_max:.12g} 0 0 0"/>'
            )
        out.append("  </actuator>")
    out.append("</mujoco>")
    return "\n".join(out)


@dataclass(frozen=True)
class ModelIndex:
    """Addresses into MjModel/MjData for the team."""

    payload_qpos: int
    payload_qvel: int
    payload_body: int
    robot_qpos: np.ndarray  # (n, 6) x y z yaw pitch roll, or empty for fixed robots
    robot_qvel: np.ndarray
    robot_body: np.ndarray
    robot_mocap: np.ndarray
    tendon: np.ndarray
    fixed: bool
    tension_sensor: np.ndarray  # (n,) addresses in sensordata of the cable tensions


def build_model(
    team: Team,
    vehicle: QuadrotorParams,
    robots: np.ndarray,
    pose: Pose,
    physics: PhysicsConfig = PhysicsConfig(),
    robots_fixed: bool = False,
    boxes=None,
) -> tuple[mujoco.MjModel, ModelIndex]:
    """Compile the MJCF and return the model with its address table."""
    model = mujoco.MjModel.from_xml_string(
        build_mjcf(team, vehicle, robots, pose, physics, robots_fixed, boxes)
    )
    jp = model.joint("payload")
    n = team.n
    if robots_fixed:
        rq = rv = np.zeros((0, 6), dtype=int)
        mocap = np.array([model.body(f"robot{i}").mocapid[0] for i in range(n)])
    else:
        names = ("x", "y", "z", "yaw", "pitch", "roll")
        rq = np.array([[model.joint(f"r{i}_{k}").qposadr[0] for k in names] for i in range(n)])
        rv = np.array([[model.joint(f"r{i}_{k}").dofadr[0] for k in names] for i in range(n)])
        mocap = np.zeros(0, dtype=int)
    return model, ModelIndex(
        int(jp.qposadr[0]),
        int(jp.dofadr[0]),
        int(model.body("payload").id),
        rq,
        rv,
        np.array([model.body(f"robot{i}").id for i in range(n)]),
        mocap,
        np.array([model.tendon(f"cable{i}").id for i in range(n)]),
        robots_fixed,
        np.array([model.sensor(f"tension{i}").adr[0] for i in range(n)]),
    )


def cable_tensions(data: mujoco.MjData, index: ModelIndex) -> np.ndarray:
    """(n,) cable tensions, N, from the tension sensors (zero while slack)."""
    return data.sensordata[index.tension_sensor]


def cable_tensions_from_constraints(
    model: mujoco.MjModel, data: mujoco.MjData, index: ModelIndex
) -> np.ndarray:
    """(n,) cable tensions, N: the sums of the tendon-limit rows of ``efc_force`` (the route the
    sensors take inside MuJoCo, kept as an independent check)."""
    nefc = data.nefc
    rows = data.efc_type[:nefc] == mujoco.mjtConstraint.mjCNSTR_LIMIT_TENDON
    per_tendon = np.bincount(
        data.efc_id[:nefc][rows], weights=data.efc_force[:nefc][rows], minlength=model.ntendon
    )
    return per_tendon[index.tendon]


def set_robot_state(data: mujoco.MjData, index: ModelIndex, robots: np.ndarray) -> None:
    """Place robots (n, 3) level, at rest."""
    if index.fixed:
        data.mocap_pos[index.robot_mocap] = robots
        return
    for i in range(len(robots)):
        data.qpos[index.robot_qpos[i, :3]] = robots[i]
        data.qpos[index.robot_qpos[i, 3:]] = 0.0
        data.qvel[index.robot_qvel[i]] = 0.0
