"""The MuJoCo simulator: statics against simulated tensions, linearisation against simulated
oscillation, slack cables, the force-to-attitude mapping, single-robot step response, logs."""

import json

import mujoco
import numpy as np
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aerotow.errors import AerotowError
from aerotow.sim.mjcf import (
    build_model,
    cable_tensions,
    cable_tensions_from_constraints,
    set_robot_state,
)
from aerotow.sim.runner import run
from aerotow.sim.scenario import load_scenario, scenario_from_dict
from aerotow.sim.setup import setup
from aerotow.statics import tensions_from_positions
from aerotow.statics.direct import equilibria
from aerotow.statics.stability import analyze
from aerotow.vehicle import (
    force_to_attitude,
    force_to_attitude_paper,
    load_quadrotor,
    thrust_vector,
)


def test_mapping_closed_form_and_paper_agree_on_random_forces():
    rng = np.random.default_rng(0)
    F = rng.normal(size=(10_000, 3)) * [3, 3, 1]
    F[:, 2] = np.abs(F[:, 2]) + 0.05
    yaw = rng.uniform(-np.pi, np.pi, 10_000)
    a, b, f = force_to_attitude(F, yaw)
    np.testing.assert_allclose(thrust_vector(a, b, yaw, f), F, atol=1e-12)
    a2, b2, f2 = force_to_attitude_paper(F, yaw)
    np.testing.assert_allclose(thrust_vector(a2, b2, yaw, f2), F, atol=1e-9)
    np.testing.assert_allclose(a2, a, atol=1e-9)
    np.testing.assert_allclose(b2, b, atol=1e-9)


def test_paper_mapping_singularities_are_as_documented():
    # F_x = 0 exactly: the paper's "otherwise" pitch branch has the wrong sign for this yaw
    F, yaw = np.array([[0.0, 0.4, 5.0]]), np.array([-2.0])
    a, b, f = force_to_attitude_paper(F, yaw)
    assert np.linalg.norm(thrust_vector(a, b, yaw, f) - F) > 0.5
    a, b, f = force_to_attitude(F, yaw)
    assert np.linalg.norm(thrust_vector(a, b, yaw, f) - F) < 1e-12


@settings(max_examples=200, deadline=None)
@given(
    fx=st.floats(-20, 20),
    fy=st.floats(-20, 20),
    fz=st.floats(0.01, 20),
    yaw=st.floats(-np.pi, np.pi),
)
def test_closed_form_mapping_property(fx, fy, fz, yaw):
    F = np.array([fx, fy, fz])
    a, b, f = force_to_attitude(F, yaw)
    assert abs(a) < np.pi / 2 and abs(b) < np.pi / 2
    np.testing.assert_allclose(
        thrust_vector(a, b, yaw, f), F, atol=1e-9 * max(1.0, np.abs(F).max())
    )


def test_static_tensions_match_statics_with_robots_held():
    """Robots held at the Fig. 9(b) configuration: after settling, tensions equal the statics of
    the simulated positions to 1e-4 relative; each cable is stretched by T l / EA (the elastic
    cables, EA = 200 N, sag 5 mm)."""
    sc = scenario_from_dict({"robots_fixed": True, "noise": {"position_m": 0, "attitude_rad": 0}})
    s = setup(sc)
    d = mujoco.MjData(s.model)
    set_robot_state(d, s.index, s.targets)
    mujoco.mj_forward(s.model, d)
    # the elastic cables sag 5 mm from the design pose, which sets the barely damped pendulum
    # modes swinging: damp the payload while it settles (damping leaves the rest unchanged),
    # then take the damping off again (this checks statics)
    v0 = s.index.payload_qvel
    s.model.dof_damping[v0 : v0 + 6] = 1.0
    mujoco.mj_step(s.model, d, nstep=6000)
    s.model.dof_damping[v0 : v0 + 6] = 0.0
    mujoco.mj_step(s.model, d, nstep=10)
    tens = cable_tensions(d, s.index)
    # the sensors and the constraint rows are two routes to the same forces
    np.testing.assert_allclose(
        tens, cable_tensions_from_constraints(s.model, d, s.index), atol=1e-12
    )
    r = d.qpos[:3]
    R = d.xmat[s.index.payload_body].reshape(3, 3)
    att = r + (s.team.payload.attachments - s.team.payload.com) @ R.T
    lam, _ = tensions_from_positions(s.targets, att, r, s.team.payload.mass, s.team.gravity)
    np.testing.assert_allclose(tens, lam, rtol=1e-4)
    # the 5 mm sag of the elastic cables moves the geometry, and the tensions by 0.2%; each cable
    # is stretched by T l / EA
    np.testing.assert_allclose(tens, s.tensions, rtol=3e-3)
    stretch = d.ten_length[s.index.tendon] - s.team.cable_lengths
    np.testing.assert_allclose(
        stretch, tens * s.team.cable_lengths / s.team.cable_stiffness, rtol=1e-3
    )
    assert np.abs(r - s.pose.position).max() < 1e-2


