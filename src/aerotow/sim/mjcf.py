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

Contact, as explicit contact pairs (no broad phase): see ``aerotow.sim.contacts``.
Constraint island discovery is disabled: a team is one island.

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
from aerotow.sim.contacts import (
    CONTACTS,
    ROD_RADIUS,
    ROTOR_DISK_HALF_THICKNESS,
    SLAB_HALF_THICKNESS,
    ContactMaterial,
    pair_line,
)
from aerotow.sim.index import (
    ContactKind,
    ModelIndex,
    apply_quadratic_drag,
    cable_tensions,
    cable_tensions_from_constraints,
    contact_kinds,
    quadratic_drag_wrench,
    set_robot_state,
)
from aerotow.vehicle.params import QuadrotorParams

# the index and its readers live in aerotow.sim.index, the contact materials in
# aerotow.sim.contacts; their names stay importable from here
__all__ = [
    "CONTACTS",
    "ContactKind",
    "ContactMaterial",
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


@dataclass(frozen=True)
class _Layout:
    """What every part of the MJCF reads: the team, the vehicle, the options, and what follows from
    them. contact: robot-robot and robot-payload geoms and pairs; frame: the payload's contact body
    is rods along its outline (else a slab over it); ring: the outline's attachment indices;
    arms: (n, 3) attachments about the centre of mass, payload frame, m."""

    team: Team
    vehicle: QuadrotorParams
    physics: PhysicsConfig
    robots_fixed: bool
    contact: bool
    frame: bool
    ring: list[int]
    arms: np.ndarray

    @classmethod
    def of(cls, team, vehicle, physics, robots_fixed) -> _Layout:
        p = team.payload
        contact = physics.contact and not robots_fixed and p.n >= 3
        ring = [int(k) for k in hull_indices(p.attachments)] if contact else []
        frame = p.inertia_model == "frame"
        return cls(
            team, vehicle, physics, robots_fixed, contact, frame, ring, p.attachments - p.com
        )


class _Geoms:
    """Geom lines as the parts write them, each with the contact kind it counts as
    (``aerotow.sim.index.ContactKind``; unnamed here: ``OTHER``)."""

    def __init__(self):
        self.kinds: dict[str, ContactKind] = {}

    def __call__(self, indent: str, name: str, kind: ContactKind, attributes: str) -> str:
        self.kinds[name] = kind
        return f'{indent}<geom name="{name}" {attributes}/>'


def _options(L: _Layout) -> list[str]:
    # A handful of constraints: a dense Jacobian and the PGS solver are exact enough (the static
    # tensions still match the statics to 1e-4) and about 1.6 times as fast as the defaults.
    ph = L.physics
    return [
        f'<mujoco model="aerotow-{L.team.payload.name}">',
        f'  <option timestep="{ph.timestep}" integrator="{ph.integrator}" '
        f'gravity="0 0 {-L.team.gravity}" jacobian="dense" solver="PGS" iterations="50">',
        '    <flag island="disable"/>',
        "  </option>",
    ]


def _assets(L: _Layout, ob) -> list[str]:
    assets = list(ob.asset)
    if L.contact and not L.frame:
        # the plate: a slab over the outline, as a convex mesh (body frame, about the com)
        p = L.team.payload
        ring = p.attachments[L.ring] - p.com
        nrm = p.normal * SLAB_HALF_THICKNESS
        verts = np.concatenate([ring + nrm, ring - nrm])
        assets.append(f'    <mesh name="payload_slab" vertex="{_f(verts.ravel())}"/>')
    return ["  <asset>", *assets, "  </asset>"] if assets else []


def _payload(L: _Layout, pose: Pose, ob, geom: _Geoms) -> list[str]:
    """The payload's free body: inertia, attachment sites, feet, and its contact rods or slab."""
    p, a = L.team.payload, L.arms
    # A flat plate sits exactly on MuJoCo's triangle inequality (I_zz = I_xx + I_yy) and rounding
    # can break it; 1e-6 of the trace added to each moment restores it at no physical cost.
    inertia = p.inertia + 1e-6 * np.trace(p.inertia) * np.eye(3)
    full = [
        inertia[0, 0],
        inertia[1, 1],
        inertia[2, 2],
        inertia[0, 1],
        inertia[0, 2],
        inertia[1, 2],
    ]
    quat = quaternion_from_rotation(pose.rotation)
    out = [
        f'    <body name="payload" pos="{_f(pose.position)}" quat="{_f(quat)}">',
        '      <freejoint name="payload"/>',
        f'      <inertial pos="0 0 0" mass="{p.mass:.12g}" fullinertia="{_f(full)}"/>',
    ]
    for i in range(L.team.n):
        out.append(f'      <site name="att{i}" pos="{_f(a[i])}" size="0.01"/>')
        out.append(
            geom(
                "      ", f"payload_foot{i}", ContactKind.PAYLOAD_FOOT,
                f'type="sphere" size="0.015" pos="{_f(a[i])}" mass="0" contype="0" conaffinity="0"',
            )
        )  # fmt: skip
    out += ob.payload
    if L.contact and L.frame:
        for k, (i0, i1) in enumerate(zip(L.ring, np.roll(L.ring, -1), strict=True)):
            out.append(
                geom(
                    "      ", f"payload_rod{k}", ContactKind.PAYLOAD,
                    f'type="capsule" size="{ROD_RADIUS:g}" fromto="{_f(a[i0])} {_f(a[i1])}" '
                    'mass="0" contype="0" conaffinity="0"',
                )
            )  # fmt: skip
    elif L.contact:
        out.append(
            geom(
                "      ", "payload_slab", ContactKind.PAYLOAD,
                'type="mesh" mesh="payload_slab" mass="0" contype="0" conaffinity="0"',
            )
        )  # fmt: skip
    out.append("    </body>")
    return out


def _robot(L: _Layout, i: int, position: np.ndarray, ob, geom: _Geoms) -> list[str]:
    """Robot i's body: held still (a mocap body at ``position``), or slide joints x y z and hinges
    yaw pitch roll with the linear drag as joint damping, its inertia, frame and rotor disk."""
    if L.robots_fixed:
        out = [f'    <body name="robot{i}" mocap="true" pos="{_f(position)}">']
    else:
        v, ph = L.vehicle, L.physics
        dl = np.array(v.drag_linear) if ph.drag else np.zeros(3)
        dr = np.array(v.drag_rotational) if ph.drag else np.zeros(3)
        # slide joints measured from the world origin: qpos holds the robot's position
        # linear drag as joint damping: world axes for the slides, hinge axes for rotation
        out = [f'    <body name="robot{i}" pos="0 0 0">']
        for k, (ax, name) in enumerate((("1 0 0", "x"), ("0 1 0", "y"), ("0 0 1", "z"))):
            out.append(
                f'      <joint name="r{i}_{name}" type="slide" axis="{ax}" damping="{dl[k]:.12g}"/>'
            )
        out += [
            f'      <joint name="r{i}_yaw" type="hinge" axis="0 0 1" '
            f'damping="{v.kv_att[2] + dr[2]:.12g}"/>',
            f'      <joint name="r{i}_pitch" type="hinge" axis="0 1 0" damping="{dr[1]:.12g}"/>',
            f'      <joint name="r{i}_roll" type="hinge" axis="1 0 0" damping="{dr[0]:.12g}"/>',
            f'      <inertial pos="0 0 0" mass="{v.mass:.12g}" diaginertia="{_f(v.inertia)}"/>',
            geom(
                "      ", f"robot{i}_frame", ContactKind.ROBOT_FRAME,
                'type="box" size="0.17 0.17 0.03" mass="0" contype="0" conaffinity="0"',
            ),
        ]  # fmt: skip
        if L.contact:
            out.append(
                geom(
                    "      ", f"robot{i}_disk", ContactKind.ROTOR_DISK,
                    f'type="cylinder" size="{v.radius:.12g} {ROTOR_DISK_HALF_THICKNESS:g}" '
                    'mass="0" contype="0" conaffinity="0"',
                )
            )  # fmt: skip
        out.append(f'      <site name="thrust{i}" pos="0 0 0" size="0.01"/>')
    out += ob.robot[i]
    out.append(f'      <site name="cab{i}" pos="0 0 0" size="0.01"/>')
    out.append("    </body>")
    return out


def _contacts(L: _Layout, ob) -> list[str]:
    """The explicit contact pairs: the ground with the payload's feet and the robots' frames,
    rotor disks with each other and with the payload's rods or slab, and the boxes'."""
    n, pairs = L.team.n, []
    if L.physics.ground:
        for i in range(n):
            pairs.append(pair_line("ground", f"payload_foot{i}", "floor"))
            if not L.robots_fixed:
                pairs.append(pair_line("ground", f"robot{i}_frame", "floor"))
    if L.contact:
        body = [f"payload_rod{k}" for k in range(len(L.ring))] if L.frame else ["payload_slab"]
        for i in range(n):
            for j in range(i + 1, n):
                pairs.append(pair_line(f"robot{i}_disk", f"robot{j}_disk", "robot_robot"))
            for g in body:
                pairs.append(pair_line(f"robot{i}_disk", g, "robot_payload"))
    pairs += ob.contact
    return ["  <contact>", *pairs, "  </contact>"] if pairs else []


def _cables(L: _Layout, robots: np.ndarray, pose: Pose) -> list[str]:
    """The cables as limited spatial tendons (robot site to attachment site) and their tension
    sensors."""
    team, ph = L.team, L.physics
    if ph.cable_solref is None:
        refs = cable_solref(team, L.vehicle, robots, pose, L.robots_fixed)
    else:
        refs = np.tile(ph.cable_solref, (team.n, 1))
    si = _f(ph.cable_solimp)
    out = ["  <tendon>"]
    for i in range(team.n):
        out += [
            f'    <spatial name="cable{i}" limited="true" range="0 {team.cable_lengths[i]:.12g}" '
            f'solreflimit="{_f(refs[i])}" solimplimit="{si}" width="0.003">',
            f'      <site site="cab{i}"/><site site="att{i}"/>',
            "    </spatial>",
        ]
    out += ["  </tendon>", "  <sensor>"]
    out += [f'    <tendonlimitfrc name="tension{i}" tendon="cable{i}"/>' for i in range(team.n)]
    out.append("  </sensor>")
    return out


def _actuators(L: _Layout) -> list[str]:
    """The paper's attitude model as four actuators per robot (none for robots held still)."""
    if L.robots_fixed:
        return []
    v = L.vehicle
    out = ["  <actuator>"]
    for i in range(L.team.n):
        # thrust; with motor_tau > 0 MuJoCo's filter dynamics lag it behind nu4 (first order)
        lag = f'dyntype="filter" dynprm="{v.motor_tau:.12g}" ' if v.motor_tau > 0 else ""
        out += [
            f'    <general name="r{i}_nu1" joint="r{i}_roll" ctrllimited="true" ctrlrange="-1 1" '
            f'gainprm="{v.kp_att[0] * v.alpha_max:.12g}" biastype="affine" '
            f'biasprm="0 {-v.kp_att[0]:.12g} {-v.kv_att[0]:.12g}"/>',
            f'    <general name="r{i}_nu2" joint="r{i}_pitch" ctrllimited="true" ctrlrange="-1 1" '
            f'gainprm="{v.kp_att[1] * v.beta_max:.12g}" biastype="affine" '
            f'biasprm="0 {-v.kp_att[1]:.12g} {-v.kv_att[1]:.12g}"/>',
            f'    <general name="r{i}_nu3" joint="r{i}_yaw" ctrllimited="true" ctrlrange="-1 1" '
            f'gainprm="{-v.kp_att[2] * v.gamma_inc:.12g}"/>',
            f'    <general name="r{i}_nu4" site="thrust{i}" ctrllimited="true" ctrlrange="0 1" '
            f'{lag}gear="0 0 {v.f_max:.12g} 0 0 0"/>',
        ]
    out.append("  </actuator>")
    return out


def _document(
    team: Team,
    vehicle: QuadrotorParams,
    robots: np.ndarray,
    pose: Pose,
    physics: PhysicsConfig,
    robots_fixed: bool,
    boxes,
) -> tuple[str, dict[str, ContactKind]]:
    """The MJCF text part by part, and the contact kind of every geom it names."""
    from aerotow.sim.obstacles import Boxes, obstacle_mjcf

    ob = obstacle_mjcf(team, boxes or Boxes(np.zeros((0, 3)), np.zeros((0, 3)), ()), robots_fixed)
    L = _Layout.of(team, vehicle, physics, robots_fixed)
    geom = _Geoms()
    world = ['    <geom name="ground" type="plane" size="50 50 0.1" contype="0" conaffinity="0"/>']
    out = [
        *_options(L),
        *_assets(L, ob),
        "  <worldbody>",
        *ob.world,
        *(world if physics.ground else []),
        *_payload(L, pose, ob, geom),
        *(line for i in range(team.n) for line in _robot(L, i, robots[i], ob, geom)),
        "  </worldbody>",
        *_contacts(L, ob),
        *_cables(L, robots, pose),
        *_actuators(L),
        "</mujoco>",
    ]
    return "\n".join(out), geom.kinds | ob.kinds


def build_mjcf(
    team: Team,
    vehicle: QuadrotorParams,
    robots: np.ndarray,
    pose: Pose,
    physics: PhysicsConfig = PhysicsConfig(),
    robots_fixed: bool = False,
    boxes=None,
) -> str:
    """The MJCF text of a team: options, assets, the payload, the robots, contact pairs, cables
    and their sensors, actuators (each part written by its own function).

    Args:
        team: the team (payload, cables, robots, gravity).
        vehicle: the quadrotors' parameters.
        robots: (n, 3) initial robot positions, m (the place of robots held still; the cables'
            effective masses).
        pose: the payload's initial pose.
        physics: the model's options.
        robots_fixed: robots held still in space (mocap bodies, no actuators).
        boxes: obstacles and walls (``aerotow.sim.obstacles.Boxes``) or None.

    Returns:
        The MJCF document.
    """
    return _document(team, vehicle, robots, pose, physics, robots_fixed, boxes)[0]


def build_model(
    team: Team,
    vehicle: QuadrotorParams,
    robots: np.ndarray,
    pose: Pose,
    physics: PhysicsConfig = PhysicsConfig(),
    robots_fixed: bool = False,
    boxes=None,
) -> tuple[mujoco.MjModel, ModelIndex]:
    """Compile the MJCF (``build_mjcf``) and return the model with its address table.

    Returns:
        The model, with the cables' limit softness set from the physical stiffness (see the
        module's docstring), and its ``ModelIndex``.
    """
    xml, kinds = _document(team, vehicle, robots, pose, physics, robots_fixed, boxes)
    model = mujoco.MjModel.from_xml_string(xml)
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
    # each geom's contact kind, as the part that wrote it declared it (the ground and the rest:
    # OTHER)
    kind = np.zeros(model.ngeom, dtype=int)
    for name, k in kinds.items():
        kind[model.geom(name).id] = k
    zero = np.zeros(3)
    return model, ModelIndex(
        payload_qpos=int(jp.qposadr[0]),
        payload_qvel=int(jp.dofadr[0]),
        payload_body=int(model.body("payload").id),
        robot_qpos=rq,
        robot_qvel=rv,
        robot_body=np.array([model.body(f"robot{i}").id for i in range(n)]),
        robot_mocap=mocap,
        tendon=np.array([model.tendon(f"cable{i}").id for i in range(n)]),
        fixed=robots_fixed,
        tension_sensor=np.array([model.sensor(f"tension{i}").adr[0] for i in range(n)]),
        robot_drag=(
            np.array(vehicle.drag_quadratic) if physics.drag and not robots_fixed else zero
        ),
        payload_drag=np.array(drag.quadratic) if drag is not None else zero,
        payload_rot_drag=np.array(drag.rotational_quadratic) if drag is not None else zero,
        contact_kind=kind,
    )
