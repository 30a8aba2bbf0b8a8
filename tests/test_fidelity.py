"""Physical fidelity (issue 14): the frame payload, drag, elastic cables, contact between robots,
payload and floor, the pick-up and set-down, the inner loop as data, and the paper's (13)."""

import mujoco
import numpy as np
import pyarrow.parquet as pq
import pytest
from matplotlib.path import Path as PolyPath
from scipy.spatial.transform import Rotation

from aerotow.errors import AerotowError
from aerotow.model import Pose, paper_payload, paper_team, team_from_dict
from aerotow.model.drag import AIR_DENSITY, CD_PLATE, CD_ROD, FRAME_ROD_DIAMETER, payload_drag
from aerotow.model.payload import Payload
from aerotow.sim.metrics import recovery
from aerotow.sim.mjcf import CONTACTS, PhysicsConfig, build_model, set_robot_state
from aerotow.sim.runner import run
from aerotow.sim.scenario import load_scenario, scenario_from_dict
from aerotow.sim.setup import setup
from aerotow.vehicle import force_to_attitude_paper, load_quadrotor, thrust_vector

from .conftest import EXAMPLES

# -- the frame payload -------------------------------------------------------------------------


def _rods_by_quadrature(att: np.ndarray, mass: float, k: int = 4000):
    """Centre of mass and inertia of uniform rods along a closed polygon, by point masses."""
    ends = np.roll(att, -1, axis=0)
    lengths = np.linalg.norm(ends - att, axis=1)
    s = (np.arange(k) + 0.5) / k
    pts = np.concatenate([a + s[:, None] * (b - a) for a, b in zip(att, ends, strict=True)])
    w = np.concatenate([np.full(k, mass * L / lengths.sum() / k) for L in lengths])
    com = w @ pts / mass
    r = pts - com
    inertia = np.einsum("k,kij->ij", w, np.einsum("ki,kj->kij", r, r) * -1.0)
    inertia += np.eye(3) * np.sum(w * np.sum(r * r, axis=1))
    return com, inertia


def test_frame_inertia_matches_rods_by_quadrature_and_the_closed_form():
    """A frame is uniform rods along the outline: its inertia equals point-mass quadrature of the
    rods, an equilateral frame has I_zz = m L^2 / 6 (twice the plate's m L^2 / 12), and the paper's
    payload as a frame is about twice as hard to yaw as the plate."""
    L, m = 1.0, 0.25
    tri = np.array([[0, 0, 0], [L, 0, 0], [L / 2, L * np.sqrt(3) / 2, 0]])
    frame, plate = Payload.frame(tri, m), Payload.plate(tri, m)
    assert frame.inertia[2, 2] == pytest.approx(m * L**2 / 6, rel=1e-12)
    assert plate.inertia[2, 2] == pytest.approx(m * L**2 / 12, rel=1e-12)
    for att in (tri, np.array(paper_payload().attachments), EXAMPLES_SQUARE):
        com, inertia = _rods_by_quadrature(att, m)
        f = Payload.frame(att, m)
        np.testing.assert_allclose(f.com, com, atol=1e-9)
        np.testing.assert_allclose(f.inertia, inertia, atol=1e-7)
    pp, pf = paper_payload("plate"), paper_payload("frame")
    assert pf.inertia_model == "frame" and pp.inertia_model == "plate"
    assert pf.inertia[2, 2] / pp.inertia[2, 2] == pytest.approx(2.0, rel=0.01)


EXAMPLES_SQUARE = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]])