def test_hover_holds_the_design(tmp_path):
    """The whole stack (noise, 20 Hz commands): after settling, the mean tensions are within 1% of
    the statics of the mean simulated positions (instantaneous tensions also carry the small
    accelerations that 1 mm motion-capture noise causes), payload within 1 cm / 1 degree."""
    from scipy.spatial.transform import Rotation

    sc = load_scenario("hover")
    res = run(sc, tmp_path, progress=False, duration=8.0)
    log = pq.read_table(tmp_path / "log.parquet").to_pandas()
    late = log[log.t > 5.0]
    s = setup(sc)
    mean = late.mean()
    q = np.array([[mean[f"robot{i}_{c}"] for c in "xyz"] for i in range(3)])
    r = np.array([mean.payload_x, mean.payload_y, mean.payload_z])
    quat = late[["payload_qx", "payload_qy", "payload_qz", "payload_qw"]].to_numpy()
    R = Rotation.from_quat(quat).mean().as_matrix()
    att = r + (s.team.payload.attachments - s.team.payload.com) @ R.T
    lam, _ = tensions_from_positions(q, att, r, s.team.payload.mass, s.team.gravity)
    sim = np.array([mean[f"tension{i}"] for i in range(3)])
    np.testing.assert_allclose(sim, lam, rtol=0.01)
    pos = late[["payload_x", "payload_y", "payload_z"]].to_numpy()
    err = np.linalg.norm(pos - [0, 0, 1.5], axis=1)
    assert np.linalg.norm(pos.mean(axis=0) - [0, 0, 1.5]) < 0.01 and np.sqrt(np.mean(err**2)) < 0.01
    assert err.max() < 0.02
    assert res.summary.payload_orientation_error_rms_rad < np.radians(1)
    assert res.summary.slack_events == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    for key in (
        "sim_time_s",
        "wall_time_s",
        "real_time_factor",
        "payload_position_error_rms_m",
        "payload_orientation_error_rms_rad",
        "max_tension_n",
        "min_separation_m",
        "slack_events",
    ):
        assert key in summary


def test_free_oscillation_frequencies_match_the_stability_analysis(tmp_path):
    """Linearisation against simulation: modal coordinates of the logged pose oscillate at the
    natural frequencies of ``aerotow.statics.stability`` within 2%."""
    from scipy.spatial.transform import Rotation

    sc = load_scenario("free-oscillation")
    res = run(sc, tmp_path, progress=False)
    s = setup(sc)
    e = next(x for x in equilibria(s.team, s.targets, include_slack=False) if x.valid)
    stab = analyze(s.team, s.targets, e)
    log = pq.read_table(tmp_path / "log.parquet").to_pandas()
    r = log[["payload_x", "payload_y", "payload_z"]].to_numpy()
    q = log[["payload_qx", "payload_qy", "payload_qz", "payload_qw"]].to_numpy()
    rot = Rotation.from_quat(q) * Rotation.from_matrix(e.rotation).inv()
    disp = np.concatenate([r - e.position, rot.as_rotvec()], axis=1)
    M = np.zeros((6, 6))
    M[:3, :3] = s.team.payload.mass * np.eye(3)
    M[3:, 3:] = e.rotation @ s.team.payload.inertia @ e.rotation.T
    dt = log.t.iloc[1] - log.t.iloc[0]
    for k, f_pred in enumerate(stab.frequencies_hz):
        eta = disp @ M @ stab.modes[k]
        eta = (eta - eta.mean()) * np.hanning(len(eta))
        nfft = 64 * len(eta)
        spec = np.abs(np.fft.rfft(eta, nfft))
        freq = np.fft.rfftfreq(nfft, dt)
        f_sim = freq[np.argmax(spec[1:]) + 1]
        assert f_sim == pytest.approx(f_pred, rel=0.02), (k, f_sim, f_pred)
        # the run's own report (aerotow.sim.modes) finds the same numbers
        report = res.summary.natural_frequencies_hz
        assert report.measured[k] == pytest.approx(f_sim, rel=1e-9)
        assert report.predicted[k] == pytest.approx(f_pred, rel=1e-12)


