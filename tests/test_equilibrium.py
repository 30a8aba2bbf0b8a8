"""Runs that start at rest start in equilibrium (cables pre-stretched by T l / EA, the payload
where the elastic statics put it, the hold's attitudes and integrators), a steady wind is
rejected by the integrators, and a team that cannot hold is stopped like a divergence."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from aerotow.cli.main import main
from aerotow.errors import AerotowError
from aerotow.model.pose import rotation_from_rotvec
from aerotow.sim import load_run, load_scenario, run
from aerotow.sim.mjcf import PhysicsConfig, build_model, cable_tensions, set_robot_state
from aerotow.sim.scenario import scenario_from_dict
from aerotow.sim.setup import setup
from aerotow.sim.watch import payload_lost as _away
from aerotow.statics import tensions_from_positions
from aerotow.statics.elastic import _balance, elastic_rest


def _tensions(log, n: int) -> np.ndarray:
    return log[[f"tension{i}" for i in range(n)]].to_numpy()


def test_elastic_rest_stiffness_is_the_derivative_of_the_imbalance():
    s = setup(load_scenario("hover"))
    r0 = s.pose.position + [0.003, 0.001, -0.006]
    R0 = rotation_from_rotvec([0.01, 0.02, 0.005]) @ s.pose.rotation
    res, _, _, _, J = _balance(s.team, s.targets, r0, R0)
    h, Jn = 1e-7, np.zeros((6, 6))
    for j in range(6):
        d = np.zeros(6)
        d[j] = h
        Jn[:, j] = (
            _balance(s.team, s.targets, r0 + d[:3], rotation_from_rotvec(d[3:]) @ R0)[0] - res
        ) / h
    np.testing.assert_allclose(J, Jn, atol=1e-4 * np.abs(J).max())


def test_elastic_rest_against_the_rigid_statics_and_a_long_settled_simulation():
    """The pre-stretched rest: tensions within 3% of the rigid statics (measured 0.2%), every
    cable longer by T l / EA; and a payload dropped from the rigid pose (cables at their natural
    length) onto robots held still settles, after 30 s, where ``elastic_rest`` puts it."""
    s = setup(load_scenario("hover"))
    team, q = s.team, s.targets
    rest = elastic_rest(team, q, s.schedule.segments[0].pose)
    np.testing.assert_allclose(rest.tensions, s.tensions, rtol=0.03)
    np.testing.assert_allclose(
        rest.stretch, rest.tensions * team.cable_lengths / team.cable_stiffness, rtol=1e-9
    )
    rigid = s.schedule.segments[0].pose
    assert 4e-3 < rigid.position[2] - rest.pose.position[2] < 6e-3  # about 5 mm lower
    # the rest balances the payload by the wrench matrix at the rest itself
    att = rest.pose.to_world(team.payload.attachments, team.payload.com)
    lam, res = tensions_from_positions(q, att, rest.pose.position, team.payload.mass, team.gravity)
    assert res < 1e-9
    np.testing.assert_allclose(lam, rest.tensions, rtol=1e-6)
    # independent route: MuJoCo, started the old way (rigid pose, every cable slack), settles
    model, ix = build_model(team, s.vehicle, q, rigid, PhysicsConfig(), robots_fixed=True)
    d = mujoco.MjData(model)
    set_robot_state(d, ix, q)
    mujoco.mj_step(model, d, nstep=20_000)
    p0, pos, ten = ix.payload_qpos, [], []
    for _ in range(1000):  # the mean over the last 10 s (a slow swing is left)
        mujoco.mj_step(model, d, nstep=10)
        pos.append(d.qpos[p0 : p0 + 3].copy())
        ten.append(cable_tensions(d, ix).copy())
    assert np.linalg.norm(np.mean(pos, axis=0) - rest.pose.position) < 5e-5
    np.testing.assert_allclose(np.mean(ten, axis=0), rest.tensions, rtol=2e-3)


def test_hover_starts_in_equilibrium(tmp_path):
    """The first logged tensions are within 3% of the statics, the peak over the first 2 s within
    1.05x (it was 1.76x at t = 0.06 s with cables created at their natural length)."""
    res = run(load_scenario("hover"), tmp_path, progress=False, duration=2.0)
    log, summary = load_run(tmp_path)
    lam = np.array(summary.statics_tensions_n)
    T = _tensions(log, 3)
    np.testing.assert_allclose(T[0], lam, rtol=0.03)
    assert T.max(axis=0).max() / lam.max() < 1.05
    assert summary.slack_events == 0 and summary.snap_events == 0
    # nothing moves at the start: the payload's first samples are at rest
    assert np.abs(log[["payload_vx", "payload_vy", "payload_vz"]].to_numpy()[:5]).max() < 5e-3
    assert res.summary.max_tension_n / lam.max() < 1.05


def test_free_oscillation_is_released_with_the_cables_stretched(tmp_path):
    """The payload released from its offset carries the rest tensions at once: the peak over the
    run is within 1.2x of the statics (1.84x before)."""
    run(load_scenario("free-oscillation"), tmp_path, progress=False, duration=5.0)
    log, summary = load_run(tmp_path)
    lam = np.array(summary.statics_tensions_n)
    T = _tensions(log, 3)
    np.testing.assert_allclose(T[0], lam, rtol=0.05)
    assert T.max() / lam.max() < 1.2
    assert summary.slack_events == 0


def test_a_steady_wind_is_rejected(tmp_path):
    """0.5 N on every robot along x for 40 s: the integrators take the payload back; its error over
    the last 5 s is within 2 cm (it was 0.30 m with the integrator off beyond i_zone)."""
    sc = load_scenario("hover").model_copy(update={"duration": 40.0})
    sc = sc.model_copy(update={"wind": sc.wind.model_copy(update={"force": [0.5, 0.0, 0.0]})})
    run(sc, tmp_path, progress=False)
    log, _ = load_run(tmp_path)
    late = log[log.t >= 35.0]
    err = np.linalg.norm(
        late[["payload_x", "payload_y", "payload_z"]].to_numpy()
        - late[["payload_ref_x", "payload_ref_y", "payload_ref_z"]].to_numpy(),
        axis=1,
    )
    assert err.mean() < 0.02 and err.max() < 0.03
    early = log[(log.t > 2.0) & (log.t < 4.0)]
    assert (early.payload_x - early.payload_ref_x).mean() > 0.05  # the wind did push it


def test_a_team_that_cannot_hold_is_stopped_like_a_divergence(tmp_path, capsys):
    """3 N per robot is more than the feedback may ask for (max_acc): the run stops when the
    payload is away_m from its reference, says so in ``diverged`` and one stderr line, and keeps
    the log; a payload outside the room's walls (through them, as a fast body can tunnel) is
    named as having left the room."""
    text = "duration: 15\nwind: {force: [3.0, 0, 0]}\n"
    (tmp_path / "gale.yaml").write_text(text)
    out = tmp_path / "cli"
    code = main(["simulate", str(tmp_path / "gale.yaml"), "--out", str(out), "--no-plot"])
    _, err = capsys.readouterr()
    assert code != 0 and err.count("\n") == 1 and "from its reference at t = " in err, err
    log, summary = load_run(out)
    assert "from its reference" in summary.diverged
    assert 0.5 < log.t.iloc[-1] < 5.0
    with pytest.raises(AerotowError, match="from its reference"):
        run(tmp_path / "gale.yaml", tmp_path / "api", progress=False)
    s = setup(scenario_from_dict({"room": {"min": [-3, -3, 0], "max": [3, 3, 4]}}))
    assert _away(s, 1.0, np.array([0.0, 0.0, 1.5])) is None
    assert "left the room at t = 1.00 s" in _away(s, 1.0, np.array([3.2, 0.0, 1.5]))
    assert "from its reference" in _away(s, 1.0, np.array([0.0, 2.5, 1.5]))


def test_hold_integrators_carry_the_believed_mismatch():
    """With a payload 20% heavier than the controller believes, the start's integrators hold the
    difference (the run starts at the closed loop's equilibrium, not with a drop)."""
    sc = scenario_from_dict({"mismatch": {"payload_mass_factor": 1 / 1.2}})
    s = setup(sc)
    extra = s.vehicle.mass * np.asarray(s.gains.ki) * s.initial_integral
    rest = elastic_rest(s.team, s.targets, s.schedule.segments[0].pose)
    np.testing.assert_allclose(extra + s.feedforward, rest.cable_forces, atol=1e-12)
    assert extra[:, 2].min() > 0.1  # about a sixth of each robot's share of the weight