def test_team_file_fields_inertia_model_drag_and_cables():
    base = {"payload": {"mass": 0.4, "attachments": EXAMPLES_SQUARE.tolist()}}
    plate = team_from_dict(base)
    frame = team_from_dict({"payload": {**base["payload"], "inertia_model": "frame"}})
    assert frame.payload.inertia[2, 2] > 1.9 * plate.payload.inertia[2, 2]
    given = [[0.02, 0, 0], [0, 0.02, 0], [0, 0, 0.04]]
    explicit = team_from_dict(
        {"payload": {**base["payload"], "inertia_model": "frame", "inertia": given}}
    )
    np.testing.assert_allclose(explicit.payload.inertia, given)  # explicit inertia overrides
    t = team_from_dict(
        {
            **base,
            "cables": {"length": 1.0, "axial_stiffness": 5000.0, "damping_ratio": 0.3},
            "payload": {**base["payload"], "drag": {"linear": [0.1, 0.1, 0.2]}},
        }
    )
    assert t.cable_stiffness == 5000.0 and t.cable_damping_ratio == 0.3
    assert t.payload_drag.linear == (0.1, 0.1, 0.2)
    assert t.payload_drag.quadratic == plate.payload_drag.quadratic  # the rest from the shape
    for bad, field in (
        ({"cables": {"axial_stiffness": -1.0}}, "cables.axial_stiffness"),
        ({"cables": {"damping_ratio": 0.0}}, "cables.damping_ratio"),
        ({"payload": {**base["payload"], "inertia_model": "rods"}}, "inertia_model"),
        ({"payload": {**base["payload"], "drag": {"linear": [-1, 0, 0]}}}, "drag.linear"),
    ):
        with pytest.raises(AerotowError, match=field):
            team_from_dict({**base, **bad})


# -- drag ----------------------------------------------------------------------------------------


def test_shape_drag_matches_hand_formulas():
    """Cross-flow model against closed forms: a plate broadside, 0.5 rho C_d A; an equilateral
    frame yawing, each rod's points move across it at omega s (s from the rod's midpoint), so
    c_yaw = 3 * 0.5 rho C_d d L^4 / 32; a square frame translating along an edge, two rods
    broadside."""
    L = 1.0
    tri = np.array([[0, 0, 0], [L, 0, 0], [L / 2, L * np.sqrt(3) / 2, 0]])
    area = np.sqrt(3) / 4 * L**2
    plate = payload_drag(Payload.plate(tri, 0.25))
    assert plate.quadratic[2] == pytest.approx(0.5 * AIR_DENSITY * CD_PLATE * area, rel=1e-3)
    frame = payload_drag(Payload.frame(tri, 0.25))
    yaw = 3 * 0.5 * AIR_DENSITY * CD_ROD * FRAME_ROD_DIAMETER * L**4 / 32
    assert frame.rotational_quadratic[2] == pytest.approx(yaw, rel=1e-3)
    square = payload_drag(Payload.frame(EXAMPLES_SQUARE, 0.4))
    broadside = 2 * 0.5 * AIR_DENSITY * CD_ROD * FRAME_ROD_DIAMETER * 1.0
    assert square.quadratic[0] == pytest.approx(broadside, rel=1e-6)


def test_drag_is_applied_and_leaves_the_hover_statics_alone(tmp_path):
    """Robots' linear drag is joint damping: a robot coasting at 1 m/s with no thrust change
    loses speed at c / m. At rest the drag is zero, so the hover's tensions equal the statics
    with drag on as with it off."""
    team, v = paper_team("frame"), load_quadrotor()
    q = np.array([[0.0, 0.0, 1.0], [5.0, 0.0, 1.0], [0.0, 5.0, 1.0]])
    model, ix = build_model(team, v, q, Pose.from_euler([2, 2, 0.05], 0, 0, 0))
    model.tendon_range[:, 1] = 100.0
    assert model.dof_damping[ix.robot_qvel[0, 0]] == v.drag_linear[0]
    d = mujoco.MjData(model)
    set_robot_state(d, ix, q)
    model.opt.gravity[:] = 0.0  # free flight without gravity: drag alone decelerates
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    d.qvel[ix.robot_qvel[0, 0]] = 1.0
    mujoco.mj_step(model, d, nstep=1000)
    # dv/dt = -(c_lin + c_quad |v|) v / m, quadratic part from xfrc (not applied here)
    assert d.qvel[ix.robot_qvel[0, 0]] == pytest.approx(np.exp(-v.drag_linear[0] / v.mass), 1e-3)
    tens = {}
    for drag in (True, False):
        sc = load_scenario("hover").model_copy(
            update={"physics": load_scenario("hover").physics.model_copy(update={"drag": drag})}
        )
        res = run(sc, tmp_path / str(drag), progress=False, duration=6.0)
        log = pq.read_table(res.log_path).to_pandas()
        tens[drag] = log.loc[log.t > 3, ["tension0", "tension1", "tension2"]].mean().to_numpy()
    np.testing.assert_allclose(tens[True], tens[False], rtol=2e-3)
    np.testing.assert_allclose(tens[True], setup(load_scenario("hover")).tensions, rtol=1e-2)