def test_mujoco_linearisation_agrees_with_the_stability_analysis():
    """A third route to the natural frequencies: MuJoCo's own finite-difference linearisation of
    one step (mjd_transitionFD) at the rest, robots held. The three slowest oscillatory
    eigenvalues of the step map are the stability module's frequencies (the soft cable
    constraints add faster modes). The analysis has rigid rods: the cables here are the stiff
    constraint (solref 5 ms) and drag is off; tests/test_fidelity.py measures what the elastic
    cables and drag change."""
    from aerotow.sim.mjcf import PhysicsConfig

    sc = scenario_from_dict({"robots_fixed": True, "noise": {"position_m": 0, "attitude_rad": 0}})
    s = setup(sc)
    rigid = PhysicsConfig(cable_solref=(0.005, 1.0), cable_solimp=(0.95, 0.99, 0.001), drag=False)
    m, _ = build_model(s.team, s.vehicle, s.targets, s.pose, rigid, robots_fixed=True)
    d = mujoco.MjData(m)
    set_robot_state(d, s.index, s.targets)
    for _ in range(10):  # settle onto the rest of the simulated (slightly elastic) cables
        mujoco.mj_step(m, d, nstep=1000)
        d.qvel[:] = 0.0
    A = np.zeros((2 * m.nv + m.na, 2 * m.nv + m.na))
    mujoco.mjd_transitionFD(m, d, 1e-6, True, A, None, None, None)
    rates = np.log(np.linalg.eigvals(A).astype(complex)) / m.opt.timestep
    f = np.unique(np.round(np.abs(rates.imag) / (2 * np.pi), 9))
    f = f[f > 1e-3][:3]
    e = next(x for x in equilibria(s.team, s.targets, include_slack=False) if x.valid)
    np.testing.assert_allclose(f, analyze(s.team, s.targets, e).frequencies_hz, rtol=1e-3)


def test_slack_cable_carries_no_tension_and_snap_is_finite():
    """A cable released slack carries exactly zero force; when the payload falls onto it, the
    snap is finite and logged."""
    sc = scenario_from_dict(
        {
            "robots_fixed": True,
            "payload_offset": [0, 0, 0.0, 0, 0, 0],
            "noise": {"position_m": 0, "attitude_rad": 0},
        }
    )
    s = setup(sc)
    d = mujoco.MjData(s.model)
    set_robot_state(d, s.index, s.targets)
    d.qpos[2] += 0.2  # lift the payload 20 cm: every cable slack
    mujoco.mj_forward(s.model, d)
    peak, slack_seen = 0.0, False
    for _ in range(800):
        mujoco.mj_step(s.model, d)
        tens = cable_tensions(d, s.index)
        np.testing.assert_allclose(
            tens, cable_tensions_from_constraints(s.model, d, s.index), atol=1e-12
        )
        length = d.ten_length[s.index.tendon]
        slack = length < s.team.cable_lengths - 1e-6
        if slack.all():
            slack_seen = True
            assert np.all(tens[slack] == 0.0)
        peak = max(peak, tens.max())
    assert slack_seen
    assert np.isfinite(peak) and peak > s.team.weight / 3  # the snap exceeds the static load
    assert peak < 1e4


