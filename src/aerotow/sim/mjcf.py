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
site, range [0, l_i], no tendon damping (it would act while slack). The limit is a spring-damper
of the team's physical axial stiffness EA / l_i (N/m) and damping ratio: MuJoCo's direct form
solref = (-stiffness, -damping) with MuJoCo's smallest constant impedance (solimp 0.0001 0.0001).
A soft constraint accelerates as (1 - d) a0 + d a_ref, so with d -> 0 the unconstrained
acceleration a0 passes whole and the limit's force is -(stiffness r + damping r') / w0, with w0
MuJoCo's tendon_invweight0 (with d near 1 the static stretch would be 1 - d times too small and
the cable would chatter slack at the smallest jolt). ``build_model`` therefore sets
stiffness = K w0 and damping = 2 zeta sqrt(K m_eff) w0, where m_eff is the effective mass of the
cable's two ends along it (robot and payload, with the payload's rotation) at the design
configuration: a spring of K = EA / l with damping ratio zeta. Tests measure the static stretch
T l / EA and the axial vibration's frequency and decay. Each cable has a
``tendonlimitfrc`` sensor: its tension is one read of ``sensordata``.

Contact, as explicit contact pairs (no broad phase): robot frames and payload feet with the ground,
robots with each other (rotor disks: cylinders of the vehicle radius, 3 cm thick) and robots with
the payload (a frame's rods: capsules of 2 cm diameter along the outline's edges; a plate: a 1 cm
slab over the outline). Friction and restitution per kind of pair are in ``CONTACTS``: MuJoCo's
soft contact is a spring-damper (solref timeconst, dampratio) whose damping ratio zeta gives the
coefficient of restitution e = exp(-pi zeta / sqrt(1 - zeta^2)); a test drops bodies and measures
e and the sliding friction. Constraint island discovery is disabled: a team is one island.

Drag (``aerotow.model.drag``): linear parts as joint damping (robot slide and hinge joints, the
payload's free joint per dof), integrated implicitly; quadratic parts by ``apply_quadratic_drag``
through ``xfrc_applied``.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from aerotow.model.payload import hull_indices
from aerotow.model.pose import Pose, quaternion_from_rotation
from aerotow.model.team import Team
from aerotow.sim.index import (
    ModelIndex,
    apply_quadratic_drag,
    cable_tensions,
    cable_tensions_from_constraints,
    contact_kinds,
    quadratic_drag_wrench,
    set_robot_state,
)
from aerotow.vehicle.params import QuadrotorParams

# the index and its readers live in aerotow.sim.index; their names stay importable from here
__all__ = [
    "CONTACTS",
    "ModelIndex",
    "PhysicsConfig",
    "apply_quadratic_drag",
    "build_mjcf",
    "build_model",
    "cable_effective_masses",
    "cable_solref",
    "cable_tensions",
    "cable_tensions_from_constraints",
    "contact_kinds",
    "quadratic_drag_wrench",
    "set_robot_state",
]


@dataclass(frozen=True)
class PhysicsConfig:
    """timestep: s. integrator: MuJoCo name. cable_solref, cable_solimp: tendon-limit softness
    (None: from the team's cable stiffness and damping ratio). drag: the team's and the vehicle's
    drag (off: none). contact: robot-robot and robot-payload contact (the ground always)."""

    timestep: float = 1e-3
    integrator: str = "implicitfast"
    cable_solref: tuple[float, float] | None = None
    cable_solimp: tuple[float, float, float] = (0.0001, 0.0001, 0.001)
    ground: bool = True
    drag: bool = True
    contact: bool = True


@dataclass(frozen=True)
class ContactKind:
    """friction: sliding coefficient; restitution: coefficient of restitution e (normal impact);
    timeconst: s, of MuJoCo's contact spring (>= 2 timesteps)."""

    friction: float
    restitution: float
    timeconst: float = 0.005

    @property
    def dampratio(self) -> float:
        """zeta with exp(-pi zeta / sqrt(1 - zeta^2)) = e."""
        lg = np.log(max(self.restitution, 1e-9))
        return float(-lg / np.sqrt(np.pi**2 + lg * lg))


#: Friction and restitution per kind of contact pair. Floor: a hard floor (concrete, wood) under
#: plastic landing gear or an aluminium/carbon payload: sliding friction 0.5, little bounce
#: (e = 0.2). Robot on payload: plastic on aluminium/carbon, 0.4, e = 0.3. Robot on robot: rotor
#: guards and frames, 0.3, e = 0.3. These are typical handbook ranges (dry plastic-metal 0.3-0.5;
#: restitution of light frames on hard surfaces at 1-4 m/s 0.1-0.4), not measurements of the
#: paper's hardware.
CONTACTS = {
    "floor": ContactKind(0.5, 0.2),
    "robot_payload": ContactKind(0.4, 0.3),
    "robot_robot": ContactKind(0.3, 0.3),
}
#: Payload contact geometry: frame rod diameter and plate thickness, m.
ROD_RADIUS, SLAB_HALF_THICKNESS = 0.01, 0.005
#: Robot contact geometry for robots and payload: the rotor disk, a cylinder of the vehicle's
#: radius and this half-thickness, m.
ROTOR_DISK_HALF_THICKNESS = 0.015


def _pair(g1: str, g2: str, kind: str) -> str:
    c = CONTACTS[kind]
    return (
        f'    <pair geom1="{g1}" geom2="{g2}" condim="3" friction="{c.friction:g} {c.friction:g} '
        f'0.005 0.0001 0.0001" solref="{c.timeconst:g} {c.dampratio:.6g}"/>'
    )


def cable_effective_masses(
    team: Team, vehicle: QuadrotorParams, robots: np.ndarray, pose: Pose, robots_fixed: bool
) -> np.ndarray:
    """(n,) kg: the effective mass of each cable's ends along it, 1 / m_eff = 1 / m_robot +
    1 / m_payload + (b x u)^T I_world^-1 (b x u), b the attachment arm, u the cable direction
    (toward the robot), at ``pose`` with robots at ``robots`` (n, 3) m."""
    p = team.payload
    b = (p.attachments - p.com) @ pose.rotation.T
    u = robots - (pose.position + b)
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-12)
    inv_i = np.linalg.inv(pose.rotation @ p.inertia @ pose.rotation.T)
    bu = np.cross(b, u)
    inv = 1.0 / p.mass + np.einsum("ij,jk,ik->i", bu, inv_i, bu)
    if not robots_fixed:
        inv = inv + 1.0 / vehicle.mass
    return 1.0 / inv


