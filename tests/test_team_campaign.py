"""Campaigns over the team and the vehicle: team.payload.*, team.cables.*, team.robots.* and
vehicle.* for a scenario with an inline team, a team file or the paper's team; suggestions from
the real fields; the team's content in the run's hash."""

from __future__ import annotations

import numpy as np
import pytest

from aerotow.campaign import run as campaign_run
from aerotow.campaign.expand import expand, run_hash
from aerotow.campaign.spec import check_spec, spec_from_dict
from aerotow.cli.main import main
from aerotow.errors import AerotowError
from aerotow.sim.scenario import scenario_from_dict, scenario_team, team_to_dict

from .conftest import EXAMPLES

INLINE = """name: inline-square
duration: 1.0
team:
  name: square
  payload:
    mass: 0.4
    attachments: [[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]]
  cables: {length: 1.0}
  robots: {mass: 0.5, radius: 0.3}
configuration:
  pose: [0, 0, 1.5, 0, 0, 0]
  normalized: null
  robots: [[-0.7357, -0.7357, 2.4428], [0.7357, -0.7357, 2.4428],
           [0.7357, 0.7357, 2.4428], [-0.7357, 0.7357, 2.4428]]
"""


@pytest.mark.parametrize(
    "path, near",
    [
        ("payload.mass", "team.payload.mass"),
        ("cables.axial_stiffness", "team.cables.axial_stiffness"),
        ("team.payload.mas", "team.payload.mass"),
        ("team.cables.axial_stifness", "team.cables.axial_stiffness"),
        ("team.robot.mass", "team.robots"),
        ("vehicle.kp_at", "vehicle.kp_att"),
    ],
)
def test_team_and_vehicle_paths_are_checked_against_the_real_fields(path, near):
    with pytest.raises(AerotowError, match=f"nearest valid: '{near}'"):
        check_spec(spec_from_dict({"scenario": "hover", "grid": {path: [1.0]}}))


def test_team_paths_set_the_team_and_its_content_names_the_run(tmp_path):
    """team.* paths for the paper's team, a team file and an inline team; the runs' teams are
    written inline, so two teams that differ only inside a file get different ids."""
    (tmp_path / "inline.yaml").write_text(INLINE)
    for scenario in ("hover", str(tmp_path / "inline.yaml")):
        spec = spec_from_dict(
            {"scenario": scenario, "grid": {"team.payload.mass": [0.3, 0.5],
                                            "team.robots.mass": [0.6]}}
        )  # fmt: skip
        check_spec(spec)
        runs = expand(spec)
        teams = [scenario_team(r.to_scenario()) for r in runs]
        assert [t.payload.mass for t in teams] == [0.3, 0.5]
        assert all(r.mass == 0.6 for t in teams for r in t.robots)
        assert len({r.run_id for r in runs}) == 2 and all(
            r.run_id == run_hash(r.scenario) for r in runs
        )
        # the inertia follows the mass (an outline's inertia is derived, not copied)
        np.testing.assert_allclose(
            teams[1].payload.inertia, teams[0].payload.inertia * 5 / 3, rtol=1e-12, atol=1e-15
        )
    # a team file: its content, not its name, is in the hash
    team_file = tmp_path / "team.yaml"
    team_file.write_text((EXAMPLES / "square.yaml").read_text())
    sc = tmp_path / "file.yaml"
    sc.write_text(
        INLINE.split("team:")[0]
        + "team: team.yaml\nconfiguration:"
        + INLINE.split("configuration:")[1]
    )
    first = expand(spec_from_dict({"scenario": str(sc)}))[0]
    team_file.write_text((EXAMPLES / "square.yaml").read_text().replace("mass: 0.4", "mass: 0.45"))
    second = expand(spec_from_dict({"scenario": str(sc)}))[0]
    assert first.run_id != second.run_id and second.scenario["team"]["payload"]["mass"] == 0.45


def test_team_to_dict_round_trips_stiffness_damping_and_drag():
    from aerotow.model import team_from_dict

    sc = scenario_from_dict(
        {"team": {"payload": {"mass": 0.3, "attachments": [[0, 0, 0], [1, 0, 0], [0.5, 0.8, 0]],
                              "drag": {"quadratic": [0.2, 0.2, 0.3]}},
                  "cables": {"length": [1.0, 1.1, 0.9], "axial_stiffness": 2500.0,
                             "damping_ratio": 0.3}}}
    )  # fmt: skip
    team = scenario_team(sc)
    back = team_from_dict(team_to_dict(team))
    assert team_from_dict(team_to_dict(team, outline=True)).payload_drag == team.payload_drag
    assert back.cable_stiffness == 2500.0 and back.cable_damping_ratio == 0.3
    assert back.payload_drag == team.payload_drag and back.payload_drag.quadratic[2] == 0.3
    np.testing.assert_array_equal(back.payload.inertia, team.payload.inertia)


def test_a_campaign_over_payload_mass_and_cable_stiffness_on_an_inline_team(tmp_path, capsys):
    """2 x 2 runs of an inline four-robot team: every run ok, the hold tension follows the mass
    (tension / mass the same for every run), and `simulate --seeds` runs the same scenario."""
    (tmp_path / "inline.yaml").write_text(INLINE)
    df = campaign_run(
        {"name": "team", "scenario": str(tmp_path / "inline.yaml"), "seeds": 1,
         "grid": {"team.payload.mass": [0.3, 0.5], "team.cables.axial_stiffness": [200.0, 2000.0]},
         "metrics": ["max_tension_holds_n"]},
        tmp_path / "out", workers=1,
    )  # fmt: skip
    assert (df.status == "ok").all(), df.error.tolist()
    hold = df["max_tension_holds_n"].to_numpy()
    mass = df["team.payload.mass"].to_numpy()
    statics = df[[f"statics_tensions_n_{i}" for i in range(4)]].to_numpy().max(axis=1)
    np.testing.assert_allclose(statics / mass, statics[0] / mass[0], rtol=1e-9)
    assert hold[mass == 0.5].min() > 1.5 * hold[mass == 0.3].max()
    # no start transient: the holds' maxima are the statics plus the motion-capture jitter (1 mm
    # noise: measured +5.5%); a snap at the start gave +70%
    assert np.all(hold > statics) and np.all(hold < 1.1 * statics)
    code = main(["simulate", str(tmp_path / "inline.yaml"), "--seeds", "2", "--out",
                 str(tmp_path / "seeds"), "--no-plot"])  # fmt: skip
    capsys.readouterr()
    assert code == 0
