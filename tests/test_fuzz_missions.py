"""Mission files that ask for too much or too little: every count and size a mission can ask for
is bounded (obstacles, waypoints, sides, time limits, rates, margins, seeds) and refused by
``aerotow plan`` before any work, in one line naming the field, with no --out folder made; so are
duplicate keys and files that are not UTF-8."""

from __future__ import annotations

import time

import pytest

from .test_fuzz import run_here

BASE = "name: m\nstart: {pose: [0, 0, 1.3, 0.3, 0, 0]}\ngoal: {pose: [0, 0, 1.3, -0.3, 0, 1.5]}\n"


def _obstacles(k: int, side: float = 0.01) -> str:
    boxes = ", ".join(
        f"{{center: [{-3 + 6 * (j % 100) / 100:.3f}, {-2 + 4 * (j // 100) / 100:.3f}, 2.5], "
        f"size: [{side}, {side}, {side}]}}"
        for j in range(k)
    )
    return f"obstacles: [{boxes}]\n"


def _waypoints(k: int) -> str:
    pts = ", ".join(f"{{pose: [0, 0, 1.3, 0, 0, {0.001 * j:.4f}]}}" for j in range(k))
    return f"name: m\nstart: {{pose: [0, 0, 1.3, 0, 0, 0]}}\ngoal: {{waypoints: [{pts}]}}\n"


CASES = {
    "obstacle-1e-300": (
        BASE + "obstacles: [{center: [2, 1, 1], size: [1e-300, 1, 1]}]\n",
        "obstacles.0",
    ),
    "obstacle-1e-20": (
        BASE + "obstacles: [{center: [2, 1, 1], size: [1e-20, 1e-20, 1e-20]}]\n",
        "at least 0.001 m",
    ),
    "obstacles-10000": (BASE + _obstacles(10_000), "obstacles"),
    "waypoints-10000": (_waypoints(10_000), "goal.waypoints"),
    "time-limit-1e9": (BASE + "planner: {time_limit_s: 1.0e9}\n", "planner.time_limit_s"),
    "time-limit-1e300": (BASE + "planner: {time_limit_s: 1.0e300}\n", "planner.time_limit_s"),
    "time-limit-legs": (
        _waypoints(100).replace("name: m\n", "name: m\nplanner: {time_limit_s: 60}\n"),
        "plan for up to 6000 s",
    ),
    "a-max-1e-12": (BASE + "robot_limits: {a_max: 1.0e-12}\n", "robot_limits.a_max"),
    "v-max-1e-12": (BASE + "robot_limits: {v_max: 1.0e-12}\n", "robot_limits.v_max"),
    "rate-1e9": (BASE + "timing: {rate_hz: 1.0e9}\n", "timing.rate_hz"),
    "margin-1e-300": (BASE + "timing: {margin: 1.0e-300}\n", "timing.margin"),
    "quasi-static-1e-300": (BASE + "timing: {quasi_static_m: 1.0e-300}\n", "timing.quasi_static_m"),
    "seed-1e30": (BASE + "planner: {seed: 1.0e30}\n", "planner.seed"),
    "seed-2-70": (BASE + f"planner: {{seed: {2**70}}}\n", "planner.seed"),
    "planner-duplicate": (BASE + "planner: {seed: 1, seed: 2}\n", "'seed' given twice"),
    "top-duplicate": (BASE + "name: again\n", "'name' given twice"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_mission_bounds_refused_before_any_work(tmp_path, case):
    text, needle = CASES[case]
    f = tmp_path / "m.yaml"
    f.write_text(text)
    out = tmp_path / "out"
    t0 = time.perf_counter()
    code, stdout, err, warned = run_here(["plan", str(f), "--out", str(out)])
    assert time.perf_counter() - t0 < 20, case
    assert code == 2 and stdout == "" and err.startswith("error: ") and err.count("\n") == 1, err
    assert needle in err, (case, err)
    assert len(err) < 400 and not warned
    assert not out.exists()


@pytest.mark.parametrize(
    "data",
    [
        "name: caf\xe9\n".encode("latin-1"),
        "name: x\n".encode("utf-16"),
        bytes(range(256)),
    ],
    ids=["latin1", "utf16", "binary"],
)
def test_mission_encodings(tmp_path, data):
    f = tmp_path / "m.yaml"
    f.write_bytes(data)
    code, _, err, _ = run_here(["plan", str(f), "--out", str(tmp_path / "out")])
    assert code == 2 and err.count("\n") == 1 and "m.yaml" in err, err
    assert not (tmp_path / "out").exists()


def test_bounds_leave_the_built_in_missions_valid():
    from aerotow.plan.mission import builtin_names, load_mission

    for name in builtin_names():
        load_mission(name)
