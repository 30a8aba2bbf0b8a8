"""The event loop's parts on real MuJoCo models: the command link (latency, queue order, faults,
motors off), the contact gate, the divergence watch and the run's end status, each against what
the loop does with them (stepping by hand, the same steps, bit for bit)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from aerotow.sim.disturbances import Disturbances, Fault
from aerotow.sim.gate import ContactGate
from aerotow.sim.index import ContactKind
from aerotow.sim.link import CommandLink
from aerotow.sim.loop import COMMAND, EDGE, LOG, MOCAP, RunEnd, event_loop, event_steps
from aerotow.sim.scenario import RateSteps, load_scenario, scenario_from_dict
from aerotow.sim.setup import setup, start_state


@pytest.fixture(scope="module")
def hover():
    return setup(load_scenario("hover"))


def _fresh(s):
    d = mujoco.MjData(s.model)
    nu, _ = start_state(s, d)
    return d, nu


def _commands(nu, k):
    """Distinct commands near the hover inputs (the thrust raised a little, more each time)."""
    out = nu.copy()
    out[:, 3] += 0.01 * (k + 1)
    return out


def test_a_command_lands_after_its_latency_at_its_own_step(hover):
    """Sent at step 10 with 7 steps of latency: nothing changes before step 17; advancing to
    step 30 applies it at step 17 exactly (the state is bit-identical to stepping 17, setting the
    inputs, stepping 13)."""
    s = hover
    d, nu = _fresh(s)
    link = CommandLink(s.model, d, Disturbances(), 7, nu)
    k = link.advance(10)
    cmd = _commands(nu, 0)
    link.send(k, k * 1e-3, cmd)
    assert len(link.pending) == 1 and np.array_equal(d.ctrl, nu.ravel())
    k = link.advance(16)
    assert k == 16 and np.array_equal(d.ctrl, nu.ravel())  # not yet
    k = link.advance(30)
    assert k == 30 and not link.pending and np.array_equal(d.ctrl, cmd.ravel())

    ref, _ = _fresh(s)
    mujoco.mj_step(s.model, ref, nstep=17)
    ref.ctrl[:] = cmd.ravel()
    mujoco.mj_step(s.model, ref, nstep=13)
    assert np.array_equal(ref.qpos, d.qpos) and np.array_equal(ref.qvel, d.qvel)


def test_commands_in_flight_land_in_the_order_they_were_sent(hover):
    """Three commands sent 5 steps apart with 12 steps of latency: first in, first out, each
    applied at its own step (checked between them), the last one held."""
    s = hover
    d, nu = _fresh(s)
    link = CommandLink(s.model, d, Disturbances(), 12, nu)
    sent, k = [], 0
    for j in range(3):
        k = link.advance(5 * (j + 1))
        sent.append(_commands(nu, j))
        link.send(k, k * 1e-3, sent[-1])
    assert [due for due, _ in link.pending] == [17, 22, 27]
    for j, due in enumerate([17, 22, 27]):
        k = link.advance(due)
        assert np.array_equal(d.ctrl, sent[j].ravel())
        assert [x for x, _ in link.pending] == [17, 22, 27][j + 1 :]
    k = link.advance(60)
    assert np.array_equal(d.ctrl, sent[-1].ravel()) and np.array_equal(link.nu, sent[-1])


def test_without_latency_a_command_applies_at_once(hover):
    s = hover
    d, nu = _fresh(s)
    link = CommandLink(s.model, d, Disturbances(), 0, nu)
    cmd = _commands(nu, 3)
    link.send(0, 0.0, cmd)
    assert not link.pending and np.array_equal(d.ctrl, cmd.ravel())


def test_faults_act_at_the_motors_and_their_edges_reapply_the_held_command(hover):
    """Robot 1 at half thrust from 0.02 to 0.04 s: a command applied inside the fault has its
    thrust halved (the command held stays whole), the fault's end restores it."""
    s = hover
    d, nu = _fresh(s)
    faults = Disturbances(faults=(Fault(robot=1, start=0.02, end=0.04, thrust_scale=0.5),))
    link = CommandLink(s.model, d, faults, 0, nu)
    k = link.advance(20)
    link.fault_edge(k * 1e-3)  # the fault starts
    ctrl = d.ctrl.reshape(3, 4)
    assert ctrl[1, 3] == 0.5 * nu[1, 3] and np.array_equal(ctrl[[0, 2]], nu[[0, 2]])
    cmd = _commands(nu, 1)
    k = link.advance(25)
    link.send(k, k * 1e-3, cmd)
    assert d.ctrl.reshape(3, 4)[1, 3] == 0.5 * cmd[1, 3] and np.array_equal(link.nu, cmd)
    link.advance(40)
    link.fault_edge(0.04)  # it ends: the held command whole again
    assert np.array_equal(d.ctrl, cmd.ravel())


def test_motors_off_drop_the_commands_in_flight(hover):
    s = hover
    d, nu = _fresh(s)
    link = CommandLink(s.model, d, Disturbances(), 10, nu)
    link.send(0, 0.0, _commands(nu, 0))
    link.cut()
    assert not link.pending and not d.ctrl.any() and not link.nu.any()
    link.advance(20)
    assert not d.ctrl.any()


def test_robots_held_still_get_nothing_from_the_link():
    s = setup(load_scenario("free-oscillation"))
    assert s.index.fixed and s.model.nu == 0
    d = mujoco.MjData(s.model)
    link = CommandLink(s.model, d, Disturbances(), 0, np.zeros((3, 4)), flying=False)
    link.send(0, 0.0, np.ones((3, 4)))  # nothing to write to: no error, nothing applied
    assert link.advance(5) == 5 and d.time == pytest.approx(0.005)


