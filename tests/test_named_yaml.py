"""One loader of named-or-file YAML (aerotow.io.load_named_yaml): scenarios, missions, campaigns
and teams go through the same limits and the same rule for relative paths."""

from __future__ import annotations

from pathlib import Path

import pytest

from aerotow.campaign import load_campaign
from aerotow.errors import AerotowError
from aerotow.io import MAX_TEXT_BYTES, load_named_yaml
from aerotow.model import load_team
from aerotow.plan.mission import builtin_text as mission_text
from aerotow.plan.mission import load_mission
from aerotow.sim.scenario import load_scenario

TEAM = """name: tri
payload: {mass: 0.25, attachments: [[-0.5, -0.29, 0], [0.5, -0.29, 0], [0, 0.58, 0]]}
cables: {length: 1.0}
robots: {mass: 0.5, radius: 0.3}
"""


def test_paths_are_relative_to_the_file_that_names_them(tmp_path, monkeypatch):
    """A team named in a scenario or a mission, and a scenario named in a campaign, are found
    beside the file that names them, wherever the process runs."""
    sub = tmp_path / "files"
    sub.mkdir()
    (sub / "team.yaml").write_text(TEAM)
    (sub / "s.yaml").write_text("name: s\nteam: team.yaml\ntrajectory: plan/plan.parquet\n")
    # the built-in's own team line replaced (a key given twice is refused: aerotow.io.parse_yaml)
    base = mission_text("transport-arena")
    assert "\nteam: null\n" in base
    mission = base.replace("\nteam: null\n", "\nteam: team.yaml\n")
    (sub / "m.yaml").write_text(mission)
    (sub / "c.yaml").write_text("name: c\nscenario: s.yaml\nseeds: 1\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    team = str((sub / "team.yaml").resolve())
    sc = load_scenario(str(sub / "s.yaml"))
    assert sc.team == team and sc.trajectory == str((sub / "plan" / "plan.parquet").resolve())
    assert load_mission(str(sub / "m.yaml")).team == team
    assert load_campaign(sub / "c.yaml").scenario == str((sub / "s.yaml").resolve())
    assert load_team(sub / "team.yaml").n == 3
    # a built-in names nothing relative to a file
    assert load_named_yaml("hover", "scenarios", "scenario").beside("x.yaml") == "x.yaml"


@pytest.mark.parametrize(
    "load, kind",
    [(load_scenario, "scenario"), (load_mission, "mission"), (load_campaign, "campaign")],
)
def test_every_kind_reads_through_the_limits(tmp_path: Path, load, kind):
    """Not UTF-8, too large, or neither built-in nor a file: one AerotowError line each (missions
    used to read with Path.read_text and skip these limits)."""
    bad = tmp_path / "bad.yaml"
    bad.write_bytes(b"name: \xff\xfe\n")
    with pytest.raises(AerotowError, match="UTF-8"):
        load(str(bad))
    big = tmp_path / "big.yaml"
    big.write_text("#" * (MAX_TEXT_BYTES + 10))
    with pytest.raises(AerotowError, match=r"larger than|too large|MiB"):
        load(str(big))
    with pytest.raises(AerotowError, match=f"not a built-in {kind} .* and no such file"):
        load(str(tmp_path / "missing.yaml"))