def test_compiled_quadratic_drag_matches_the_numpy_form():
    """The runner's compiled kernel and the batch's vectorised numpy form give the same wrench at a
    random state (tilted payload, every body moving)."""
    from aerotow.sim.mjcf import apply_quadratic_drag, quadratic_drag_wrench

    s = setup(load_scenario("hover"))
    m, ix = s.model, s.index
    d = mujoco.MjData(m)
    rng = np.random.default_rng(1)
    d.qpos[3:7] = rng.normal(size=4)
    d.qpos[3:7] /= np.linalg.norm(d.qpos[3:7])
    d.qvel[:] = rng.normal(size=m.nv)
    mujoco.mj_forward(m, d)
    apply_quadratic_drag(d, ix)
    w = quadratic_drag_wrench(d.qpos, d.qvel, ix)
    np.testing.assert_allclose(d.xfrc_applied[ix.payload_body], w[0], atol=1e-15)
    np.testing.assert_allclose(d.xfrc_applied[ix.robot_body], w[1:], atol=1e-15)
    assert np.abs(w).max() > 1e-3


# -- cables --------------------------------------------------------------------------------------


def test_cable_is_a_spring_of_ea_over_l_with_its_damping_ratio():
    """Robots held, the payload bouncing on its cables: the fast modes are those of three springs
    EA / l_i along the cables (M x'' = -sum k_i J_i^T J_i x, J_i = [u_i, b_i x u_i]); the
    simulated vertical bounce has the frequency of the mode with the most vertical motion (to
    3%) and decays with about the cables' damping ratio."""
    sc = scenario_from_dict(
        {
            "robots_fixed": True,
            "noise": {"position_m": 0, "attitude_rad": 0},
            "physics": {"drag": False},
        }
    )
    s = setup(sc)
    m, ix, team = s.model, s.index, s.team
    d = mujoco.MjData(m)
    set_robot_state(d, ix, s.targets)
    v0 = ix.payload_qvel
    m.dof_damping[v0 : v0 + 6] = 1.0  # settle onto the elastic rest, then free it
    mujoco.mj_step(m, d, nstep=6000)
    m.dof_damping[v0 : v0 + 6] = 0.0
    R = d.xmat[ix.payload_body].reshape(3, 3)
    b = (team.payload.attachments - team.payload.com) @ R.T
    u = s.targets - (d.qpos[:3] + b)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    J = np.concatenate([u, np.cross(b, u)], axis=1)
    K = (J.T * (team.cable_stiffness / team.cable_lengths)) @ J
    M = np.diag([team.payload.mass] * 3 + [0.0] * 3)
    M[3:, 3:] = R @ team.payload.inertia @ R.T
    w2, modes = scipy_eigh(K, M)
    fast = w2 > 1.0
    k = np.argmax(np.abs(modes[2, fast]))
    f_pred = np.sqrt(w2[fast][k]) / (2 * np.pi)
    z0 = d.qpos[2]
    d.qpos[2] -= 0.002  # 2 mm further down: the cables stay taut
    zs = []
    for _ in range(600):
        mujoco.mj_step(m, d)
        zs.append(d.qpos[2] - z0)
    z = np.array(zs) - np.mean(zs)
    spec = np.abs(np.fft.rfft(z * np.hanning(len(z)), 64 * len(z)))
    f_sim = np.fft.rfftfreq(64 * len(z), m.opt.timestep)[np.argmax(spec[1:]) + 1]
    assert f_sim == pytest.approx(f_pred, rel=0.03)
    # decay of the envelope: exp(-zeta w t), zeta = the cables' damping ratio (modes mix: 30%)
    env = np.array([np.abs(z[j : j + 50]).max() for j in range(0, 400, 50)])
    rate = -np.polyfit(np.arange(len(env)) * 0.05, np.log(env), 1)[0]
    zeta = rate / (2 * np.pi * f_sim)
    assert zeta == pytest.approx(team.cable_damping_ratio, rel=0.3)


def scipy_eigh(K, M):
    from scipy.linalg import eigh

    # the rotational block of M is never singular here; K is singular (pendulum directions)
    return eigh(K, M)


# -- contact -------------------------------------------------------------------------------------


