"""The Python API at its boundary: the public functions of ``aerotow.statics`` and ``aerotow.sim``
given wrong types, shapes and non-finite values (hypothesis) either work (finite results) or
refuse in one ``AerotowError`` line naming the function and the argument; never a numpy, scipy or
MuJoCo error from deep inside."""

from __future__ import annotations

import math
import os
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import aerotow.sim as sim
import aerotow.statics as statics
from aerotow.errors import AerotowError
from aerotow.model import Pose, paper_team

SCALE = max(1, int(os.environ.get("AEROTOW_FUZZ_SCALE", "1")))

TEAM = paper_team()
POSE = Pose.from_euler(np.array([0.0, 0.0, 1.5]), 0.0, 0.0, 0.0)
ATT = POSE.position + (TEAM.payload.attachments - TEAM.payload.com)
# the Fig. 9(b) robots of the paper's team, and a direct-problem placement
SOL = statics.solve_normalized(TEAM, POSE.position, POSE.rotation, -0.2724, -0.3054, -0.3054)
ROBOTS = np.asarray(SOL.robots)
W = statics.wrench_matrix(ROBOTS, ATT, POSE.position)
G = statics.gravity_wrench(TEAM.payload.mass, TEAM.gravity)

#: function name -> valid arguments (keyword), each a case the mutations start from
VALID: dict[str, dict] = {
    "cable_directions": {"robots": ROBOTS, "attachments": ATT},
    "wrench_matrix": {"robots": ROBOTS, "attachments": ATT, "com": POSE.position},
    "gravity_wrench": {"mass": TEAM.payload.mass, "gravity": TEAM.gravity},
    "solve_tensions": {"W": W, "g": G},
    "tensions_from_positions": {
        "robots": ROBOTS,
        "attachments": ATT,
        "com": POSE.position,
        "mass": TEAM.payload.mass,
        "gravity": TEAM.gravity,
    },
    "equilibrium_residual": {
        "robots": ROBOTS,
        "attachments": ATT,
        "com": POSE.position,
        "mass": TEAM.payload.mass,
        "gravity": TEAM.gravity,
        "tensions": np.asarray(SOL.tensions),
    },
    "solve_normalized": {
        "team": TEAM,
        "position": POSE.position,
        "rotation": POSE.rotation,
        "xh1": -0.2724,
        "yh1": -0.3054,
        "yh2": -0.3054,
    },
    "normalized_from_robots": {
        "team": TEAM,
        "position": POSE.position,
        "rotation": POSE.rotation,
        "robots": ROBOTS,
    },
    "min_separation": {"points": ROBOTS},
    "violations": {"robots": ROBOTS, "tensions": np.asarray(SOL.tensions)},
    "allocate": {"team": TEAM, "pose": POSE},
    "classify_points": {
        "team": TEAM,
        "pose": POSE,
        "points": np.array([[-0.2724, -0.3054, -0.3054]]),
        "limits": statics.Limits.fig9(TEAM),
    },
}

BAD_VALUES = st.one_of(
    st.sampled_from(
        [
            None,
            "x",
            b"\x00",
            {"a": 1},
            True,
            [1, "a"],
            [[1, 2], [3]],
            [],
            np.nan,
            np.inf,
            -np.inf,
            1e308,
            -1e308,
            5e-324,
            0,
            -1,
            2**70,
            np.zeros(0),
            np.zeros((2,)),
            np.zeros((4, 3)),
            np.zeros((3, 4)),
            np.zeros((2, 3, 3)),
            np.full((3, 3), np.nan),
            np.array([True, False, True]),
            np.array(["a", "b", "c"]),
            object(),
        ]
    ),
    st.floats(allow_nan=True, allow_infinity=True),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=4),
)


def _finite(x) -> bool:
    if isinstance(x, (float, int, np.floating, np.integer)) and not isinstance(x, bool):
        return math.isfinite(float(x))
    if isinstance(x, np.ndarray) and x.dtype.kind == "f":
        return bool(np.all(np.isfinite(x)))
    if isinstance(x, (tuple, list)):
        return all(_finite(v) for v in x)
    return True


def test_valid_cases_work():
    for name, kwargs in VALID.items():
        getattr(statics, name)(**kwargs)