def test_single_robot_step_time_constant():
    """One robot, no cable: a 1 m step in x with the default gains (kp = 3 1/s^2, kd = 3 1/s,
    20 Hz commands) reaches 63% of the step in about 1.1 s, the paper's closed-loop ~1 s."""
    from aerotow.control import ControllerState, PIDGains, Reference, position_control
    from aerotow.model import Pose, paper_team

    team = paper_team()
    v = load_quadrotor()
    q = np.array([[0.0, 0.0, 1.0], [5.0, 0.0, 1.0], [0.0, 5.0, 1.0]])
    model, ix = build_model(team, v, q, Pose.from_euler([0, 0, 0.05], 0, 0, 0))
    # cut the cables: this robot flies alone
    model.tendon_range[:, 1] = 100.0
    d = mujoco.MjData(model)
    set_robot_state(d, ix, q)
    target = q + [1.0, 0.0, 0.0]
    start = mujoco.MjData(model)
    mujoco.mj_copyData(start, model, d)

    def step_response(integrate_until: float) -> tuple[np.ndarray, np.ndarray]:
        mujoco.mj_copyData(d, model, start)
        state = ControllerState(np.zeros((3, 3)))
        xs, ts = [], []
        for k in range(int(10.0 / 0.05)):
            pos = d.qpos[ix.robot_qpos][:, :3]
            vel = d.qvel[ix.robot_qvel][:, :3]
            yaw = d.qpos[ix.robot_qpos][:, 3]
            nu, state, _ = position_control(
                v, PIDGains(), state, pos, vel, yaw, Reference(target), dt=0.05,
                gravity=team.gravity, integrate=k * 0.05 >= integrate_until,
            )  # fmt: skip
            d.ctrl[:] = nu.ravel()
            mujoco.mj_step(model, d, nstep=50)
            xs.append(d.qpos[ix.robot_qpos[0, 0]])
            ts.append((k + 1) * 0.05)
        return np.array(xs), np.array(ts)

    # the integrators frozen while the robot moves (as a run freezes them while its reference
    # moves): no wind-up, overshoot below 5%
    xs, ts = step_response(3.0)
    t63 = ts[int(np.argmax(xs >= 0.632))]
    assert 0.4 < t63 < 1.5
    assert xs.max() < 1.05
    assert abs(xs[-1] - 1.0) < 0.02
    # integrating through the raw 1 m step (unsaturated: kp e = 3 < max_acc): the integrators
    # take the error clamped to i_rate = 0.15 m, so the approach winds them up little (measured
    # 5.3% overshoot; 16% with the whole error integrated)
    xs_raw, _ = step_response(0.0)
    assert xs_raw.max() < 1.08 and abs(xs_raw[-1] - 1.0) < 0.02


def test_slack_and_snap_events_are_logged(tmp_path):
    """A payload dropped 20 cm onto its cables (robots held): the run logs the snap taut."""
    sc = scenario_from_dict(
        {
            "name": "drop",
            "robots_fixed": True,
            "payload_offset": [0, 0, 0.2, 0, 0, 0],
            "noise": {"position_m": 0, "attitude_rad": 0},
            "duration": 1.5,
        }
    )
    res = run(sc, tmp_path, progress=False)
    assert res.summary.snap_events >= 3 and res.summary.snaps[0].t < 0.5
    log = pq.read_table(tmp_path / "log.parquet").to_pandas()
    assert (log.loc[log.t < 0.1, ["tension0", "tension1", "tension2"]].to_numpy() == 0).all()
    assert np.isfinite(res.summary.max_tension_n) and res.summary.max_tension_n < 1e4


def test_runs_are_deterministic(tmp_path):
    a = run(load_scenario("hover"), tmp_path / "a", progress=False, duration=1.0)
    b = run(load_scenario("hover"), tmp_path / "b", progress=False, duration=1.0)
    la = pq.read_table(a.log_path).to_pandas()
    lb = pq.read_table(b.log_path).to_pandas()
    assert la.equals(lb)
    c = run(load_scenario("hover"), tmp_path / "c", progress=False, duration=1.0, seed=5)
    assert not la.equals(pq.read_table(c.log_path).to_pandas())


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        ({"rates": {"mocap_hz": -1}}, "rates.mocap_hz"),
        ({"faults": [{"robot": 0, "start": 2, "end": 1}]}, "faults.0"),
        ({"duration": "long"}, "duration"),
        ({"speed": 3}, "speed"),
        ({"configuration": {"normalized": None}}, "configuration"),
        ({"vehicle": {"f_max": -1}}, "vehicle.f_max"),
        ({"physics": {"timestep": 0.003}}, "rates.mocap_hz: 0.01 s is not a whole number"),
        ({"rates": {"latency_s": 0.0125}}, "rates.latency_s"),
    ],
)
def test_bad_scenarios_name_the_field(data, needle):
    with pytest.raises(AerotowError, match=needle):
        setup(scenario_from_dict(data))


def test_two_millisecond_steps_give_the_same_hover():
    """The faster setting documented in the README: with a 2 ms step (half the physics work) the
    hover with the whole stack and the same seed ends where the 1 ms run does."""
    res = {}
    for dt in (0.001, 0.002):
        sc = scenario_from_dict({"physics": {"timestep": dt}})
        res[dt] = run(sc, None, progress=False, duration=4.0).summary
    a, b = res[0.001], res[0.002]
    assert b.payload_position_error_rms_m == pytest.approx(a.payload_position_error_rms_m, rel=0.02)
    assert b.payload_orientation_error_rms_rad == pytest.approx(
        a.payload_orientation_error_rms_rad, rel=0.02
    )
    assert b.max_tension_n == pytest.approx(a.max_tension_n, rel=0.01)