def _robot_alone(h: float):
    team, v = paper_team("frame"), load_quadrotor()
    q = np.array([[0.0, 0.0, h], [3.0, 0.0, 1.0], [0.0, 3.0, 1.0]])
    model, ix = build_model(team, v, q, Pose.from_euler([5, 5, 1.0], 0, 0, 0))
    model.tendon_range[:, 1] = 100.0  # cut the cables
    d = mujoco.MjData(model)
    set_robot_state(d, ix, q)
    d.qpos[ix.payload_qpos : ix.payload_qpos + 3] = [5, 5, 1.0]
    mujoco.mj_forward(model, d)
    return model, d, ix


def test_floor_restitution_and_friction():
    """A robot (motors off) dropped 7 cm onto the floor rebounds with about the documented
    coefficient of restitution (nominal 0.2; measured 0.22-0.34 at 0.9-1.8 m/s: the frame lands
    on four corners and MuJoCo's soft contact at 1 ms steps is not exactly the linear
    spring-damper its damping ratio describes; 0.37 at 3 m/s); pushed along the floor at 1 m/s
    it slows at mu g."""
    model, d, ix = _robot_alone(0.1)
    vz = []
    for _ in range(400):
        mujoco.mj_step(model, d)
        vz.append(d.qvel[ix.robot_qvel[0, 2]])
    vz = np.array(vz)
    i = int(np.argmin(vz))
    e = -vz[i:].max() / vz[i]
    assert CONTACTS["floor"].restitution - 0.1 < e < CONTACTS["floor"].restitution + 0.2
    model, d, ix = _robot_alone(0.03)
    mujoco.mj_step(model, d, nstep=500)  # at rest on its frame
    d.qvel[ix.robot_qvel[0, 0]] = 1.0
    vs = []
    for _ in range(150):
        mujoco.mj_step(model, d)
        vs.append(d.qvel[ix.robot_qvel[0, 0]])
    vs = np.array(vs)
    t = np.arange(1, len(vs) + 1) * model.opt.timestep
    sel = (vs > 0.2) & (vs < 0.8)
    decel = -np.polyfit(t[sel], vs[sel], 1)[0]
    assert decel == pytest.approx(CONTACTS["floor"].friction * 9.81, rel=0.05)


def test_robots_collide_instead_of_passing_through_each_other():
    """Two robots ordered to swap places head-on on paths 30 cm apart, avoidance off (cables cut):
    with contact their rotor disks (radius 0.3 m) collide and keep the centres more than 0.45 m
    apart; without contact they pass within 0.31 m of each other."""
    from aerotow.control import ControllerState, PIDGains, position_control
    from aerotow.control.position import Reference
    from aerotow.sim.mjcf import contact_kinds

    team, v = paper_team("frame"), load_quadrotor()
    q = np.array([[-1.5, 0.0, 1.5], [1.5, 0.0, 1.5], [0.0, 4.0, 1.5]])
    goal = q[[1, 0, 2]] + [[0, 0.15, 0], [0, -0.15, 0], [0, 0, 0]]
    seps, touched = {}, {}
    for contact in (True, False):
        model, ix = build_model(
            team, v, q, Pose.from_euler([0, 6, 0.05], 0, 0, 0), PhysicsConfig(contact=contact)
        )
        model.tendon_range[:, 1] = 100.0
        d = mujoco.MjData(model)
        set_robot_state(d, ix, q)
        st, sep, hit = ControllerState(np.zeros((3, 3))), np.inf, False
        for _ in range(int(8 / 0.05)):
            pos, vel = d.qpos[ix.robot_qpos][:, :3], d.qvel[ix.robot_qvel][:, :3]
            nu, st, _ = position_control(
                v,
                PIDGains(),
                st,
                pos,
                vel,
                d.qpos[ix.robot_qpos][:, 3],
                Reference(goal, feedforward=np.zeros((3, 3))),
                dt=0.05,
                gravity=team.gravity,
            )
            d.ctrl[:] = nu.ravel()
            for _ in range(10):
                mujoco.mj_step(model, d, nstep=5)
                p = d.qpos[ix.robot_qpos][:, :3]
                sep = min(sep, float(np.linalg.norm(p[0] - p[1])))
                hit = hit or bool(contact_kinds(model, d, ix)[3])
        seps[contact], touched[contact] = sep, hit
    assert touched[True] and seps[True] > 0.45
    assert not touched[False] and seps[False] < 0.31