@settings(
    max_examples=300 * SCALE,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(
    name=st.sampled_from(sorted(VALID)),
    data=st.data(),
    value=BAD_VALUES,
)
def test_statics_boundary(name, data, value):
    kwargs = dict(VALID[name])
    arg = data.draw(st.sampled_from(sorted(kwargs)))
    kwargs[arg] = value
    func = getattr(statics, name)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy warning escapes either
        try:
            out = func(**kwargs)
        except AerotowError as err:
            text = str(err)
            assert "\n" not in text and len(text) < 400, text
            assert text.startswith(f"aerotow.statics.{name}") or arg in text or "=" in text, text
            return
    assert _finite(out), (name, arg, value, out)


def test_read_only_arrays_are_accepted():
    ro = ROBOTS.copy()
    ro.flags.writeable = False
    att = ATT.copy()
    att.flags.writeable = False
    lam, res = statics.tensions_from_positions(ro, att, POSE.position, TEAM.payload.mass, 9.81)
    assert np.all(np.isfinite(lam)) and res < 1e-6


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"robots": ROBOTS, "attachments": ATT[:2]}, "has 2 rows where robots has 3"),
        ({"robots": ROBOTS[:, :2], "attachments": ATT}, "needs (..., n, 3)"),
        (
            {"robots": np.stack([ROBOTS] * 2), "attachments": np.stack([ATT] * 3)},
            "do not broadcast",
        ),
        ({"robots": "abc", "attachments": ATT}, "robots = 'abc'"),
        ({"robots": ROBOTS}, "missing a required argument"),
    ],
)
def test_shape_errors_name_the_argument(kwargs, needle):
    with pytest.raises(AerotowError) as info:
        statics.cable_directions(**kwargs)
    assert needle in str(info.value) and str(info.value).startswith(
        "aerotow.statics.cable_directions"
    )


@settings(max_examples=40 * SCALE, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    arg=st.sampled_from(["scenario", "out", "progress", "duration", "seed"]),
    value=BAD_VALUES,
)
def test_sim_run_boundary(tmp_path_factory, arg, value):
    kwargs = {"scenario": "hover", "out": None, "progress": False, "duration": 0.05, "seed": 0}
    kwargs[arg] = value
    if arg == "out" and value is not None:
        return  # an output path: covered by the CLI's output-path fuzz
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            res = sim.run(**kwargs)
        except AerotowError as err:
            assert "\n" not in str(err), str(err)
            return
    assert res.summary.sim_time_s > 0


@pytest.mark.parametrize("value", [None, 3, 1.5, ["a"], {"x": 1}, b"\xff"])
def test_load_run_and_scenario_boundary(value, tmp_path):
    for func in (sim.load_run, sim.load_scenario):
        with pytest.raises(AerotowError) as info:
            func(value)
        assert "\n" not in str(info.value)


def _plan_cases():
    import aerotow.plan as plan

    pose = Pose.from_euler(np.array([0.0, 0.0, 1.5]), 0.0, 0.0, 0.0)
    return [
        (lambda: plan.plan_mission("transport-arena"), "plan_mission: mission = "),
        (lambda: plan.load_mission(3), "load_mission: name_or_path = 3"),
        (
            lambda: plan.plan_mission(plan.load_mission("reorient"), unique_samples=2.5),
            "unique_samples = 2.5",
        ),
        (
            lambda: plan.design_frequencies(TEAM, pose, np.array([np.nan, 0.0, 0.0])),
            "free = [nan",
        ),
        (lambda: plan.design_frequencies(TEAM, pose, np.array([0.1, 0.0])), "has shape (2,)"),
        (lambda: plan.choose_configuration(TEAM, "pose", None), "pose = 'pose'"),
    ]


@pytest.mark.parametrize("k", range(6))
def test_plan_boundary(k):
    """The public functions of ``aerotow.plan`` refuse wrong types, shapes and NaN in one line
    naming the function and the argument, as the statics and sim functions do."""
    call, needle = _plan_cases()[k]
    with pytest.raises(AerotowError) as err:
        call()
    text = str(err.value)
    assert text.startswith("aerotow.plan.") and needle in text and "\n" not in text, text


def test_plan_boundary_passes_valid_arguments():
    import aerotow.plan as plan

    pose = Pose.from_euler(np.array([0.0, 0.0, 1.5]), 0.0, 0.0, 0.0)
    freqs, _, stable = plan.design_frequencies(TEAM, pose, np.array([-0.2724, -0.3054, -0.3054]))
    assert stable and np.all(np.isfinite(freqs))