def cable_solref(
    team: Team, vehicle: QuadrotorParams, robots: np.ndarray, pose: Pose, robots_fixed: bool
) -> np.ndarray:
    """(n, 2) MuJoCo's direct solref (-stiffness, -damping) per cable, from the team's EA / l_i and
    damping ratio and the effective masses (``cable_effective_masses``)."""
    m_eff = cable_effective_masses(team, vehicle, robots, pose, robots_fixed)
    w2 = team.cable_stiffness / team.cable_lengths / m_eff
    return np.stack([-w2, -2.0 * team.cable_damping_ratio * np.sqrt(w2)], axis=1)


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
    ]
    frame = p.inertia_model == "frame"
    contact = physics.contact and not robots_fixed and p.n >= 3
    ring_idx = [int(k) for k in hull_indices(p.attachments)] if contact else []
    assets = list(ob.asset)
    if contact and not frame:
        # the plate: a slab over the outline, as a convex mesh (body frame, about the com)
        ring = p.attachments[ring_idx] - p.com
        nrm = p.normal * SLAB_HALF_THICKNESS
        verts = np.concatenate([ring + nrm, ring - nrm])
        assets.append(f'    <mesh name="payload_slab" vertex="{_f(verts.ravel())}"/>')
    if assets:
        out += ["  <asset>", *assets, "  </asset>"]
    out.append("  <worldbody>")
    out += ob.world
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
    if contact and frame:
        for k, (i0, i1) in enumerate(zip(ring_idx, np.roll(ring_idx, -1), strict=True)):
            out.append(
                f'      <geom name="payload_rod{k}" type="capsule" size="{ROD_RADIUS:g}" '
                f'fromto="{_f(a[i0])} {_f(a[i1])}" mass="0" contype="0" conaffinity="0"/>'
            )
    elif contact:
        out.append(
            '      <geom name="payload_slab" type="mesh" mesh="payload_slab" mass="0" '
            'contype="0" conaffinity="0"/>'
        )
    out.append("    </body>")
    dl = np.array(vehicle.drag_linear) if physics.drag else np.zeros(3)
    dr = np.array(vehicle.drag_rotational) if physics.drag else np.zeros(3)
    for i in range(team.n):
        if robots_fixed:
            out.append(f'    <body name="robot{i}" mocap="true" pos="{_f(robots[i])}">')
        else:
            out.append(f'    <body name="robot{i}" pos="0 0 0">')
            # slide joints measured from the world origin: qpos holds the robot's position
            # linear drag as joint damping: world axes for the slides, hinge axes for rotation
            for k, (ax, name) in enumerate((("1 0 0", "x"), ("0 1 0", "y"), ("0 0 1", "z"))):
                out.append(
                    f'      <joint name="r{i}_{name}" type="slide" axis="{ax}" '
                    f'damping="{dl[k]:.12g}"/>'
                )
            out.append(
                f'      <joint name="r{i}_yaw" type="hinge" axis="0 0 1" '
                f'damping="{vehicle.kv_att[2] + dr[2]:.12g}"/>'
            )
            out.append(
                f'      <joint name="r{i}_pitch" type="hinge" axis="0 1 0" damping="{dr[1]:.12g}"/>'
            )
            out.append(
                f'      <joint name="r{i}_roll" type="hinge" axis="1 0 0" damping="{dr[0]:.12g}"/>'
            )
            out.append(
                f'      <inertial pos="0 0 0" mass="{vehicle.mass:.12g}" diaginertia="{_f(vehicle.inertia)}"/>'
            )
            out.append(
                f'      <geom name="robot{i}_frame" type="box" size="0.17 0.17 0.03" mass="0" '
                'contype="0" conaffinity="0"/>'
            )
            if contact:
                out.append(
                    f'      <geom name="robot{i}_disk" type="cylinder" '
                    f'size="{vehicle.radius:.12g} {ROTOR_DISK_HALF_THICKNESS:g}" mass="0" '
                    'contype="0" conaffinity="0"/>'
                )
            out.append(f'      <site name="thrust{i}" pos="0 0 0" size="0.01"/>')
        out += ob.robot[i]
        out.append(f'      <site name="cab{i}" pos="0 0 0" size="0.01"/>')
        out.append("    </body>")
    out.append("  </worldbody>")
    pairs = []
    if physics.ground:
        for i in range(team.n):
            pairs.append(_pair("ground", f"payload_foot{i}", "floor"))
            if not robots_fixed:
                pairs.append(_pair("ground", f"robot{i}_frame", "floor"))
    if contact:
        body = [f"payload_rod{k}" for k in range(len(ring_idx))] if frame else ["payload_slab"]
        for i in range(team.n):
            for j in range(i + 1, team.n):
                pairs.append(_pair(f"robot{i}_disk", f"robot{j}_disk", "robot_robot"))
            for g in body:
                pairs.append(_pair(f"robot{i}_disk", g, "robot_payload"))
    pairs += ob.contact
    if pairs:
        out += ["  <contact>", *pairs, "  </contact>"]
    out.append("  <tendon>")
    if physics.cable_solref is None:
        refs = cable_solref(team, vehicle, robots, pose, robots_fixed)
    else:
        refs = np.tile(physics.cable_solref, (team.n, 1))
    si = _f(physics.cable_solimp)
    for i in range(team.n):
        out.append(
            f'    <spatial name="cable{i}" limited="true" range="0 {team.cable_lengths[i]:.12g}" '
            f'solreflimit="{_f(refs[i])}" solimplimit="{si}" width="0.003">'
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
    if physics.cable_solref is None:
        # MuJoCo regularises a tendon limit with tendon_invweight0 (the inverse effective mass at
        # the model's reference configuration, where free robots sit at the origin), so the
        # direct solref turns into the force -(stiffness / invweight0) r: scale by it to get the
        # physical spring EA / l and the damping 2 zeta sqrt(K m_eff) exactly
        m_eff = cable_effective_masses(team, vehicle, robots, pose, robots_fixed)
        k = team.cable_stiffness / team.cable_lengths
        w0 = model.tendon_invweight0[[model.tendon(f"cable{i}").id for i in range(n)]]
        model.tendon_solref_lim[:, 0] = -k * w0
        model.tendon_solref_lim[:, 1] = -2.0 * team.cable_damping_ratio * np.sqrt(k * m_eff) * w0
    drag = team.payload_drag if physics.drag else None
    if drag is not None:
        # the payload's linear drag: damping per dof of its free joint (world translation, body
        # rotation)
        v0 = int(jp.dofadr[0])
        model.dof_damping[v0 : v0 + 3] = drag.linear
        model.dof_damping[v0 + 3 : v0 + 6] = drag.rotational
    kind = np.zeros(model.ngeom, dtype=int)
    for g in range(model.ngeom):
        name = model.geom(g).name
        if model.geom_bodyid[g] == 0 and model.geom_type[g] == int(mujoco.mjtGeom.mjGEOM_BOX):
            kind[g] = -1  # an obstacle or a wall: counted apart (obstacle_contact_samples)
        elif name.startswith("robot") and name.endswith("_frame"):
            kind[g] = 1
        elif name.startswith("payload_foot"):
            kind[g] = 2
        elif name.startswith("payload_"):
            kind[g] = 3
        elif name.endswith("_disk"):
            kind[g] = 4
    zero = np.zeros(3)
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
        np.array(vehicle.drag_quadratic) if physics.drag and not robots_fixed else zero,
        np.array(drag.quadratic) if drag is not None else zero,
        np.array(drag.rotational_quadratic) if drag is not None else zero,
        kind,
    )