def _above_plane_over_footprint(log, payload) -> tuple[float, int]:
    """Least height (m) of robot 0 above the payload's plane while it is over the payload's
    footprint (world vertical projection), and the number of such samples."""
    R = Rotation.from_quat(log[["payload_qx", "payload_qy", "payload_qz", "payload_qw"]].to_numpy())
    r = log[["payload_x", "payload_y", "payload_z"]].to_numpy()
    rob = log[["robot0_x", "robot0_y", "robot0_z"]].to_numpy()
    worst, over = np.inf, 0
    for k in range(len(log)):
        Rk = R[k].as_matrix()
        att = r[k] + (payload.attachments - payload.com) @ Rk.T
        n = Rk[:, 2]
        if abs(n[2]) < 0.2 or not PolyPath(att[:, :2]).contains_point(rob[k, :2]):
            continue
        over += 1
        z_plane = (
            att[0, 2] - (n[0] * (rob[k, 0] - att[0, 0]) + n[1] * (rob[k, 1] - att[0, 1])) / n[2]
        )
        worst = min(worst, rob[k, 2] - z_plane)
    return worst, over


def test_power_loss_above_the_payload_lands_on_it(tmp_path):
    """power-loss-above: robot 0 flies over the frame and loses all thrust for 0.5 s: it touches
    the payload (contacts counted in the summary) and never passes below the payload's plane
    while over its footprint. Without robot-payload contact the same fall goes through it."""
    sc = load_scenario("power-loss-above")
    payload = setup(sc).team.payload
    res = run(sc, tmp_path / "on", progress=False, duration=8.0)
    c = res.summary.contacts["robot_payload"]
    assert c.onsets >= 1 and 4.0 < c.first_s < 4.7
    log = pq.read_table(res.log_path).to_pandas()
    worst, over = _above_plane_over_footprint(log, payload)
    assert over > 100 and worst > 0.0
    off = sc.model_copy(update={"physics": sc.physics.model_copy(update={"contact": False})})
    res = run(off, tmp_path / "off", progress=False, duration=8.0)
    assert res.summary.contacts["robot_payload"].onsets == 0
    worst, _ = _above_plane_over_footprint(pq.read_table(res.log_path).to_pandas(), payload)
    assert worst < -0.1


def test_skipping_far_contacts_changes_nothing_when_a_robot_hits_the_payload(tmp_path):
    """The contact gate (capsule rods bounded by their segments, other geoms by spheres) against
    MuJoCo's contact work at every step, over the fall onto the payload: identical logs."""
    base = load_scenario("power-loss-above")
    logs = []
    for skip in (True, False):
        physics = base.physics.model_copy(update={"skip_far_contacts": skip})
        res = run(
            base.model_copy(update={"physics": physics}),
            tmp_path / str(skip),
            progress=False,
            duration=7.0,
        )
        assert res.summary.contacts["robot_payload"].onsets >= 1
        logs.append(pq.read_table(res.log_path).to_pandas())
    assert logs[0].equals(logs[1])


# -- pick-up and set-down ------------------------------------------------------------------------


def _transitions(log, n, t0, t1):
    tens = log[[f"tension{i}" for i in range(n)]].to_numpy()
    sel = (log.t.to_numpy() >= t0) & (log.t.to_numpy() <= t1)
    taut = tens[sel] > 1e-9
    return (
        np.sum(~taut[:-1] & taut[1:], axis=0),
        np.sum(taut[:-1] & ~taut[1:], axis=0),
        tens[sel].max(),
    )


@pytest.mark.parametrize(
    "name",
    ["lift-from-ground", "lift-failure", "pose-sequence", str(EXAMPLES / "square-hover.yaml")],
)
def test_pick_up_and_set_down_without_snaps(tmp_path, name):
    """From the logs: at pick-up (until the first hold) each cable goes taut once and stays taut,
    at set-down (after the last hold) it goes slack once and stays slack, and the peak tension at
    both is at most 1.5 times the hold tension (measured over seeds 0-7: 1.18-1.38x at pick-up,
    1.02-1.11x at set-down)."""
    sc = load_scenario(name)
    s = setup(sc)
    segs = s.schedule.segments
    t_hold = next(g.t0 for g in segs if g.hold == 0)
    t_down = max(g.t1 for g in segs if g.hold >= 0)
    duration = min(sc.duration, t_hold + 1.0) if not sc.land else sc.duration
    res = run(sc, tmp_path, progress=False, duration=duration)
    log = pq.read_table(res.log_path).to_pandas()
    n = s.team.n
    hold = max(res.summary.statics_tensions_n)
    up, down, peak = _transitions(log, n, 0.0, t_hold)
    assert np.all(up == 1) and np.all(down == 0), (up, down)
    assert peak <= 1.5 * hold, (peak, hold)
    if sc.land:
        up, down, peak = _transitions(log, n, t_down, log.t.iloc[-1])
        assert np.all(down == 1) and np.all(up == 0), (up, down)
        assert peak <= 1.5 * hold
        assert (log[[f"tension{i}" for i in range(n)]].iloc[-100:] == 0).all().all()


