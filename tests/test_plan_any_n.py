"""Planning for any team: the null-space forces against the wrench-matrix route, the n = 3 chart
against the paper's closed form, the compiled kernel against a numpy route through the statics
modules (any n, static and dynamic wrenches), compiled clearances against the numpy ones,
analytic rates against finite differences, and plans of 3, 4, 5 (unequal cables, a frame) and 6
robots re-verified sample by sample (cables, Newton-Euler within 2% of m g, bounds, exact
clearance, stability, finite-difference speeds, accelerations and thrust)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from aerotow.cli.main import main
from aerotow.model import load_team, paper_team
from aerotow.model.payload import Payload
from aerotow.model.pose import rotation_from_euler
from aerotow.model.team import Robot, Team
from aerotow.plan import _forces_kernel as fk
from aerotow.plan.forces import (
    ForceChecker,
    Geometry,
    clearances,
    geometry,
    reference_clearances,
    reference_codes,
    stability,
)
from aerotow.plan.mission import Scene, load_mission, mission_from_dict
from aerotow.plan.run import plan_mission, write_plan
from aerotow.statics.nullspace import (
    configuration,
    dynamic_wrench,
    force_map,
    forces_body,
    free_from_normalized,
    wrench_residual,
)
from aerotow.statics.wrench import wrench_matrix

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

PENTAGON = """
name: pentagon-frame
payload:
  mass: 0.5
  inertia_model: frame
  attachments:
    - [0.75, 0.0, 0]
    - [0.23176, 0.71329, 0]
    - [-0.60676, 0.44084, 0]
    - [-0.60676, -0.44084, 0]
    - [0.23176, -0.71329, 0]
cables:
  length: [1.0, 1.1, 1.2, 1.0, 0.9]
robots:
  mass: 0.5
  radius: 0.25
"""


def _pentagon(tmp: Path) -> str:
    f = tmp / "pentagon.yaml"
    f.write_text(PENTAGON)
    return str(f)


def _random_team(rng, n: int) -> Team:
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    ang = 2 * np.pi * np.arange(n) / n + rng.uniform(-0.2, 0.2, n)
    r = rng.uniform(0.5, 1.0, n)
    att = np.stack([r * np.cos(ang), r * np.sin(ang), np.zeros(n)], axis=1)
    p = Payload.plate(att, float(rng.uniform(0.2, 1.0)))
    return Team(p, rng.uniform(0.8, 1.4, n), (Robot(0.5, 0.2),))


def test_null_space_forces_balance_the_wrench():
    """f = A^+ w + m g N z balances any wrench for any z, checked through the world-frame wrench
    matrix of the robots placed along the forces (an independent route)."""
    rng = np.random.default_rng(3)
    for n in range(3, 9):
        team = _random_team(rng, n)
        fm = force_map(team)
        assert fm.dim == 3 * n - 6
        assert np.allclose(fm.null.T @ fm.null, np.eye(fm.dim), atol=1e-12)
        assert np.abs(fm.A @ fm.null).max() < 1e-12
        K = 50
        pos = rng.uniform(-1, 1, (K, 3))
        R = rotation_from_euler(*rng.uniform(-0.4, 0.4, (3, K)))
        acc, om, dom = (rng.normal(0, 0.5, (K, 3)) for _ in range(3))
        w = dynamic_wrench(team, R, acc, om, dom)
        z = rng.normal(0, 0.2, (K, fm.dim))
        fb = forces_body(fm, w, z)
        assert wrench_residual(fm, fb, w).max() < 1e-12
        c = configuration(team, fm, pos, R, z, w)
        W = wrench_matrix(c.robots, c.attachments, pos)  # world, moments about C
        net = np.einsum("kij,kj->ki", W, c.tensions)
        need = np.concatenate(
            [
                team.payload.mass * (acc + [0, 0, team.gravity]),
                np.einsum("kij,kj->ki", R, w[:, 3:]),
            ],
            axis=1,
        )
        assert np.abs(net - need).max() / team.weight < 1e-12
        assert (
            np.abs(np.linalg.norm(c.robots - c.attachments, axis=2) - team.cable_lengths).max()
            < 1e-12
        )


def test_three_robot_chart_is_the_closed_form():
    """For n = 3 the paper's normalized coordinates map into z, and the forces of that z are the
    closed form's (robots and tensions to 1e-12)."""
    from aerotow.statics.normalized import solve_normalized

    team = paper_team()
    fm = force_map(team)
    rng = np.random.default_rng(0)
    for _ in range(40):
        pose = np.concatenate([rng.uniform(-1, 1, 2), [1.5], rng.uniform(-0.4, 0.4, 3)])
        R = rotation_from_euler(*pose[3:])
        xh = rng.uniform(-1.2, 1.2, 3)
        sol = solve_normalized(team, pose[:3], R, *xh)
        z = free_from_normalized(team, pose[:3], R, xh)
        c = configuration(team, fm, pose[:3], R, z)
        assert np.abs(c.robots - sol.robots).max() < 1e-12
        assert np.abs(c.tensions - sol.tensions).max() < 1e-12