def test_interrupted_run_keeps_the_log(tmp_path, monkeypatch):
    # the command link steps the physics (aerotow.sim.link): MuJoCo's own function is replaced
    import mujoco

    calls = {"n": 0}
    real = mujoco.mj_step

    def stop_after_a_while(m, d, nstep=1):
        calls["n"] += 1
        if calls["n"] > 300:
            raise KeyboardInterrupt
        return real(m, d, nstep=nstep)

    monkeypatch.setattr(mujoco, "mj_step", stop_after_a_while)
    with pytest.raises(KeyboardInterrupt):
        run(load_scenario("hover"), tmp_path, progress=False, duration=5.0)
    log = pq.read_table(tmp_path / "log.parquet").to_pandas()
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["interrupted"] and 0 < len(log) == summary["log_rows"] < 501
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def _late_payload_error(res_dir, after):
    log = pq.read_table(res_dir / "log.parquet").to_pandas()
    late = log[log.t > after]
    pos = late[["payload_x", "payload_y", "payload_z"]].to_numpy()
    return np.linalg.norm(pos.mean(axis=0) - [0, 0, 1.5]), log


def test_push_on_the_payload_moves_it_and_the_team_recovers(tmp_path):
    sc = scenario_from_dict(
        {
            "name": "push",
            "duration": 12.0,
            "disturbances": [{"time": 2.0, "duration": 0.1, "force": [3.0, 0.0, 0.0]}],
        }
    )
    run(sc, tmp_path, progress=False)
    err, log = _late_payload_error(tmp_path, 9.0)
    before = log[(log.t > 1.5) & (log.t < 2.0)].payload_vx.abs().max()
    after = log[(log.t > 2.05) & (log.t < 2.3)].payload_vx.max()
    assert after > 0.5 and after > 10 * before  # impulse 0.3 N s on 0.25 kg: about 1 m/s at first
    assert err < 0.01


def test_wind_latency_mismatch_and_degraded_thrust_are_rejected(tmp_path):
    """Constant wind on the robots, 50 ms command latency, a payload 20% heavier than the controller
    believes and one robot at 70% thrust for 1 s: the integrators bring the payload back."""
    sc = scenario_from_dict(
        {
            "name": "stress",
            "duration": 20.0,
            "wind": {"force": [0.3, -0.2, 0.0], "gust_std": 0.05, "gust_tau": 0.5},
            "rates": {"latency_s": 0.05},
            "mismatch": {"payload_mass_factor": 1 / 1.2},
            "faults": [{"robot": 2, "start": 3.0, "end": 4.0, "thrust_scale": 0.7}],
        }
    )
    res = run(sc, tmp_path, progress=False)
    err, log = _late_payload_error(tmp_path, 15.0)
    assert err < 0.02
    dip = log[(log.t > 3.0) & (log.t < 5.0)].payload_z.min()
    assert dip < 1.5 - 0.02  # the degraded robot sags first
    assert res.summary.min_separation_m > 1.0
    # the believed (lighter) feedforward is below what the cables really carry
    s = setup(sc)
    assert np.all(np.linalg.norm(s.feedforward, axis=1) < s.tensions)


def test_lift_from_the_ground(tmp_path):
    """Payload on the ground, robots landed, cables slack: the robots rise to just below taut, then
    slowly; the pick-up snap stays bounded (below twice the hover tension), the payload leaves the
    ground once and never drops back, and it holds at 1.5 m."""
    res = run(load_scenario("lift-from-ground"), tmp_path, progress=False)
    log = pq.read_table(tmp_path / "log.parquet").to_pandas()
    tens = log[["tension0", "tension1", "tension2"]]
    assert log.payload_z.iloc[0] < 0.05 and (tens[log.t < 1.0] == 0).all().all()
    off = int(np.argmax(log.payload_z.to_numpy() > 0.05))
    assert (log.payload_z.iloc[off:] > 0.03).all()
    assert abs(log.payload_z.iloc[-100:].mean() - 1.5) < 0.02
    assert res.summary.snap_events >= 3
    assert res.summary.max_tension_n < 2.0 * max(res.summary.statics_tensions_n) + 0.3