def test_event_steps_flag_every_period_and_the_edges():
    at, what = event_steps(100, RateSteps(mocap=10, command=50, log=20, latency=0), [0.033], 1e-3)
    assert at == [0, 10, 20, 30, 33, 40, 50, 60, 70, 80, 90, 100]
    flags = dict(zip(at, what, strict=True))
    assert flags[0] == MOCAP | LOG | COMMAND and flags[33] == EDGE and flags[50] == MOCAP | COMMAND
    assert flags[100] == MOCAP | LOG | COMMAND and flags[90] == MOCAP


def test_the_contact_gate_switches_contacts_by_distance_and_restores_the_flag(hover):
    """Hovering 1.5 m up, nothing can touch within a sample: contacts off. The same model with
    the team lowered until the payload's feet reach the ground: contacts on. Leaving the gate
    puts the model's flag back."""
    s = hover
    m = s.model
    d, _ = _fresh(s)
    bit = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    flags = int(m.opt.disableflags)
    with ContactGate(m, d, True, None, 0.01) as gate:
        gate.update()
        assert not gate.on and m.opt.disableflags & bit
        low = d.xpos[s.index.payload_body, 2] - d.geom_xpos[1:4, 2].min()  # feet below the com
        drop = d.qpos[s.index.payload_qpos + 2] - low - 0.005
        d.qpos[s.index.payload_qpos + 2] -= drop
        d.qpos[s.index.robot_qpos[:, 2]] -= drop
        mujoco.mj_forward(m, d)
        gate.update()
        assert gate.on and not m.opt.disableflags & bit
        assert gate.obstacle_contacts is None
    assert int(m.opt.disableflags) == flags
    off = ContactGate(m, d, False, None, 0.01)
    off.update()
    assert off.on and not off.gated


def test_the_gated_loop_is_the_loop_with_contacts_always_on(tmp_path):
    """A pick-up from the ground (contacts on, then off in the air) and a box next to the path:
    the run with the gate and without it log the same bits; the gate counts the same box
    contacts as the ungated loop (7 samples here)."""
    import pyarrow.parquet as pq

    from aerotow.sim.runner import run

    base = load_scenario("lift-from-ground").model_copy(update={"duration": 4.0})
    base = base.model_copy(
        update={"obstacles": scenario_from_dict({"obstacles": [{"center": [0.9, 0.0, 0.3],
                 "size": [0.2, 2.0, 0.6]}]}).obstacles}
    )  # fmt: skip
    logs, counts = [], []
    for skip in (True, False):
        sc = base.model_copy(
            update={"physics": base.physics.model_copy(update={"skip_far_contacts": skip})}
        )
        res = run(sc, tmp_path / str(skip), progress=False)
        logs.append(pq.read_table(res.log_path).to_pandas())
        counts.append(res.summary.obstacle_contact_samples)
    assert logs[0].equals(logs[1]) and counts[0] == counts[1] > 0  # it touched the box


def test_every_geom_has_the_contact_kind_its_body_and_shape_give():
    """The kinds the MJCF parts declare against an independent reading of the compiled model:
    world boxes are obstacles, robot bodies' boxes frames and cylinders rotor disks, the payload's
    spheres feet and its other geoms its contact body, everything else OTHER."""
    for sc in (
        load_scenario("power-loss-above"),
        scenario_from_dict({"paper_inertia_model": "plate", "room": {"min": [-4, -4, 0],
                            "max": [4, 4, 4]}}),
    ):  # fmt: skip
        s = setup(sc)
        m, ix = s.model, s.index
        G = mujoco.mjtGeom
        for g in range(m.ngeom):
            body, shape = int(m.geom_bodyid[g]), int(m.geom_type[g])
            if body == 0:
                want = ContactKind.OBSTACLE if shape == G.mjGEOM_BOX else ContactKind.OTHER
            elif body == ix.payload_body:
                want = ContactKind.PAYLOAD_FOOT if shape == G.mjGEOM_SPHERE else ContactKind.PAYLOAD
            elif shape == G.mjGEOM_BOX:
                want = ContactKind.ROBOT_FRAME
            elif shape == G.mjGEOM_CYLINDER:
                want = ContactKind.ROTOR_DISK
            else:
                want = ContactKind.OTHER  # the robots' obstacle spheres
            assert ix.contact_kind[g] == want, (m.geom(g).name, ix.contact_kind[g], want)
        assert ContactKind.ROTOR_DISK in ix.contact_kind
        assert (ContactKind.OBSTACLE in ix.contact_kind) == (s.boxes is not None)


def test_the_run_says_how_it_ended():
    """One status with the reason beside it: completed (no reason), lost (a gale: the payload
    away from its reference) and diverged (a timestep MuJoCo cannot integrate)."""
    ok = event_loop(setup(load_scenario("hover")), 0.2, 0, progress=False)
    assert ok.end is RunEnd.COMPLETED and ok.reason is None and ok.steps == 200
    gale = setup(scenario_from_dict({"duration": 15, "wind": {"force": [3.0, 0, 0]}}))
    lost = event_loop(gale, 15.0, 0, progress=False)
    assert lost.end is RunEnd.LOST and lost.end.failed and "from its reference" in lost.reason
    assert lost.steps < 15_000
    s = setup(load_scenario("hover"))
    d_bad = s.model.body_mass.copy()
    s.model.body_mass[s.index.payload_body] = 1e-9  # a feather on stiff cables: it blows up
    s.model.body_inertia[s.index.payload_body] = 1e-12
    bad = event_loop(s, 2.0, 0, progress=False)
    s.model.body_mass[:] = d_bad
    assert bad.end is RunEnd.DIVERGED and "physics diverged by t = " in bad.reason
