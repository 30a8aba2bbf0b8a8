"""Planning in Q_M for the paper's team: the paper-chart kernel against the numpy route, every
plan sample re-verified by independent formulas (``tests.test_plan_any_n._verify``: cable
lengths, Newton-Euler, bounds, exact clearances, stability by the stability module,
finite-difference speeds), seeds, the flight in MuJoCo, the export, the CLI."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from aerotow.cli.main import main
from aerotow.model import paper_team
from aerotow.plan import _forces_kernel as fk
from aerotow.plan import _validity_kernel as vk
from aerotow.plan.forces import ForceChecker
from aerotow.plan.forces import reference_codes as force_reference_codes
from aerotow.plan.mission import Scene, load_mission
from aerotow.plan.planner import plan_path
from aerotow.plan.reference import reference_codes
from aerotow.plan.run import plan_mission, write_plan
from aerotow.plan.space import initial_states, space_bounds
from aerotow.plan.validator import Checker
from aerotow.report.plan_figures import plan_figure
from tests.test_plan_any_n import _verify


def _relaxed_time(ms):
    """The mission with a 10 s planning limit: on a loaded machine 1 s of wall time can pass
    before RRTConnect is done; the path does not depend on the limit once it is found."""
    spec = ms.planner.model_copy(update={"time_limit_s": 10.0})
    return ms.model_copy(update={"planner": spec})


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    out = {}
    for name in ("transport-arena", "reorient", "pose-sequence"):
        p = plan_mission(_relaxed_time(load_mission(name)))
        d = tmp_path_factory.mktemp(name)
        write_plan(p, d)
        if name == "transport-arena":
            plan_figure(p, d / "plan.png")
        out[name] = (p, d)
    return out


@pytest.fixture(scope="module")
def flight(plans):
    from aerotow.sim.runner import run
    from aerotow.sim.scenario import load_scenario

    _, d = plans["transport-arena"]
    res = run(load_scenario(str(d / "scenario.yaml")), d / "flight", progress=False)
    return res.summary


def test_chart_kernel_matches_numpy_route():
    """The paper-chart kernel (normalized coordinates; ``aerotow plan connectivity``)."""
    team = paper_team()
    ms = load_mission("transport-arena")
    chk = Checker.of(team, ms)
    rng = np.random.default_rng(1)
    N = 1500
    S = np.column_stack(
        [
            rng.uniform(-1.0, 1.0, N),
            rng.uniform(-1.2, 1.2, N),
            rng.uniform(0.8, 1.6, N),
            rng.uniform(-0.5, 0.5, (N, 2)),
            rng.uniform(-3, 3, N),
            rng.uniform(-1.0, 1.0, (N, 3)),
        ]
    )
    k = chk.codes(S)
    assert np.array_equal(k, reference_codes(chk, S))
    assert {vk.OK, vk.OVERLOAD, vk.OBST_ROBOT} <= set(k.tolist())
    # stability: no room, no obstacles, loose bounds, so the Hessian test decides
    loose = Checker.build(
        team, Scene(np.array([[-9.0] * 3, [9.0] * 3]), np.zeros((0, 2, 3))), 0, 9.0, 0, 0
    )
    S[:, 6:] = rng.uniform(-4, 4, (N, 3))
    k = loose.codes(S)
    assert np.array_equal(k, reference_codes(loose, S))
    assert (k == vk.UNSTABLE).sum() > 100 and (k == vk.OK).sum() > 100


@pytest.mark.parametrize("name", ["transport-arena", "reorient", "pose-sequence"])
def test_every_sample_reverified(plans, name):
    plan, d = plans[name]
    _verify(plan)
    s = json.loads((d / "plan.json").read_text())
    assert s["solved"] and s["min_clearance_m"] >= 0.1 and s["min_separation_m"] > 1.0
    assert 0.3 < s["min_natural_frequency_hz"] < 2.0
    assert 0.0 <= s["unique_stable_fraction"] <= 1.0
    import pyarrow.parquet as pq

    cols = pq.read_table(d / "plan.parquet").column_names
    for c in ("t", "payload_x", "payload_qw", "robot2_vz", "tension0", "xhat1", "yhat2"):
        assert c in cols
    assert s["room"]["max"] == [3.35, 2.2, 2.75] and s["robot_radius_m"] == 0.3


def test_transport_arena_needs_a_new_configuration(plans):
    """The level Fig. 9(b) formation at the start's heading does not pass the gap."""
    from aerotow.statics.nullspace import free_from_normalized

    plan, _ = plans["transport-arena"]
    chk = plan.checker
    fig9b = np.array([-0.2724, -0.3054, -0.3054])
    S = np.array(
        [np.concatenate([[0.0, y, z, 0, 0, 0], free_from_normalized(
            plan.team, np.array([0.0, y, z]), np.eye(3), fig9b)])
         for y in (-0.2, 0, 0.2) for z in np.linspace(0.8, 1.6, 9)]
    )  # fmt: skip
    assert not chk.valid(S).any()
    crossing = plan.timed.states[np.argmin(np.abs(plan.timed.states[:, 0]))]
    assert chk.valid(crossing[None])[0]