def test_pose_sequence_reaches_every_pose(tmp_path):
    """Figs. 7-8: every hold within 5 cm and 5 degrees (measured: under 1.2 cm and 0.7 degrees), no
    pair of robots closer than 2R, holds below the tension bound m g / 2."""
    res = run(load_scenario("pose-sequence"), tmp_path, progress=False)
    holds = res.summary.holds
    assert len(holds) == 5
    for h in holds:
        assert h.payload_position_error_m < 0.05
        assert h.payload_orientation_error_rad < np.radians(5)
        assert h.max_tension_n <= 0.5 * 0.25 * 9.81
    assert res.summary.min_separation_m > 2 * 0.3


def test_lift_failure_recovers_with_the_papers_time_constant(tmp_path):
    """Fig. 6: after robot 1's 0.3 s power loss the payload returns within 5 cm; the fitted time
    constant is within the paper's 1-1.5 s (measured 1.28 s)."""
    res = run(load_scenario("lift-failure"), tmp_path, progress=False)
    (rec,) = res.summary.recoveries
    assert rec.returned_within_5cm and rec.within_5cm_after_s < 5.0
    assert rec.peak_error_m > 0.1
    assert 0.8 < rec.time_constant_s < 2.0


def test_recovery_fit_on_a_known_decay():
    from aerotow.sim.metrics import recovery

    t = np.arange(0, 20, 0.01)
    err = 0.002 + np.where(
        t < 5, 0.0, 0.3 * np.exp(-(t - 5) / 1.3) * (1 + 0.3 * np.cos(2 * np.pi * 0.6 * (t - 5)))
    )
    rec = recovery(t, err, 5.0)
    assert rec["time_constant_s"] == pytest.approx(1.3, rel=0.1)
    assert rec["peak_error_m"] == pytest.approx(0.002 + 0.39, rel=0.01)


def test_potential_field_keeps_crossing_robots_apart():
    """Two robots ordered to swap places head-on (cables cut): the potential field keeps them more
    than 2R apart and both arrive; without it they would pass through each other."""
    from aerotow.control import ControllerState, PIDGains, Reference, position_control, repulsion
    from aerotow.model import Pose, paper_team

    team = paper_team()
    v = load_quadrotor()
    q = np.array([[-1.5, 0.0, 1.5], [1.5, 0.0, 1.5], [0.0, 4.0, 1.5]])
    goal = q[[1, 0, 2]] + [
        [0, 0.15, 0],
        [0, -0.15, 0],
        [0, 0, 0],
    ]  # paths 30 cm apart: they would touch
    seps = {}
    for use in (True, False):
        model, ix = build_model(team, v, q, Pose.from_euler([0, 6, 0.05], 0, 0, 0))
        model.tendon_range[:, 1] = 100.0
        d = mujoco.MjData(model)
        set_robot_state(d, ix, q)
        st = ControllerState(np.zeros((3, 3)))
        sep = np.inf
        for _ in range(int(16 / 0.05)):
            pos = d.qpos[ix.robot_qpos][:, :3]
            vel = d.qvel[ix.robot_qvel][:, :3]
            extra = repulsion(pos, team.radii, velocities=vel) if use else None
            nu, st, _ = position_control(
                v,
                PIDGains(),
                st,
                pos,
                vel,
                d.qpos[ix.robot_qpos][:, 3],
                Reference(goal),
                dt=0.05,
                gravity=team.gravity,
                extra_acceleration=extra,
            )
            d.ctrl[:] = nu.ravel()
            for _ in range(5):
                mujoco.mj_step(model, d, nstep=10)
                p = d.qpos[ix.robot_qpos][:, :3]
                sep = min(sep, float(np.linalg.norm(p[0] - p[1])))
        seps[use] = sep
        if use:
            assert np.linalg.norm(d.qpos[ix.robot_qpos][:2, :3] - goal[:2], axis=1).max() < 0.1
    assert seps[True] > 2 * 0.3
    assert seps[False] < 2 * 0.3