# -- the lift failure's yaw swing ----------------------------------------------------------------


def test_yaw_swing_after_the_lift_failure_decays(tmp_path):
    """After robot 1's power loss the payload's yaw swing (about its commanded yaw) decays with a
    time constant under 10 s (measured 1-2 s with the frame; with the plate's inertia its mode is
    faster and the same run keeps a +-0.03 rad swing)."""
    res = run(load_scenario("lift-failure"), tmp_path, progress=False)
    log = pq.read_table(res.log_path).to_pandas()
    q = log[["payload_qx", "payload_qy", "payload_qz", "payload_qw"]].to_numpy()
    yaw = Rotation.from_quat(q).as_euler("ZYX")[:, 0]
    t = log.t.to_numpy()
    rec = recovery(t, np.abs(yaw), 20.3)
    assert rec["peak_error_m"] > 0.1  # rad here: the failure twists the payload
    assert rec["time_constant_s"] is not None and rec["time_constant_s"] < 10.0
    assert np.abs(yaw[t > 30]).max() < 0.03


# -- the inner loop as data ----------------------------------------------------------------------


def test_velocity_filter_and_attitude_bandwidth_are_data():
    sc = scenario_from_dict({"estimation": {"velocity_tau_s": 0.03}})
    assert sc.estimation.velocity_tau_s == 0.03
    with pytest.raises(AerotowError, match="velocity_tau_s"):
        scenario_from_dict({"estimation": {"velocity_tau_s": 0.0}})
    v = load_quadrotor(attitude_bandwidth=10.0, attitude_damping=0.7)
    assert v.kp_att[0] == pytest.approx(v.inertia[0] * 100.0)
    assert v.kv_att[1] == pytest.approx(2 * 0.7 * 10.0 * v.inertia[1])
    # the default gains are the 20 rad/s, 0.8 loop the vehicle file documents
    d = load_quadrotor()
    assert np.sqrt(d.kp_att[0] / d.inertia[0]) == pytest.approx(20.0, rel=1e-3)
    with pytest.raises(AerotowError, match=r"vehicle\.drag_linear"):
        load_quadrotor(drag_linear=[-0.1, 0.0, 0.0])


def test_the_velocity_filter_moves_the_fig10_result(tmp_path):
    """Fig. 10 (no noise): a slower velocity estimate (filter 0.16 s against 0.04 s) makes the
    Fig. 9(b) configuration recover faster and the high-frequency one slower (measured with
    noise, seed 0: time constants 2.9 -> 1.4 s and 3.6 -> 10.2 s), so which configuration
    "attenuates the payload error more quickly" depends on the inner loop the paper does not
    publish."""
    tau = {}
    for name in ("disturbance-fig9b", "disturbance-max-frequency"):
        for filt in (0.04, 0.16):
            sc = scenario_from_dict(
                {
                    **load_scenario(name).model_dump(),
                    "estimation": {"velocity_tau_s": filt},
                    "noise": {"position_m": 0.0, "attitude_rad": 0.0},
                }
            )
            res = run(sc, tmp_path / f"{name}{filt}", progress=False, duration=18.0)
            tau[name, filt] = res.summary.recoveries[0].time_constant_s
    assert tau["disturbance-fig9b", 0.16] < 0.7 * tau["disturbance-fig9b", 0.04], tau
    assert tau["disturbance-max-frequency", 0.16] > 1.5 * tau["disturbance-max-frequency", 0.04], (
        tau
    )