def test_same_seed_same_plan_any_order():
    ms = load_mission("transport-arena")
    chk = ForceChecker.of(paper_team(), ms, ms.limits.tracking_margin_m)
    st = initial_states(chk, ms)
    sp = space_bounds(chk, ms, np.array([s[:6] for s in st]))
    a = plan_path(chk, sp, st, seed=3, time_limit=10).waypoints
    b = plan_path(chk, sp, st, seed=4, time_limit=10).waypoints
    c = plan_path(chk, sp, st, seed=3, time_limit=10).waypoints
    assert np.array_equal(a, c)
    assert a.shape != b.shape or not np.array_equal(a, b)
    for s1, s2 in itertools.pairwise(a):  # every edge valid at the resolution
        assert chk.edge(s1, s2)[0] == fk.OK


def test_flight_tracks_the_plan(flight):
    """The dynamic plan flown with its feedforward: payload within 10 cm, clearance at least the
    mission's 0.1 m (the plan keeps 0.13 m for the tracking error), no contact."""
    tr = flight.trajectory
    assert tr.payload_position_error_max_m < 0.10
    assert np.degrees(tr.payload_orientation_error_max_rad) < 5.0
    assert tr.min_separation_m > 1.0 and flight.min_separation_m > 1.0
    assert flight.obstacle_contact_samples == 0
    assert flight.clearance.min_clearance_m >= 0.1
    assert not flight.interrupted


def test_flight_reads_the_robots_references_ahead_by_the_tilt_delay(plans, flight, tmp_path):
    """The plan's scenario flies the robots' references ``trajectory_lead_s: attitude`` ahead
    (the vehicle's tilt delay, 0.08 s): the track's references are the unshifted track's at t +
    lead, the payload's commanded pose is not shifted, and the same flight without the lead
    tracks the plan worse (robots that tilt 0.08 s late lag the plan by about speed x delay)."""
    import yaml

    from aerotow.sim.runner import run
    from aerotow.sim.scenario import load_scenario
    from aerotow.sim.trajectory import load_track
    from aerotow.vehicle.params import load_quadrotor

    _, d = plans["transport-arena"]
    sc = yaml.safe_load((d / "scenario.yaml").read_text())
    assert sc["trajectory_lead_s"] == "attitude"
    lead = load_quadrotor().tilt_delay_s
    assert lead == pytest.approx(0.08)
    track = load_track(d / "plan.parquet", 3, lambda p, q: np.zeros((len(p), 3, 3))).at(5.0)
    ahead = track.at(5.0, lead)
    for t in (4.0, 5.0, 7.3, 5.0 + track.duration - 0.05, 40.0):
        for a, b in zip(ahead.reference(t), track.reference(t + lead), strict=True):
            assert np.allclose(a, b, rtol=0.0, atol=1e-9)  # (t - t0) + lead, rounded once more
    times = np.linspace(0.0, 40.0, 101)
    for a, b in zip(ahead.commanded(times), track.commanded(times), strict=True):
        assert np.array_equal(a, b)
    sc["trajectory_lead_s"] = 0.0
    f = d / "scenario-no-lead.yaml"
    f.write_text(yaml.safe_dump(sc))
    late = run(load_scenario(str(f)), tmp_path / "no-lead", progress=False).summary
    err, err_late = (s.trajectory.payload_position_error_max_m for s in (flight, late))
    assert err < 0.8 * err_late, (err, err_late)