def test_configuration_choice_maximises_the_smallest_frequency():
    from aerotow.model import Pose, paper_team
    from aerotow.plan import choose_configuration, design_frequencies
    from aerotow.statics import Limits, classify_points

    team = paper_team()
    pose = Pose.from_euler([0, 0, 1.5], 0, 0, 0)
    limits = Limits.fig9(team)
    c = choose_configuration(team, pose, limits)
    from aerotow.statics import min_separation

    assert np.all(
        c.tensions <= limits.lambda_max * (1 + 1e-9)
    )  # the optimum sits on the tension bound
    assert min_separation(c.robots) > limits.d_min
    assert c.unique
    base = design_frequencies(team, pose, np.array([-0.2724, -0.3054, -0.3054]))[0]
    assert c.frequencies_hz.min() > 1.5 * base.min()
    # no random valid configuration does better (independent route: random search)
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1.5, 1.5, (4000, 3))
    ok = pts[classify_points(team, pose, pts, limits)]
    best_random = max(design_frequencies(team, pose, p)[0].min() for p in ok[:400])
    assert c.frequencies_hz.min() >= best_random - 1e-6
    # the built-in disturbance scenario uses this configuration
    sc = load_scenario("disturbance-max-frequency")
    np.testing.assert_allclose(sc.configuration.normalized, c.normalized, atol=2e-3)


def test_disturbance_in_both_configurations(tmp_path):
    """Fig. 10: the same push in the Fig. 9(b) and the maximum-frequency configurations. Both
    recover within 5 cm; the stiffer configuration halves the peak error (measured: 0.16 vs 0.29 m)
    but, unlike the paper's experiment, takes longer to settle within 1 cm (12.7 vs 6.7 s)."""
    recs = {}
    for name in ("disturbance-fig9b", "disturbance-max-frequency"):
        res = run(load_scenario(name), tmp_path / name, progress=False)
        (recs[name],) = res.summary.recoveries
        assert recs[name].returned_within_5cm
    assert (
        recs["disturbance-max-frequency"].peak_error_m
        < 0.7 * recs["disturbance-fig9b"].peak_error_m
    )


def test_payload_aware_mode_damps_the_swing():
    """Beyond the paper: an outer loop on the measured payload velocity (relative to its commanded
    motion) shifts the robots' setpoints; same push, same seed: it settles within 1 cm much sooner
    (measured 2.9 s against 6.7 s) without raising the peak error or tension much."""
    from aerotow.sim.experiments import compare_modes

    cmp = compare_modes(load_scenario("disturbance-fig9b"))
    paper, aware = cmp["configuration_only"], cmp["payload_aware"]
    assert aware.within_1cm_after_s < 0.6 * paper.within_1cm_after_s
    assert aware.time_constant_s < paper.time_constant_s
    assert aware.peak_error_m < 1.1 * paper.peak_error_m
    assert aware.max_tension_n < 1.1 * paper.max_tension_n


@pytest.mark.parametrize(
    "name", __import__("aerotow.sim.scenario", fromlist=["builtin_names"]).builtin_names()
)
def test_every_builtin_scenario_is_deterministic(tmp_path, name):
    """Two runs with the same seed give identical logs (shortened to 3 s)."""
    a = run(load_scenario(name), tmp_path / "a", progress=False, duration=3.0)
    b = run(load_scenario(name), tmp_path / "b", progress=False, duration=3.0)
    assert pq.read_table(a.log_path).to_pandas().equals(pq.read_table(b.log_path).to_pandas())


def test_pose_sequence_sets_the_payload_down_and_lands(tmp_path):
    res = run(load_scenario("pose-sequence"), tmp_path, progress=False)
    log = pq.read_table(tmp_path / "log.parquet").to_pandas()
    end = log[log.t > log.t.iloc[-1] - 1.0]
    assert (end.payload_z < 0.03).all()
    assert all(
        (end[f"robot{i}_z"] < 0.05).all() and (end[f"robot{i}_nu4"] == 0).all() for i in range(3)
    )
    assert (end[["tension0", "tension1", "tension2"]] == 0).all().all()
    assert res.summary.min_separation_m > 0.6


def test_four_robot_team_lifts_and_holds(tmp_path):
    """General n: the square plate on four splayed cables, from the ground (examples/square-hover.yaml)."""
    from .conftest import EXAMPLES

    sc = load_scenario(str(EXAMPLES / "square-hover.yaml"))
    res = run(sc, tmp_path, progress=False, duration=28.0)
    (hold,) = res.summary.holds
    assert hold.payload_position_error_m < 0.02
    assert hold.payload_orientation_error_rad < np.radians(2)
    assert hold.max_tension_n < 1.15 * max(res.summary.statics_tensions_n)
    log = pq.read_table(tmp_path / "log.parquet").to_pandas()
    assert {"tension3", "robot3_nu4"} <= set(log.columns)


