"""The user's wait for ``aerotow plan`` (issue 21): what the command imports, the helper processes
that finish its files beside it, and the compiled time-optimal passes against the Python route."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aerotow._children import Helper
from aerotow.errors import AerotowError
from aerotow.plan import _topp_kernel as tk

SRC = str(Path(__file__).resolve().parents[1] / "src")


def _accel_range_numpy(d1, d2, y, a):
    """The Python route of the bound (einsum, as timing.topp had it)."""
    A = np.einsum("ij,ij->i", d1, d1)
    B = np.einsum("ij,ij->i", d1, d2) * y
    C = np.einsum("ij,ij->i", d2, d2) * y * y - a * a
    D = B * B - A * C
    if np.any(D < 0):
        return np.nan, np.nan
    r = np.sqrt(D)
    moving = A > 1e-24
    lo = np.where(moving, (-B - r) / np.where(moving, A, 1.0), -np.inf)
    hi = np.where(moving, (-B + r) / np.where(moving, A, 1.0), np.inf)
    return float(lo.max()), float(hi.min())


def _passes_python(d1, d2, s1max, ymax, a, du, accel_range):
    """The Python loop the kernel replaces, with a given bound routine."""
    m = len(ymax)
    y = ymax.copy()
    y[-1] = 0.0
    for k in range(m - 2, -1, -1):
        lo, _ = accel_range(d1[k + 1], d2[k + 1], y[k + 1], a[k + 1])
        lo = -a[k + 1] / np.sqrt(max(s1max[k + 1], 1e-30)) if np.isnan(lo) else lo
        y[k] = min(y[k], max(0.0, y[k + 1] - 2.0 * lo * du[k]))
    y[0] = 0.0
    for k in range(m - 1):
        _, hi = accel_range(d1[k], d2[k], y[k], a[k])
        hi = 0.0 if np.isnan(hi) else max(hi, 0.0)
        y[k + 1] = min(y[k + 1], y[k] + 2.0 * hi * du[k])
    return np.maximum(y, 0.0)


def _grid(rng, m, n):
    u = np.concatenate([[0.0], np.cumsum(rng.uniform(0.01, 0.1, m - 1))])
    t = np.linspace(0, 1, m)[:, None, None]
    Q = rng.normal(size=(1, n, 3)) + rng.uniform(0.1, 2) * np.sin(
        t * rng.uniform(1, 9, (1, n, 3)) + rng.uniform(0, 6, (1, n, 3))
    )
    Q[:, 0] = Q[:1, 0]  # one robot that does not move (A = 0)
    d1 = np.gradient(Q, u, axis=0)
    d2 = np.gradient(d1, u, axis=0)
    s1 = np.einsum("kij,kij->ki", d1, d1)
    v, a = rng.uniform(0.3, 2.0), rng.uniform(0.1, 3.0)
    ymax = np.minimum(np.where(s1 > 1e-24, v * v / np.maximum(s1, 1e-300), np.inf).min(1), 1e12)
    return d1, d2, s1.max(axis=1), ymax, np.full(m, a) * rng.uniform(0.5, 1.0, m), np.diff(u)


def test_compiled_bound_matches_numpy():
    rng = np.random.default_rng(0)
    for _ in range(500):
        n = int(rng.integers(3, 9))
        d1, d2 = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
        d1[0] *= 1e-13  # a robot at rest
        y, a = rng.uniform(0, 3), rng.uniform(0.1, 5)
        got, ref = tk.accel_range(d1, d2, y, a), _accel_range_numpy(d1, d2, y, a)
        assert np.isnan(got[0]) == np.isnan(ref[0])
        if not np.isnan(ref[0]):
            np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)


def test_compiled_passes_are_the_python_loop():
    """The kernel's passes are the Python loop step for step (the loop run here with the kernel's
    own bound: equal to the last bit), and stay below the maximum-velocity curve, rest to rest,
    within the bound at every step (checked on the speeds found, by the numpy bound)."""
    rng = np.random.default_rng(1)
    for _ in range(12):
        d1, d2, s1max, ymax, a, du = _grid(rng, int(rng.integers(30, 400)), int(rng.integers(3, 7)))
        y = tk.passes(d1, d2, s1max, ymax, a, du)
        ref = _passes_python(d1, d2, s1max, ymax, a, du, tk.accel_range)
        np.testing.assert_array_equal(y, ref)
        assert y[0] == 0.0 and y[-1] == 0.0 and np.all(y <= ymax) and np.all(y >= 0)
        # the path acceleration between samples, x = (y[k+1] - y[k]) / (2 du), keeps every robot
        # within a where the bound admits it (the forward pass's side)
        x = np.diff(y) / (2 * du)
        for k in range(len(du)):
            _, hi = _accel_range_numpy(d1[k], d2[k], y[k], a[k])
            if not np.isnan(hi) and x[k] > 0:
                assert x[k] <= max(hi, 0.0) * (1 + 1e-9) + 1e-12


def _plan_imports(tmp_path: Path, mission: str) -> dict:
    code = (
        "import json, sys\n"
        "from aerotow.cli.main import main\n"
        f"rc = main(['plan', {mission!r}, '--out', {str(tmp_path / 'p')!r}])\n"
        "mods = ['matplotlib', 'mujoco', 'pandas', 'aerotow.statics.direct', 'aerotow.sim.setup',"
        " 'aerotow.sim.scenario', 'pyarrow.compute', 'numba']\n"
        "print(json.dumps({'rc': rc, 'loaded': [m for m in mods if m in sys.modules]}))\n"
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([SRC, os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300
    )
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_plan_command_imports_only_what_it_needs(tmp_path):
    """``aerotow plan`` plans in its own process with numpy, OMPL (in the planner's child), the
    timing and the kernels compiled ahead of time (no numba: ``aerotow._aot``); the figure's
    matplotlib and the direct problem of the uniqueness check live in its two helper processes,
    and the flight's duration is the end of the simulator's schedule from the plan's values (no
    MuJoCo, no set-up); every file is written all the same."""
    res = _plan_imports(tmp_path, "reorient")
    assert res["rc"] == 0
    assert res["loaded"] == []
    d = tmp_path / "p"
    for f in ("plan.parquet", "plan.json", "plan.png", "scenario.yaml"):
        assert (d / f).is_file(), f
    s = json.loads((d / "plan.json").read_text())
    assert s["unique_checked_samples"] == 5 and 0.0 <= s["unique_stable_fraction"] <= 1.0
    assert s["flight_duration_s"] > s["duration_s"]
    assert (d / "plan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_command_files_equal_write_plan(tmp_path):
    """The command's files, written in pieces beside its helpers, are write_plan's (one call in
    one process): the same table, the same plan.json, the same scenario."""
    import pyarrow.parquet as pq

    from aerotow.cli.main import main
    from aerotow.plan.mission import load_mission
    from aerotow.plan.run import plan_mission, write_plan

    assert main(["plan", "reorient", "--out", str(tmp_path / "cli")]) == 0
    write_plan(plan_mission(load_mission("reorient")), tmp_path / "api")
    a, b = tmp_path / "cli", tmp_path / "api"
    assert pq.read_table(a / "plan.parquet").equals(pq.read_table(b / "plan.parquet"))
    assert (a / "scenario.yaml").read_text() == (b / "scenario.yaml").read_text()
    ja, jb = json.loads((a / "plan.json").read_text()), json.loads((b / "plan.json").read_text())
    skip = {"planning_time_s"}  # wall clock
    assert {k: v for k, v in ja.items() if k not in skip} == {
        k: v for k, v in jb.items() if k not in skip
    }


def _same_schedule(a, b) -> None:
    assert a.end == b.end and len(a.segments) == len(b.segments)
    for x, y in zip(a.segments, b.segments, strict=True):
        for k in ("t0", "t1", "hold", "ff_span", "motors_off"):
            assert getattr(x, k) == getattr(y, k), k
        for k in ("q_from", "q_to", "ff_from", "ff_to"):
            np.testing.assert_array_equal(getattr(x, k), getattr(y, k), err_msg=k)
        for k in ("pose", "pose_from"):
            p, q = getattr(x, k), getattr(y, k)
            assert (p is None) == (q is None), k
            if p is not None:
                np.testing.assert_array_equal(p.position, q.position)
                np.testing.assert_array_equal(p.rotation, q.rotation)
        assert (x.track is None) == (y.track is None)
        if x.track is not None:
            np.testing.assert_array_equal(x.track.robots, y.track.robots)
            assert (x.track.t0, x.track.lead) == (y.track.t0, y.track.lead)


def test_schedule_without_mujoco_is_the_setups(tmp_path):
    """The flight's length needs no MuJoCo: ``phases.schedule_of`` is the schedule ``setup``
    builds, segment for segment, bit for bit, for a plan's flight (ground start, the planned
    track, landing) and for built-in scenarios that start in the air (the elastic rest, an
    offset that re-stretches the cables, a plan of moves); and ``run.flight_end``, from the
    plan's values alone, is that schedule's end to the last bit for plans of 3 and 4 robots
    (the paper's team flown as a plate, a team file), with scenario.yaml's duration from it."""
    import yaml

    from aerotow.plan.mission import load_mission
    from aerotow.plan.run import flight_end, flight_scenario, plan_mission, write_plan
    from aerotow.sim.phases import schedule_of
    from aerotow.sim.scenario import load_scenario, scenario_from_dict
    from aerotow.sim.setup import setup

    for name in ("reorient", "square-plate"):
        plan = plan_mission(load_mission(name), unique_samples=0)
        s = write_plan(plan, tmp_path / name)
        sc = dict(flight_scenario(plan), trajectory=str(tmp_path / name / "plan.parquet"))
        sc = scenario_from_dict(sc, "scenario.yaml")
        ref = setup(sc).schedule
        _same_schedule(schedule_of(sc), ref)
        assert flight_end(plan) == ref.end
        assert s.flight_duration_s == float(np.ceil(ref.end + 0.5)) > s.duration_s + 10
        written = yaml.safe_load((tmp_path / name / "scenario.yaml").read_text())
        assert written["duration"] == s.flight_duration_s
    for name in ("hover", "pose-sequence", "free-oscillation", "lift-from-ground"):
        sc = load_scenario(name)
        _same_schedule(schedule_of(sc), setup(sc).schedule)


def _square(x):
    return x * x, os.getpid()


def _nothing():
    return None


def _refuse(x):
    raise AerotowError(f"x = {x}: refused")


class _UnpicklableError(Exception):
    def __reduce__(self):
        raise TypeError("no")


def _unpicklable(x):
    raise _UnpicklableError("a message")


def test_helper_runs_in_another_process_and_returns_errors():
    h = Helper(_square)
    h.submit(7)
    value, pid = h.result()
    assert value == 49 and pid != os.getpid()
    h = Helper(_refuse)
    h.submit(3)
    with pytest.raises(AerotowError, match="x = 3: refused"):
        h.result()
    h = Helper(_unpicklable)
    h.submit(1)
    with pytest.raises(RuntimeError, match="_UnpicklableError: a message"):
        h.result()
    import multiprocessing

    assert not multiprocessing.active_children()


def test_helper_spawns_beside_openmp_threads():
    """After a parallel kernel has started numba's OpenMP threads, a forked child that used
    OpenMP would be terminated by libgomp: the helper is spawned then, and the direct problem
    (a parallel kernel) runs in it."""
    from aerotow import _children
    from aerotow.plan.forces import ForceChecker
    from aerotow.plan.mission import load_mission
    from aerotow.plan.run import mission_team, plan_mission, unique_samples_of, uniqueness_summary

    ms = load_mission("reorient")
    chk = ForceChecker.of(mission_team(ms), ms)
    s = np.zeros(((1 << 18) + 1, chk.dim))
    s[:, 2] = 1.5
    chk.codes(s)  # the parallel route: numba's threads start
    import numba

    layer = numba.threading_layer()
    assert _children._start_method() == ("fork" if layer == "workqueue" else "spawn")
    p = plan_mission(ms, unique_samples=0)
    samples = unique_samples_of(p.timed, 3)
    h = Helper(uniqueness_summary)
    h.submit(p.team, *samples)
    assert h.result() == uniqueness_summary(p.team, *samples)


def test_helper_closed_unused_or_dead_child_falls_back():
    h = Helper(_square, preload=_nothing)
    h.close()  # nothing submitted: the child ends, nothing runs
    h = Helper(_square)
    h._proc.kill()  # a child that died before its request
    h._proc.join()
    h.submit(5)
    assert h.result() == (25, os.getpid())  # run here instead
    with Helper(_square) as h:
        h.submit(2)
        assert h.result()[0] == 4
    import multiprocessing

    assert not multiprocessing.active_children()


def test_time_limit_counts_the_planners_cpu_time():
    """A search that gets a tenth of a core (stopped 90 ms of every 100 ms: a loaded machine, in
    effect) still gets its 0.5 s limit of CPU time and finds the path it finds on a quiet machine;
    with a wall-clock limit it fails."""
    import multiprocessing
    import signal
    import threading
    import time

    from aerotow.plan.forces import ForceChecker, load_kernels
    from aerotow.plan.mission import load_mission
    from aerotow.plan.planner import plan_path
    from aerotow.plan.run import mission_team
    from aerotow.plan.space import initial_states, space_bounds

    ms = load_mission("transport-arena")
    chk = ForceChecker.of(mission_team(ms), ms, ms.limits.tracking_margin_m)
    load_kernels(chk)
    st = initial_states(chk, ms)
    sp = space_bounds(chk, ms, np.array([s[:6] for s in st]))
    quiet = plan_path(chk, sp, st, "RRTConnect", 5.0, True, 0)
    stopped = [0]

    def throttle() -> None:
        kids: list = []
        for _ in range(2000):
            kids = multiprocessing.active_children()
            if kids:
                break
            time.sleep(0.001)
        while kids and kids[0].is_alive():
            time.sleep(0.01)
            try:
                os.kill(kids[0].pid, signal.SIGSTOP)
                time.sleep(0.09)
                stopped[0] += 1
                os.kill(kids[0].pid, signal.SIGCONT)
            except ProcessLookupError:
                return

    th = threading.Thread(target=throttle)
    th.start()
    held = plan_path(chk, sp, st, "RRTConnect", 0.5, True, 0)
    th.join()
    assert stopped[0] * 0.09 > 0.5  # held for longer than the limit, in wall time
    np.testing.assert_array_equal(held.waypoints, quiet.waypoints)


def _random_team(rng, n: int):
    from aerotow.model.payload import Payload
    from aerotow.model.team import Robot, Team

    ang = 2 * np.pi * np.arange(n) / n + rng.uniform(-0.2, 0.2, n)
    r = rng.uniform(0.5, 1.0, n)
    att = np.stack([r * np.cos(ang), r * np.sin(ang), np.zeros(n)], axis=1)
    p = Payload.plate(att, float(rng.uniform(0.2, 1.0)))
    return Team(p, rng.uniform(0.8, 1.4, n), (Robot(0.5, 0.2),))


@pytest.mark.parametrize("n", [3, 4, 5, 6, 7, 8])
def test_compiled_evaluation_is_the_numpy_route_bit_for_bit(n):
    """The compiled wrench, forces, robots, finite differences, thrust and ratios of
    ``plan/_evaluate_kernel.py`` against the numpy route they replace (statics.nullspace,
    np.gradient, np.linalg.norm), on smooth random trajectories of random teams: equal to the
    last bit (einsum's two-lane order for 3-, 6- and 3n - 6-term sums included), so the repair
    makes the same plans."""
    from aerotow.model.pose import rotation_from_euler
    from aerotow.plan import _evaluate_kernel as ek
    from aerotow.plan.evaluation import _euler_rates_to_body
    from aerotow.statics.nullspace import configuration, dynamic_wrench, force_map

    rng = np.random.default_rng(n)
    team = _random_team(rng, n)
    fm = force_map(team)
    K, dt = 2001, 0.002
    t = dt * np.arange(K)[:, None]
    S = np.concatenate(
        [
            rng.normal(size=(1, 3)) + np.sin(t * rng.uniform(0.2, 2, (1, 3))),
            0.3 * np.sin(t * rng.uniform(0.2, 2, (1, 3)) + rng.uniform(0, 6, (1, 3))),
            0.05 * np.cos(t * rng.uniform(0.2, 2, (1, 3 * n - 6))),
        ],
        axis=1,
    )
    vel = np.gradient(S, dt, axis=0)
    acc = np.gradient(vel, dt, axis=0)
    R = rotation_from_euler(S[:, 3], S[:, 4], S[:, 5])
    om = _euler_rates_to_body(S[:, 3:6], vel[:, 3:6])
    ref_w = dynamic_wrench(team, R, acc[:, :3], om, np.gradient(om, dt, axis=0))
    pl = team.payload
    w = ek.dynamic_wrench(
        R, np.ascontiguousarray(acc[:, :3]), om, dt, float(pl.mass), float(team.gravity),
        np.ascontiguousarray(pl.inertia, dtype=float),
    )  # fmt: skip
    assert np.array_equal(w, ref_w)
    c = configuration(team, fm, S[:, :3], R, S[:, 6:], w)
    mr = np.array([r.mass for r in team.robots])
    got = ek.robots_and_rates(
        S, R, w, dt, np.ascontiguousarray(fm.pinv), np.ascontiguousarray(fm.null),
        np.ascontiguousarray(fm.arms), np.ascontiguousarray(team.cable_lengths, dtype=float),
        float(fm.weight), mr, float(team.gravity),
    )  # fmt: skip
    v = np.gradient(c.robots, dt, axis=0)
    a = np.gradient(v, dt, axis=0)
    v[0] = v[-1] = a[0] = a[-1] = 0.0
    thrust = np.linalg.norm(mr[None, :, None] * (a + [0.0, 0.0, team.gravity]) + c.forces, axis=2)
    for x, y in zip(
        got, (c.robots, c.attachments, c.tensions, c.forces, v, a, thrust), strict=True
    ):
        assert np.array_equal(x, y)
    vmax, amax, fmax = 0.5, 0.7, 9.0
    r = np.linalg.norm(v, axis=2).max(axis=1) / vmax
    r = np.maximum(r, np.linalg.norm(a, axis=2).max(axis=1) / amax)
    r = np.maximum(r, thrust.max(axis=1) / fmax)
    assert np.array_equal(ek.largest_ratio(got[4], got[5], got[6], vmax, amax, fmax), r)
    nan = got[6].copy()
    nan[7, 1] = np.nan  # numpy's maximum keeps a nan
    assert np.isnan(ek.largest_ratio(got[4], got[5], nan, vmax, amax, fmax)[7])


def _repair_calls(monkeypatch, mission: str) -> tuple[list, list]:
    """The arguments of the dynamic repair while ``mission`` is planned, and a list that
    counts the evaluations made from then on."""
    from aerotow.plan import timing as T  # noqa: N812
    from aerotow.plan.mission import load_mission
    from aerotow.plan.run import plan_mission

    calls, evals = [], []
    repair, evaluate = T._repair, T._evaluate

    def record(*args):
        calls.append(args)
        return repair(*args)

    def count(*args, **kw):
        evals.append(1)
        return evaluate(*args, **kw)

    monkeypatch.setattr(T, "_repair", record)
    plan_mission(load_mission(mission), unique_samples=0)
    monkeypatch.setattr(T, "_repair", repair)
    monkeypatch.setattr(T, "_evaluate", count)
    return calls, evals


@pytest.mark.parametrize("mission", ["pose-sequence", "transport-arena"])
def test_repair_shortcuts_give_the_same_law(monkeypatch, mission):
    """The repair's shortcuts (stop when the bounds repeat, a leg whose bound did not change
    keeps its law, the path derivatives once per leg, the compiled evaluation) against every
    iteration computed in full by numpy: the same evaluation and bound, bit for bit. For
    pose-sequence (four legs) the first law passes with slack nowhere to raise: the shortcut
    stops after one evaluation instead of 1 + REPAIR_PATIENCE."""
    from aerotow.plan import timing as T  # noqa: N812

    calls, evals = _repair_calls(monkeypatch, mission)
    (args,) = calls
    ev, scale = T._repair(*args)
    fast = len(evals)
    evals.clear()
    ref, ref_scale = T._repair(*args, shortcuts=False)
    # both stop REPAIR_PATIENCE iterations after the fastest law (the reference without the
    # shortcut of repeated bounds)
    assert len(evals) <= T.REPAIR_ITERS
    if mission == "pose-sequence":
        assert fast == 1 and len(evals) == 1 + T.REPAIR_PATIENCE
    else:
        assert fast == len(evals) < T.REPAIR_ITERS
    assert ev is not None and scale == ref_scale
    for f in ("t", "states", "wrench", "acc", "vel", "racc", "thrust", "leg", "u"):
        assert np.array_equal(getattr(ev, f), getattr(ref, f)), f
    for f in ("robots", "attachments", "tensions", "forces", "rotation"):
        assert np.array_equal(getattr(ev.g, f), getattr(ref.g, f)), f


def test_path_grid_gives_the_same_speed():
    """``topp`` with the path derivatives computed once (``path_grid``) is ``topp`` computing
    them itself, bit for bit, for several bounds on the same robots."""
    from aerotow.plan.timelaw import path_grid, topp

    rng = np.random.default_rng(3)
    _, d2, _, _, _, du = _grid(rng, 300, 4)
    u = np.concatenate([[0.0], np.cumsum(du)])
    Q = np.cumsum(np.cumsum(d2, axis=0), axis=0) * 1e-3 + rng.normal(size=(1, 4, 3))
    g = path_grid(Q, u)
    for scale in (1.0, 0.7, rng.uniform(0.3, 1.0, len(u))):
        for env in (0, 5):
            assert np.array_equal(
                topp(None, u, 0.8, 0.5 * scale, env, grid=g), topp(Q, u, 0.8, 0.5 * scale, env)
            )