def test_crazyswarm_export_matches_plan(plans, tmp_path):
    from aerotow.plan.export import evaluate, export_crazyswarm, read_polynomials

    plan, _ = plans["transport-arena"]
    files = export_crazyswarm(plan, tmp_path)
    assert len(files) == 6
    tp = plan.timed
    for i in range(3):
        pieces = read_polynomials(tmp_path / f"robot{i}_poly.csv")
        assert abs(sum(d for d, _ in pieces) - tp.t[-1]) < 1e-9
        assert np.abs(evaluate(pieces, tp.t) - tp.robots[:, i]).max() < 1e-3
        rows = np.loadtxt(tmp_path / f"robot{i}.csv", delimiter=",", skiprows=1)
        assert rows.shape[1] == 11 and np.abs(rows[:, 1:4] - tp.robots[:, i]).max() < 1e-6


def test_cli_errors_and_failure(tmp_path, capsys):
    base = load_mission("transport-arena").model_dump()
    import yaml

    def mission(**upd):
        data = dict(base, **upd)
        f = tmp_path / "m.yaml"
        f.write_text(yaml.safe_dump(data))
        return str(f)

    # goal outside Q_M: a tension bound no configuration meets
    m = mission(limits=dict(base["limits"], lambda_max_frac=0.3))
    assert main(["plan", m, "--out", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "binding constraint" in err[0] and "lambda_max" in err[0]
    # start in collision: inside the wall
    m = mission(start={"pose": [0.0, 0.4, 1.2, 0, 0, 0], "normalized": [-0.2724, -0.3054, -0.3054]})
    assert main(["plan", m, "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert "robot 2 is" in err and "obstacle 0" in err and err.count("\n") == 1
    # no plan in the time limit: exit 1, one line
    assert main(["plan", "transport-arena", "--time-limit", "0.0005", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "no path" in err and err.count("\n") == 1
    assert main(["missions", "list", "--json"]) == 0
    assert "reorient" in json.loads(capsys.readouterr().out)["missions"]


@pytest.mark.parametrize("name", ["RRTstar", "BITstar", "AORRTC", "PRMstar"])
def test_other_planners(name):
    ms = load_mission("reorient")
    chk = ForceChecker.of(paper_team(), ms)
    st = initial_states(chk, ms)
    sp = space_bounds(chk, ms, np.array([s[:6] for s in st]))
    W = plan_path(chk, sp, st, name, time_limit=0.3).waypoints
    assert np.allclose(W[0], st[0], atol=1e-12) and np.allclose(W[-1], st[1], atol=1e-12)
    for s1, s2 in itertools.pairwise(W):
        assert chk.edge(s1, s2)[0] == fk.OK
        assert (force_reference_codes(chk, np.linspace(s1, s2, 7)) == fk.OK).all()


def test_ctrl_c_ends_planning_cleanly():
    import os
    import signal
    import threading
    import time

    ms = load_mission("reorient")
    chk = ForceChecker.of(paper_team(), ms)
    st = initial_states(chk, ms)
    sp = space_bounds(chk, ms, np.array([s[:6] for s in st]))
    timer = threading.Timer(2.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        plan_path(chk, sp, st, "PRMstar", time_limit=60.0)  # uses its whole limit
    assert time.perf_counter() - t0 < 10.0
    import multiprocessing

    assert not multiprocessing.active_children()


def test_scenario_trajectory_errors(tmp_path, capsys):
    f = tmp_path / "s.yaml"
    f.write_text("start: ground\nland: true\ntrajectory: nowhere/plan.parquet\n")
    assert main(["simulate", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: trajectory") and err.count("\n") == 1
    f.write_text("obstacles: [{center: [0, 0, 1], size: [1, -1, 1]}]\n")
    assert main(["simulate", str(f), "--out", str(tmp_path / "o")]) == 2
    assert "obstacles.0" in capsys.readouterr().err


def test_obstacles_are_mujoco_geometry(tmp_path):
    """A box beside robot 0's sphere: MuJoCo reports contact with it and pushes the robot; a box
    far away gives no contact."""
    from aerotow.sim.runner import run, setup
    from aerotow.sim.scenario import scenario_from_dict

    q0 = setup(scenario_from_dict({"duration": 1.0})).targets[0]
    near = {"center": (q0 + [0.38, 0.0, 0.0]).tolist(), "size": [0.2, 0.4, 0.4]}
    far = {"center": [2.5, 1.5, 1.0], "size": [0.2, 0.2, 0.2]}
    res = {}
    for name, box in (("near", near), ("far", far)):
        sc = scenario_from_dict(
            {"duration": 1.0, "obstacles": [box], "avoidance": {"enabled": False}}
        )
        res[name] = run(sc, tmp_path / name, progress=False).summary
    assert res["near"].obstacle_contact_samples > 0
    assert res["far"].obstacle_contact_samples == 0
    assert res["near"].clearance.robots_m < 0.0 < res["far"].clearance.min_clearance_m
    import pyarrow.parquet as pq

    x = pq.read_table(tmp_path / "near" / "log.parquet").column("robot0_x").to_numpy()
    assert x.min() < q0[0] - 0.005  # pushed away from the box (toward -x)


def test_plan_summary_is_the_plan_json_written(plans, tmp_path):
    """``PlanSummary.to_dict()`` is plan.json key for key and in order (written again here by
    ``write_plan``, which returns the summary with the flight's length); before writing, the
    summary has no flight length and leaves the key out."""
    import dataclasses

    from aerotow.plan import PlanSummary

    plan, d = plans["transport-arena"]
    assert isinstance(plan.summary, PlanSummary) and plan.summary.flight_duration_s is None
    assert "flight_duration_s" not in plan.summary.to_dict()
    written = write_plan(plan, tmp_path)
    on_disk = json.loads((tmp_path / "plan.json").read_text())
    assert list(written.to_dict()) == list(on_disk)
    assert json.loads(json.dumps(written.to_dict())) == on_disk
    assert on_disk == json.loads((d / "plan.json").read_text())  # the fixture's, same plan
    assert written.flight_duration_s == on_disk["flight_duration_s"] > written.duration_s
    assert 0 <= written.unique_stable_fraction <= 1 and written.unique_checked_samples == 5
    with pytest.raises(dataclasses.FrozenInstanceError):
        written.duration_s = 0.0


def test_plan_cli_json_and_refusals(tmp_path, capsys):
    assert main(["plan", "reorient", "--out", str(tmp_path / "r"), "--json"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1
    s = json.loads(out[0])
    assert s == json.loads((tmp_path / "r" / "plan.json").read_text())  # --json is plan.json
    assert s["solved"] and (tmp_path / "r" / "scenario.yaml").is_file()
    assert main(["missions", "show", "reorient", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["goal"]["pose"] == [0, 0, 1.3, -0.3, 0, 1.5]
    import yaml

    m = load_mission("reorient").model_dump()
    two = tmp_path / "two.yaml"
    two.write_text(
        "payload: {mass: 0.2, attachments: [[0, 0, 0], [1, 0, 0]], com: [0.5, 0, 0],"
        " inertia: [[0.001, 0, 0], [0, 0.02, 0], [0, 0, 0.02]]}\n"
        "cables: {length: 1.0}\nrobots: {mass: 0.5, radius: 0.3}\n"
    )
    m["team"] = str(two)
    f = tmp_path / "two-m.yaml"
    f.write_text(yaml.safe_dump(m))
    assert main(["plan", str(f), "--out", str(tmp_path / "q")]) == 2
    err = capsys.readouterr().err
    assert "has 2 robots" in err and err.count("\n") == 1


@pytest.mark.parametrize(
    "text, field",
    [
        (
            "start: {pose: [0, 0, 1, 0, 0, 0]}\ngoal: {pose: [1, 0, 1, 0, 0, 0]}\nspeed: 3\n",
            "speed",
        ),
        ("start: {pose: [0, 0, 1]}\ngoal: {pose: [1, 0, 1, 0, 0, 0]}\n", "start.pose"),
        ("start: {pose: [0, 0, 1, 0, 0, 0]}\ngoal: {}\n", "goal"),
        (
            "start: {pose: [0, 0, 1, 0, 0, 0]}\ngoal: {pose: [1, 0, 1, 0, 0, 0]}\n"
            "obstacles: [{center: [0, 0, 0], size: [1, 0, 1]}]\n",
            "obstacles.0",
        ),
        (
            "start: {pose: [0, 0, 1.3, 0.7, 0, 0]}\ngoal: {pose: [1, 0, 1.3, 0, 0, 0]}\n",
            "max_tilt_rad",
        ),
    ],
)
def test_bad_missions_one_line(tmp_path, capsys, text, field):
    f = tmp_path / "m.yaml"
    f.write_text(text)
    assert main(["plan", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and field in err
    assert not (tmp_path / "o" / "plan.json").exists()


def test_same_seed_same_files(tmp_path):
    """Two CLI runs with one seed write the same plan (sample for sample)."""
    import pyarrow.parquet as pq

    for k in range(2):
        assert main(["plan", "reorient", "--seed", "5", "--out", str(tmp_path / str(k))]) == 0
    a = pq.read_table(tmp_path / "0" / "plan.parquet")
    b = pq.read_table(tmp_path / "1" / "plan.parquet")
    assert a.equals(b)


def test_plan_folder_replays(plans):
    """The replay reads a plan folder as ``aerotow plan`` writes it: the room, the obstacles and
    the robots' radius of plan.json."""
    from aerotow.report.replay import plan_data

    plan, d = plans["transport-arena"]
    data = plan_data(d)
    assert data["kind"] == "plan"
    assert data["room"]["max"] == [3.35, 2.2, 2.75]
    assert len(data["obstacles"]) == len(plan.mission.obstacles) > 0


def test_flight_replay_draws_room_and_obstacles(plans, flight):
    """The replay of the plan's flight (a run folder) carries the room and the obstacles."""
    from aerotow.report.replay import run_data

    plan, d = plans["transport-arena"]
    data = run_data(d / "flight")
    assert data["kind"] == "run" and data["room"]["max"] == [3.35, 2.2, 2.75]
    assert len(data["obstacles"]) == len(plan.mission.obstacles) == 2


def test_a_flight_kept_in_its_plan_folder_moves_with_it(tmp_path):
    """The flight's scenario.yaml names its plan relative to the run folder, so the plan folder
    with its flight inside can be moved (or copied to another machine) and flown again."""
    from pathlib import Path

    from aerotow.io import parse_yaml
    from aerotow.sim import load_scenario

    plan_dir = tmp_path / "plan"
    assert main(["plan", "reorient", "--out", str(plan_dir)]) == 0
    flight = plan_dir / "flight"
    fly = ["--duration", "0.5", "--no-plot"]
    assert main(["simulate", str(plan_dir / "scenario.yaml"), "--out", str(flight), *fly]) == 0
    written = parse_yaml((flight / "scenario.yaml").read_text(), "scenario.yaml")
    assert written["trajectory"] == "../plan.parquet"
    moved = tmp_path / "elsewhere" / "plan"
    moved.parent.mkdir()
    plan_dir.rename(moved)
    sc = load_scenario(str(moved / "flight" / "scenario.yaml"))
    assert Path(sc.trajectory).resolve() == (moved / "plan.parquet").resolve()
    again = tmp_path / "again"
    assert (
        main(["simulate", str(moved / "flight" / "scenario.yaml"), "--out", str(again), *fly]) == 0
    )


@pytest.mark.parametrize("model", ["dynamic", "quasi-static"])
def test_a_path_through_a_sliver_is_searched_again(model):
    """transport-arena, seed 86: the simplified path's edge crossed a sliver of states with the
    robots closer than the minimum separation, thinner than one checking step, so every timing
    of it left Q_M ("no time scale ... keeps the trajectory in Q_M"). The solved path's edges
    are checked again four times finer and the leg searched again: a valid timed plan, every
    sample re-verified without the planner's kernel, and the path's edges valid at that
    resolution."""
    from aerotow.plan.planner import REFINE

    ms = load_mission("transport-arena")
    ms = ms.model_copy(
        update={
            "planner": ms.planner.model_copy(update={"seed": 86}),
            "timing": ms.timing.model_copy(update={"model": model}),
        }
    )
    plan = plan_mission(ms)
    _verify(plan)
    checker = ForceChecker.of(plan.team, ms, ms.limits.tracking_margin_m)
    W = plan.path.waypoints
    assert all(checker.edge(a, b, REFINE)[0] == 0 for a, b in itertools.pairwise(W))