def _states(rng, N, dim, zscale):
    return np.column_stack(
        [
            rng.uniform(-1.0, 1.0, N),
            rng.uniform(-1.2, 1.2, N),
            rng.uniform(0.8, 1.6, N),
            rng.uniform(-0.5, 0.5, (N, 2)),
            rng.uniform(-3, 3, N),
            rng.uniform(-zscale, zscale, (N, dim - 6)),
        ]
    )


@pytest.mark.parametrize("which", ["paper", "square", "pentagon", "hexagon"])
def test_kernel_matches_numpy_route(which, tmp_path):
    team = {
        "paper": paper_team,
        "square": lambda: load_team(EXAMPLES / "square.yaml"),
        "pentagon": lambda: load_team(_pentagon(tmp_path)),
        "hexagon": lambda: load_team(EXAMPLES / "hexagon.yaml"),
    }[which]()
    ms = load_mission("transport-arena")
    chk = ForceChecker.of(team, ms)
    rng = np.random.default_rng(1)
    S = _states(rng, 500, chk.dim, 0.4)
    k = chk.codes(S)
    assert np.array_equal(k, reference_codes(chk, S))
    assert fk.SEPARATION in set(k.tolist()) and len(set(k.tolist())) >= 4
    # loose bounds, no room: stability and the plane side decide; dynamic wrenches too
    loose = ForceChecker.build(
        team,
        Scene(np.array([[-9.0] * 3, [9.0] * 3]), np.zeros((0, 2, 3))),
        0,
        9 * team.weight,
        0,
        0,
    )
    S = _states(rng, 500, chk.dim, 3.0 / team.n)
    R = rotation_from_euler(S[:, 3], S[:, 4], S[:, 5])
    W = dynamic_wrench(team, R, *(rng.normal(0, 1.0, (3, 500, 3))))
    for wr in (None, W):
        k = loose.codes(S, wr)
        assert np.array_equal(k, reference_codes(loose, S, wr))
        assert (k == fk.OK).sum() > 20
    if team.n < 6:
        assert (loose.codes(S) == fk.UNSTABLE).sum() > (20 if team.n <= 4 else 0)