def test_avoidance_does_not_act_on_a_valid_configuration_at_rest():
    """Fig. 9(b) (clearance 0.90 m) and every configuration meeting the paper's d_min = 1 m feel no
    field at rest; robots closing in still do."""
    from aerotow.control import repulsion

    s = setup(load_scenario("hover"))
    assert not repulsion(s.targets, s.team.radii, velocities=np.zeros((3, 3))).any()
    q = np.array([[0.0, 0, 0], [1.0001, 0, 0], [0, 5, 0]])  # just above d_min
    assert not repulsion(q, np.full(3, 0.3), velocities=np.zeros((3, 3))).any()
    closing = np.array([[0.5, 0, 0], [-0.5, 0, 0], [0, 0, 0]])
    assert repulsion(q, np.full(3, 0.3), velocities=closing)[0, 0] < 0


# -- the paper's (13) ----------------------------------------------------------------------------


def test_paper_mapping_fails_for_fx_zero_and_fy_positive_at_all_but_three_yaws():
    """With F_x = 0 and F_y > 0 the paper's beta rule meets the tie atan(1) = pi/4 and picks the
    wrong pitch sign at 718 of 721 yaws in [-pi, pi] (all but 0 and +-pi), a thrust error of
    2 |F_y| |sin gamma|; F_x = 0 with F_y < 0, and F_y = 0 with F_x of either sign, are right."""
    yaws = np.linspace(-np.pi, np.pi, 721)
    for F, n_bad in (
        ((0.0, 0.4, 5.0), 718),
        ((0.0, 1.0, 4.0), 718),
        ((0.0, -0.4, 5.0), 0),
        ((0.4, 0.0, 5.0), 0),
        ((-0.4, 0.0, 5.0), 0),
        ((0.3, 0.4, 5.0), 0),
    ):
        Fb = np.broadcast_to(np.array(F), (len(yaws), 3))
        a, b, f = force_to_attitude_paper(Fb, yaws)
        err = np.linalg.norm(thrust_vector(a, b, yaws, f) - Fb, axis=1)
        bad = err > 1e-6
        assert bad.sum() == n_bad, F
        if n_bad:
            np.testing.assert_allclose(yaws[~bad], [-np.pi, 0.0, np.pi], atol=1e-12)
            # the pitch sign flips: the error is 2 |F_y| |sin gamma| at every yaw
            np.testing.assert_allclose(err, 2 * abs(F[1]) * np.abs(np.sin(yaws)), atol=1e-9)


@pytest.mark.parametrize(
    "overrides", [{}, {"attitude_bandwidth": 30.0}, {"drag_rotational": [0.01, 0.02, 0.0]}]
)
def test_tilt_delay_is_how_late_mujoco_tilts_behind_a_ramp(overrides):
    """QuadrotorParams.tilt_delay_s, (kv + d) / kp, against MuJoCo: a hinge of the vehicle's
    roll (pitch) inertia driven by the paper's attitude actuator (as ``sim.mjcf`` writes it) and
    the rotational drag as joint damping follows a commanded ramp that late once the start has
    decayed. ``aerotow plan``'s flights read their references this far ahead."""
    import mujoco

    from aerotow.vehicle.params import load_quadrotor

    v = load_quadrotor().with_overrides(**overrides)
    lags = []
    for k, lim in ((0, v.alpha_max), (1, v.beta_max)):
        xml = f"""<mujoco><option timestep="0.0002" integrator="implicitfast"/>
        <worldbody><body><joint name="h" type="hinge" axis="1 0 0"
            damping="{v.drag_rotational[k]:.12g}"/>
          <inertial pos="0 0 0" mass="1" diaginertia="{v.inertia[k]:.12g} 1 1"/></body>
        </worldbody><actuator><general joint="h" gainprm="{v.kp_att[k] * lim:.12g}"
            biastype="affine" biasprm="0 {-v.kp_att[k]:.12g} {-v.kv_att[k]:.12g}"/></actuator>
        </mujoco>"""
        m = mujoco.MjModel.from_xml_string(xml)
        d = mujoco.MjData(m)
        rate = 0.05  # rad/s of commanded tilt
        while d.time < 3.0:
            d.ctrl[0] = rate * d.time / lim
            mujoco.mj_step(m, d)
        lags.append((rate * d.time - d.qpos[0]) / rate)
    assert max(lags) == pytest.approx(v.tilt_delay_s, rel=2e-3), (lags, v.tilt_delay_s)
