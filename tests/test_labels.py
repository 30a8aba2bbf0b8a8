"""Labels and messages that say what happened: single-cable rests, mirrored rests, a cable too
long or too short, one error class per failure kind, run_batch taking what run takes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from aerotow.errors import AerotowError, InfeasibleError
from aerotow.model import Pose, paper_team
from aerotow.model.pose import rotation_from_euler
from aerotow.sim.batch import run_batch
from aerotow.sim.scenario import scenario_from_dict
from aerotow.sim.setup import setup
from aerotow.statics import allocate, rests
from aerotow.statics.hanging import single_cable_families

SQUARE = [[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]]
SQUARE_ROBOTS = [
    [-0.7357, -0.7357, 2.4428],
    [0.7357, -0.7357, 2.4428],
    [0.7357, 0.7357, 2.4428],
    [-0.7357, 0.7357, 2.4428],
]


def _hanging_team():
    """The paper's payload hanging from cable 0 under robot 0, the other robots 0.5 m above their
    attachment points (slack cables)."""
    team = paper_team()
    q = np.array([[0.0, 0.0, 2.0], [3.0, 0.0, 2.0], [0.0, 3.0, 2.0]])
    hang = single_cable_families(team, q)[0]
    q[1] = hang.attachments[1] + [0.0, 0.0, 0.5]
    q[2] = hang.attachments[2] + [0.0, 0.0, 0.5]
    return team, q


def test_a_rest_hanging_from_one_cable_is_stable_but_for_its_rotation_about_the_cable():
    team, q = _hanging_team()
    found = rests(team, q)
    (hang,) = [
        r
        for r in found
        if r.equilibrium.taut.tolist() == [True, False, False] and r.equilibrium.valid
    ]
    st = hang.stability
    assert st.signature == (4, 0, 1) and st.stable and st.neutral == "rotation about cable 0"
    # the pendulum swings: four positive frequencies, the rotation about the cable has none
    assert len(st.frequencies_hz) == 4
    # the same rest with the payload above its attachment point is not stable, nor neutral
    above = [
        r for r in found if r.equilibrium.taut.tolist() == [True, False, False] and r is not hang
    ]
    assert above and all(not r.stability.stable and r.stability.neutral is None for r in above)
    # an all-taut rest has no neutral direction
    assert all(r.stability.neutral is None for r in found if r.equilibrium.taut.all())


def test_mirrored_rests_on_edge_get_the_same_flipped_label():
    team, q = _hanging_team()
    rest = next(r for r in rests(team, q) if r.equilibrium.taut.all())
    labels = []
    for roll in (np.pi / 2, -np.pi / 2, np.pi / 2 + 1e-12, 2.0, -2.0):
        eq = dataclasses.replace(rest.equilibrium, rotation=rotation_from_euler(roll, 0.0, 0.0))
        labels.append(dataclasses.replace(rest, equilibrium=eq).flipped)
    assert labels == [False, False, False, True, True]


def test_a_configuration_names_the_cable_too_long_or_too_short():
    robots = [list(r) for r in SQUARE_ROBOTS]
    robots[0][2] -= 0.15  # robot 0 nearer its attachment point: cable 0 too long
    robots[2][2] += 0.15  # robot 2 farther: cable 2 too short
    sc = scenario_from_dict(
        {"team": {"payload": {"mass": 0.4, "attachments": SQUARE}},
         "configuration": {"pose": [0, 0, 1.5, 0, 0, 0], "normalized": None, "robots": robots}}
    )  # fmt: skip
    with pytest.raises(AerotowError) as info:
        setup(sc)
    msg = str(info.value)
    assert msg.startswith("configuration: the robots do not hold the payload")
    assert "cable 0 is 0.1" in msg and "m too long" in msg.split(";")[0]
    assert "cable 2 is 0.1" in msg and "m too short" in msg.split(";")[1]
    assert "cable 1 is" not in msg and "\n" not in msg
    # a plan step is checked the same way, before anything runs
    sc = scenario_from_dict(
        {"team": {"payload": {"mass": 0.4, "attachments": SQUARE}},
         "configuration": {"pose": [0, 0, 1.5, 0, 0, 0], "normalized": None, "robots": SQUARE_ROBOTS},
         "plan": [{"pose": [0, 0, 1.5, 0, 0, 0], "robots": robots}]}
    )  # fmt: skip
    with pytest.raises(AerotowError, match=r"^plan\.0: the robots do not hold .* cable 0 is"):
        setup(sc)


def test_allocation_infeasible_bounds_raise_infeasible_error():
    team = paper_team()
    pose = Pose.from_euler([0.0, 0.0, 1.5], 0.0, 0.0, 0.0)
    with pytest.raises(InfeasibleError, match=r"lambda_max = 0\.5: 3 cables"):
        allocate(team, pose, lambda_max=0.5)
    # a contradictory request is bad input, not infeasibility
    with pytest.raises(AerotowError) as info:
        allocate(team, pose, lambda_min=1.0, lambda_max=0.5)
    assert not isinstance(info.value, InfeasibleError)


def test_run_batch_takes_what_run_takes():
    """A built-in name, as ``run`` accepts one: the same final positions as the Scenario."""
    from aerotow.sim import load_scenario

    by_name = run_batch("hover", 2, 0.5)
    by_object = run_batch(load_scenario("hover"), 2, 0.5)
    np.testing.assert_array_equal(by_name.payload_positions, by_object.payload_positions)
    with pytest.raises(AerotowError, match="not a built-in scenario"):
        run_batch("no-such-scenario", 2, 0.5)