def test_three_robot_kernel_agrees_with_the_chart_kernel():
    """The any-n kernel on z and the paper-chart kernel (``aerotow.plan.validator``) on the same
    configurations give the same verdicts (thrust unbounded, as the chart kernel has none)."""
    from aerotow.plan import _validity_kernel as vk
    from aerotow.plan.validator import Checker

    team = paper_team()
    ms = load_mission("transport-arena")
    sc = Scene(Scene.of(ms).room, Scene.of(ms).boxes[:1] + [[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    old = Checker.build(team, sc, 0.0, 0.5 * team.weight, 1.0, 0.1)
    new = ForceChecker.build(team, sc, 0.0, 0.5 * team.weight, 1.0, 0.1)
    rng = np.random.default_rng(5)
    S9 = _states(rng, 600, 9, 0.8)
    keep, Z = [], []
    for s in S9:
        try:
            Z.append(free_from_normalized(team, s[:3], rotation_from_euler(*s[3:6]), s[6:]))
            keep.append(True)
        except Exception:
            keep.append(False)
    keep = np.array(keep)
    S = np.concatenate([S9[keep, :6], np.array(Z)], axis=1)
    a, b = old.codes(S9[keep]) == vk.OK, new.codes(S) == fk.OK
    assert np.array_equal(a, b) and a.sum() > 10 and (~a).sum() > 10


def test_compiled_clearances_match_numpy():
    team = load_team(EXAMPLES / "square.yaml")
    chk = ForceChecker.of(team, load_mission("transport-arena"))
    rng = np.random.default_rng(2)
    S = _states(rng, 300, chk.dim, 0.3)
    S[:, 0] = rng.uniform(-0.8, 0.8, 300)
    g = geometry(chk, S)
    a, b = clearances(chk, g), reference_clearances(chk, g)
    for key in ("robots", "cables", "room"):
        assert np.abs(a[key] - b[key]).max() < 1e-9
    near = b["plate"] < 0.5  # the numpy route gives a lower bound farther away
    assert near.sum() > 20 and np.abs(a["plate"][near] - b["plate"][near]).max() < 1e-9
    assert (a["plate"][~near] >= b["plate"][~near] - 1e-12).all()


@pytest.mark.parametrize("team_file", ["square.yaml", None])
def test_smallest_clearance_skips_only_parts_that_cannot_be_smallest(team_file):
    """``min_clearance`` (the compiled search that skips cables and plate triangles whose
    bounding box is farther than the smallest distance so far) is the smallest of every
    clearance, bit for bit, on random states near and far from transport-arena's walls."""
    from aerotow.plan.forces import min_clearance
    from aerotow.plan.validator import smallest_clearance

    team = paper_team() if team_file is None else load_team(EXAMPLES / team_file)
    chk = ForceChecker.of(team, load_mission("transport-arena"))
    rng = np.random.default_rng(5)
    S = _states(rng, 400, chk.dim, 0.3)
    S[:, 0] = rng.uniform(-1.5, 1.5, 400)
    g = geometry(chk, S)
    full = smallest_clearance(clearances(chk, g))
    assert np.array_equal(min_clearance(chk, g), full)
    assert (full < 0).sum() > 20 and (full > 0.02).sum() > 20  # inside and clear of obstacles


def test_body_rates_and_topp_against_finite_differences():
    from aerotow.plan.evaluation import _euler_rates_to_body
    from aerotow.plan.timelaw import topp

    t = np.linspace(0, 2, 2001)
    ang = np.stack([0.3 * np.sin(t), 0.2 * np.cos(1.3 * t), 0.7 * t**2], axis=1)
    dang = np.gradient(ang, t, axis=0)
    om = _euler_rates_to_body(ang, dang)
    R = rotation_from_euler(ang[:, 0], ang[:, 1], ang[:, 2])
    Rd = np.gradient(R, t, axis=0)
    Om = np.einsum("kji,kjl->kil", R, Rd)  # R^T R_dot = [omega]x
    fd = np.stack([Om[:, 2, 1], Om[:, 0, 2], Om[:, 1, 0]], axis=1)
    assert np.abs(om - fd)[5:-5].max() < 1e-5
    # topp: a robot on a circle arc and one on a line; speeds and accelerations within bounds
    u = np.linspace(0, 3, 1200)
    Q = np.stack(
        [np.stack([np.cos(u), np.sin(u), 0 * u], 1), np.stack([u, 0 * u, 0 * u + 1], 1)], axis=1
    )
    y = topp(Q, u, 0.8, 0.5)
    sd = np.sqrt(y)
    dts = 2 * np.diff(u) / np.maximum(sd[1:] + sd[:-1], 1e-12)
    tk = np.concatenate([[0], np.cumsum(dts)])
    tt = np.linspace(0, tk[-1], 20001)
    k = np.clip(np.searchsorted(tk, tt, side="right") - 1, 0, len(u) - 2)
    tau = tt - tk[k]
    ut = u[k] + sd[k] * tau + 0.25 * (y[k + 1] - y[k]) / np.diff(u)[k] * tau**2
    # the robots exactly: a unit circle and a line
    q = np.concatenate(
        [np.stack([np.cos(ut), np.sin(ut), 0 * ut], 1), np.stack([ut, 0 * ut, 0 * ut + 1], 1)], 1
    )
    v = np.gradient(q, tt, axis=0).reshape(-1, 2, 3)
    acc = np.gradient(v, tt, axis=0)
    assert np.linalg.norm(v, axis=2).max() <= 0.8 * 1.01
    assert np.linalg.norm(acc, axis=2)[50:-50].max() <= 0.5 * 1.1
    assert y[0] == 0 and y[-1] == 0 and sd.max() > 0.3


MISSIONS = ("transport-arena", "square-plate", "pentagon", "hexagon")


def _pentagon_mission(tmp: Path):
    data = {
        "name": "pentagon",
        "team": _pentagon(tmp),
        "obstacles": [{"center": [0.0, 0.0, 0.45], "size": [0.6, 2.0, 0.9]}],
        "start": {"pose": [-1.8, 0, 1.0, 0, 0, 0]},
        "goal": {"pose": [1.8, 0, 1.0, 0, 0, 0.5]},
        "limits": {"lambda_max_frac": 0.45, "min_separation_m": 0.9},
        "planner": {"time_limit_s": 10.0},
    }
    return mission_from_dict(data)


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    out = {}
    for name in MISSIONS:
        d = tmp_path_factory.mktemp(name)
        if name == "pentagon":
            ms = _pentagon_mission(d)
        else:
            ms = load_mission(name)
            ms = ms.model_copy(
                update={"planner": ms.planner.model_copy(update={"time_limit_s": 10.0})}
            )
        p = plan_mission(ms, unique_samples=2)
        write_plan(p, d)
        out[name] = (p, d)
    return out


def _verify(plan):
    """Every sample by routes that do not use the planner's kernel."""
    tp, team, ms = plan.timed, plan.team, plan.mission
    q, p = tp.robots, tp.attachments
    n = team.n
    assert np.abs(np.linalg.norm(q - p, axis=2) - team.cable_lengths).max() < 1e-9
    R = rotation_from_euler(tp.states[:, 3], tp.states[:, 4], tp.states[:, 5])
    att = tp.states[:, None, :3] + np.einsum(
        "kij,nj->kni", R, team.payload.attachments - team.payload.com
    )
    assert np.abs(att - p).max() < 1e-12
    # Newton-Euler: the planned tensions along the planned cables against the payload's motion
    # from finite differences of the planned pose
    t = tp.t
    u = (q - p) / np.linalg.norm(q - p, axis=2, keepdims=True)
    F = np.einsum("kn,kni->ki", tp.tensions, u)
    M = np.einsum("kn,kni->ki", tp.tensions, np.cross(p - tp.states[:, None, :3], u))
    a = np.gradient(np.gradient(tp.states[:, :3], t, axis=0), t, axis=0)
    m, g = team.payload.mass, team.gravity
    Rd = np.gradient(R, t, axis=0)
    Om = np.einsum("kji,kjl->kil", R, Rd)
    om = np.stack([Om[:, 2, 1], Om[:, 0, 2], Om[:, 1, 0]], axis=1)
    dom = np.gradient(om, t, axis=0)
    Ib = team.payload.inertia
    Mb = np.einsum("kji,kj->ki", R, M)
    need = dom @ Ib.T + np.cross(om, om @ Ib.T)
    inner = slice(3, -3)  # one-sided differences at the ends
    force_err = np.linalg.norm(F - m * (a + [0, 0, g]), axis=1)[inner].max() / (m * g)
    arm = np.linalg.norm(team.payload.attachments - team.payload.com, axis=1).max()
    moment_err = np.linalg.norm(Mb - need, axis=1)[inner].max() / (m * g * arm)
    assert force_err < 0.02 and moment_err < 0.02, (force_err, moment_err)
    lim = ms.limits
    assert tp.tensions.min() > lim.lambda_min_n
    assert tp.tensions.max() <= lim.lambda_max_frac * team.weight
    d = np.linalg.norm(q[:, :, None] - q[:, None], axis=-1) + 1e9 * np.eye(n)
    assert d.min() > lim.min_separation_m
    g_ = Geometry(q, p, tp.tensions, tp.forces, tp.states[:, :3], R)
    c = reference_clearances(plan.checker, g_)
    need_c = lim.clearance_m + lim.tracking_margin_m - 0.01 - 1e-9
    for key in ("robots", "cables", "plate"):
        if c[key].size:
            assert c[key].min() >= need_c, key
    assert c["room"].min() >= need_c
    sub = slice(None, None, 40)
    st, _ = stability(team, Geometry(q[sub], p[sub], tp.tensions[sub], tp.forces[sub],
                                     tp.states[sub, :3], R[sub]))  # fmt: skip
    assert st.all()
    rl = ms.robot_limits
    vm = np.diff(q, axis=0) / np.diff(t)[:, None, None]
    assert np.linalg.norm(vm, axis=2).max() <= rl.v_max * 1.01
    acc = np.gradient(np.gradient(q, t, axis=0), t, axis=0)
    assert np.linalg.norm(acc, axis=2)[inner].max() <= rl.a_max * 1.05
    mr = np.array([r.mass for r in team.robots])
    thrust = np.linalg.norm(
        mr[None, :, None] * (acc + [0, 0, g]) + tp.tensions[..., None] * u, axis=2
    )
    assert thrust.max() <= plan.checker.f_max
    assert np.array_equal(tp.states[0, :6], ms.start.pose)
    goal = ms.goal.pose if ms.goal.waypoints is None else ms.goal.waypoints[-1].pose
    assert np.array_equal(tp.states[-1, :6], goal)
    for w in ms.goal.waypoints or []:  # every waypoint pose is visited
        assert np.abs(tp.states[:, :6] - w.pose).max(axis=1).min() < 1e-3


@pytest.mark.parametrize("name", MISSIONS)
def test_plans_any_n_reverified(plans, name):
    plan, d = plans[name]
    _verify(plan)
    s = json.loads((d / "plan.json").read_text())
    assert s["robots"] == plan.team.n and s["free_coordinates"] == 3 * plan.team.n - 6
    assert s["timing_model"] == "dynamic"
    assert s["duration_lower_bound_s"] < s["duration_s"]
    assert s["max_payload_acceleration_m_s2"] > 0
    import pyarrow.parquet as pq

    cols = pq.read_table(d / "plan.parquet").column_names
    assert f"robot{plan.team.n - 1}_az" in cols and f"z{3 * plan.team.n - 7}" in cols


def test_crazyswarm_export_any_n(plans, tmp_path):
    from aerotow.plan.export import evaluate, export_crazyswarm, read_polynomials

    plan, _ = plans["hexagon"]
    files = export_crazyswarm(plan, tmp_path)
    assert len(files) == 12
    for i in (0, 5):
        pieces = read_polynomials(tmp_path / f"robot{i}_poly.csv")
        assert np.abs(evaluate(pieces, plan.timed.t) - plan.timed.robots[:, i]).max() < 1e-3


def test_quasi_static_model_is_kept():
    ms = load_mission("reorient")
    ms = ms.model_copy(update={"timing": ms.timing.model_copy(update={"model": "quasi-static"})})
    p = plan_mission(ms, unique_samples=0)
    tp = p.timed
    assert p.summary.timing_model == "quasi-static"
    # the static balance holds exactly at every sample
    from aerotow.statics.wrench import equilibrium_residual

    res = equilibrium_residual(
        tp.robots, tp.attachments, tp.states[:, :3], p.team.payload.mass, p.team.gravity,
        tp.tensions,
    )  # fmt: skip
    assert res.max() < 1e-9


def test_unsatisfiable_missions_refused_in_one_line(tmp_path, capsys):
    import yaml

    heavy = tmp_path / "heavy.yaml"
    heavy.write_text(
        "payload: {mass: 40.0, attachments: [[0, 0, 0], [1, 0, 0], [0.5, 0.87, 0]]}\n"
        "cables: {length: 1.0}\nrobots: {mass: 0.5, radius: 0.3}\n"
    )
    m = load_mission("reorient").model_dump()
    m["team"] = str(heavy)
    m["limits"]["lambda_max_frac"] = 0.5
    f = tmp_path / "m.yaml"
    f.write_text(yaml.safe_dump(m))
    assert main(["plan", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "f_max" in err and "thrust" in err
    assert not (tmp_path / "o" / "plan.json").exists()
    m = load_mission("hexagon").model_dump()
    m["team"] = str(EXAMPLES / "hexagon.yaml")
    m["limits"]["lambda_max_frac"] = 0.15  # six cables of 0.15 m g cannot carry m g
    f.write_text(yaml.safe_dump(m))
    assert main(["plan", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "binding constraint" in err and "lambda_max" in err


def test_choose_and_allocate_respect_separation_any_n(capsys):
    """The README's hexagon --allocate example is valid now (robots 1 m apart), and choose picks
    a valid configuration for 4 and 6 robots."""
    from aerotow.model import Pose
    from aerotow.plan.choice import choose_configuration
    from aerotow.statics import Limits, allocate
    from aerotow.statics.validity import min_separation
    from aerotow.statics.wrench import equilibrium_residual

    hexa = load_team(EXAMPLES / "hexagon.yaml")
    pose = Pose.from_euler(np.array([0.0, 0.0, 2.0]), 0.2, 0.1, 0.0)
    a = allocate(hexa, pose, lambda_max=2.5, min_separation=1.0)
    assert min_separation(a.robots) > 1.0 and a.tensions.max() <= 2.5 + 1e-9
    assert a.residual < 1e-9
    assert main(["inverse", "--pose", "0", "0", "2", "0.2", "0.1", "0", "--allocate",
                 "--lambda-max", "2.5", "--payload", str(EXAMPLES / "hexagon.yaml"),
                 "--json"]) == 0  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    assert out["valid"] and out["min_separation_m"] > 1.0
    level = Pose.from_euler(np.array([0.0, 0.0, 1.5]), 0.0, 0.0, 0.0)
    for team in (load_team(EXAMPLES / "square.yaml"), hexa):
        lim = Limits(lambda_max=0.5 * team.weight, d_min=1.0)
        c = choose_configuration(team, level, lim)
        assert c.normalized is None and len(c.free) == 3 * team.n - 6
        assert min_separation(c.robots) > 1.0 and c.tensions.max() <= 0.5 * team.weight
        att = level.to_world(team.payload.attachments, team.payload.com)
        res = equilibrium_residual(c.robots, att, level.position, team.payload.mass,
                                   team.gravity, c.tensions)  # fmt: skip
        assert res < 1e-9
        if team.n == 4:
            assert len(c.frequencies_hz) == 2 and c.frequencies_hz.min() > 0