def test_motor_lag_delays_the_thrust():
    """vehicle.motor_tau: the thrust follows a step of nu4 as 1 - exp(-t/tau)."""
    from aerotow.model import Pose, paper_team

    team = paper_team()
    v = load_quadrotor(motor_tau=0.05)
    q = np.array([[0.0, 0.0, 1.0], [5.0, 0.0, 1.0], [0.0, 5.0, 1.0]])
    model, ix = build_model(team, v, q, Pose.from_euler([0, 0, 0.05], 0, 0, 0))
    model.tendon_range[:, 1] = 100.0
    d = mujoco.MjData(model)
    set_robot_state(d, ix, q)
    d.ctrl[3] = 0.5
    mujoco.mj_step(model, d, nstep=50)  # t = 0.05 s = tau
    thrust = d.actuator_force[3] * v.f_max  # the actuator's scalar force times its gear f_max
    assert thrust == pytest.approx(0.5 * v.f_max * (1 - np.exp(-1)), rel=0.03)
    with pytest.raises(AerotowError, match="motor_tau"):
        load_quadrotor(motor_tau=-1)


def test_lockstep_batch_matches_a_single_run_and_keeps_environments_apart(tmp_path):
    """run_batch against runner.run: without noise every environment ends where the single run
    does (rollouts restart the solver without its warm start: agreement to 1e-8 m, not bits);
    with noise the environments differ and all hold the design."""
    from aerotow.sim.batch import run_batch

    quiet = scenario_from_dict({"noise": {"position_m": 0, "attitude_rad": 0}})
    b = run_batch(quiet, 3, 2.0)
    run(quiet, tmp_path, progress=False, duration=2.0)
    last = pq.read_table(tmp_path / "log.parquet").to_pandas().iloc[-1]
    assert last.t == pytest.approx(2.0)
    single = np.array([last.payload_x, last.payload_y, last.payload_z])
    np.testing.assert_allclose(b.payload_positions, np.tile(single, (3, 1)), atol=1e-8)
    assert b.payload_positions.shape == (3, 3) and b.n_env == 3
    assert b.sim_time_s == pytest.approx(2.0) and b.robot_steps_per_s == pytest.approx(
        3 * b.env_steps_per_s
    )
    assert b.to_dict()["payload_positions"] == b.payload_positions.tolist()
    noisy = run_batch(load_scenario("hover"), 4, 2.0, seed=1)
    p = noisy.payload_positions
    assert len(np.unique(p[:, 0])) == 4
    assert np.abs(p - [0.0, 0.0, 1.5]).max() < 0.02
    assert noisy.robot_steps_per_s > 0 and noisy.sim_time_s == pytest.approx(2.0)


def test_lockstep_batch_refuses_what_it_does_not_simulate():
    from aerotow.sim.batch import run_batch

    for data, field in (
        ({"faults": [{"robot": 0, "start": 1, "end": 2}]}, "faults"),
        ({"wind": {"gust_std": 0.1}}, "wind"),
        ({"rates": {"latency_s": 0.02}}, "rates.latency_s"),
        ({"rates": {"command_hz": 40}}, "rates.command_hz"),
        ({"start": "ground"}, "start"),
        ({"control": {"payload_aware": {"enabled": True}}}, "control.payload_aware"),
    ):
        with pytest.raises(AerotowError, match=f"^{field}.*campaign"):
            run_batch(scenario_from_dict(data), 2, 1.0)
    with pytest.raises(AerotowError, match="n_env = 0"):
        run_batch(load_scenario("hover"), 0, 1.0)


def test_skipping_far_ground_contacts_changes_nothing(tmp_path):
    """physics.skip_far_contacts (default) against MuJoCo's contact work at every step, over a
    run that takes off from the ground, flies and lands: the logs are identical to the bit."""
    base = load_scenario("pose-sequence")
    logs = []
    for skip in (True, False):
        physics = base.physics.model_copy(update={"skip_far_contacts": skip})
        res = run(
            base.model_copy(update={"physics": physics}), tmp_path / str(skip), progress=False
        )
        logs.append(pq.read_table(res.log_path).to_pandas())
    assert logs[0].equals(logs[1])
    z = logs[0][[f"robot{i}_z" for i in range(3)]].to_numpy()
    assert z[0].max() < 0.05 and z[-1].max() < 0.05 and z.max() > 1.5  # landed at both ends
