"""A run as a user meets it: from objects built in Python, its folder (scenario.yaml, log,
summary) read back by load_run, interrupts and kills, two runs into one folder, physics that
diverge."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from aerotow.cli.main import main
from aerotow.model import Payload, Robot, Team
from aerotow.sim import RunSummary, Scenario, load_run, load_scenario, run
from aerotow.sim.columns import columns
from aerotow.sim.log import column, read_parquet
from aerotow.vehicle.params import load_quadrotor

from .conftest import EXAMPLES

SQUARE_ROBOTS = [
    [-0.7357, -0.7357, 2.4428],
    [0.7357, -0.7357, 2.4428],
    [0.7357, 0.7357, 2.4428],
    [-0.7357, 0.7357, 2.4428],
]


def _square_in_code() -> Team:
    """examples/square.yaml, built in Python."""
    att = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]], dtype=float)
    return Team(Payload.plate(att, 0.4, name="square"), np.ones(4), (Robot(0.5, 0.3),))


def _hover(**fields) -> Scenario:
    base = {
        "name": "square-hover",
        "duration": 1.5,
        "configuration": {
            "pose": [0, 0, 1.5, 0, 0, 0],
            "normalized": None,
            "robots": SQUARE_ROBOTS,
        },
    }
    return Scenario(**(base | fields))


def test_a_team_built_in_python_flies_as_its_file_does(tmp_path):
    """A Team object and QuadrotorParams in a Scenario give the run the team file and the
    vehicle overrides give (same seed: equal logs); the hover holds the statics' tensions."""
    vehicle = load_quadrotor().with_overrides(motor_tau=0.02)
    a = run(_hover(team=_square_in_code(), vehicle=vehicle), tmp_path / "a", progress=False)
    b = run(
        _hover(team=str(EXAMPLES / "square.yaml"), vehicle={"motor_tau": 0.02}),
        tmp_path / "b",
        progress=False,
    )
    log_a, sm_a = load_run(tmp_path / "a")
    log_b, _ = load_run(tmp_path / "b")
    assert log_a.equals(log_b) and a.summary.log_rows == b.summary.log_rows == len(log_a)
    # the last half second: the measured cable tensions along the cables hold the payload's
    # weight (four cables: the statics alone do not fix the tensions, the balance does)
    late = log_a[log_a.t > 1.0]
    q = np.stack([late[[f"robot{i}_{k}" for k in "xyz"]].mean().to_numpy() for i in range(4)])
    r = late[["payload_x", "payload_y", "payload_z"]].mean().to_numpy()
    team = _square_in_code()
    p = r + team.payload.attachments - team.payload.com  # level payload (checked below)
    u = (q - p) / np.linalg.norm(q - p, axis=1, keepdims=True)
    lam = np.array([late[f"tension{i}"].mean() for i in range(4)])
    net = (lam[:, None] * u).sum(axis=0)
    np.testing.assert_allclose(net, [0, 0, team.weight], atol=0.02 * team.weight)
    assert sm_a.payload_orientation_error_rms_rad < np.radians(1)


def test_scenario_yaml_reruns_the_same_run(tmp_path):
    """scenario.yaml holds every field as run (team and vehicle written out, seed and duration
    of the run): running it again gives the same log."""
    first = run(_hover(team=_square_in_code()), tmp_path / "a", progress=False, seed=3)
    resolved = load_scenario(str(tmp_path / "a" / "scenario.yaml"))
    assert resolved.seed == 3 and resolved.duration == 1.5
    assert isinstance(resolved.team.payload.inertia, list)  # the team inline, in full
    again = run(resolved, tmp_path / "b", progress=False)
    assert pq.read_table(first.log_path).equals(pq.read_table(again.log_path))
    assert again.summary.seed == 3


def test_a_team_of_different_robots_is_written_out_and_reruns(tmp_path):
    """Robots of different sizes (a list in the team file, one per attachment point): the run's
    scenario.yaml lists them, and running it again gives the same log; a list of the wrong
    length is refused in one line naming the counts."""
    from aerotow.errors import AerotowError
    from aerotow.model import team_from_dict
    from aerotow.sim.scenario import team_to_dict

    square = _square_in_code()
    robots = (Robot(0.5, 0.3), Robot(0.6, 0.25), Robot(0.5, 0.3), Robot(0.4, 0.2))
    team = Team(square.payload, square.cable_lengths, robots)
    assert team_from_dict(team_to_dict(team)).robots == robots
    assert isinstance(team_to_dict(square)["robots"], dict)  # alike: one mapping, as files say it
    first = run(_hover(team=team, duration=0.6), tmp_path / "a", progress=False)
    resolved = load_scenario(str(tmp_path / "a" / "scenario.yaml"))
    assert [r.radius for r in resolved.team.robots] == [0.3, 0.25, 0.3, 0.2]
    again = run(resolved, tmp_path / "b", progress=False)
    assert pq.read_table(first.log_path).equals(pq.read_table(again.log_path))
    bad = team_to_dict(team) | {"robots": [{"radius": 0.3}] * 3}
    with pytest.raises(AerotowError, match="3 entries for 4 attachment points") as err:
        team_from_dict(bad, "t.yaml")
    assert "\n" not in str(err.value) and str(err.value).startswith("t.yaml: robots")


def test_load_run_returns_the_schema_and_the_typed_summary(tmp_path):
    res = run("hover", tmp_path, progress=False, duration=1.2)
    log, summary = load_run(tmp_path)
    assert list(log.columns) == columns(3)
    assert isinstance(summary, RunSummary) and summary == res.summary
    assert summary.log_rows == len(log) == 121 and log.t.iloc[-1] == pytest.approx(1.2)
    # the figures' reader (Arrow buffers, no pandas) gives the same numbers
    table = read_parquet(tmp_path / "log.parquet")
    for c in columns(3):
        np.testing.assert_array_equal(column(table, c), log[c].to_numpy())
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert RunSummary.model_validate(on_disk) == summary
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]


def _start(out: Path, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "aerotow.cli.main", "simulate", "hover", "--out", str(out)]
    cmd += ["--duration", "600", "--no-plot", *extra]
    return subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def _wait(proc, cond, timeout=60.0) -> None:
    deadline = time.time() + timeout
    while not cond():
        assert proc.poll() is None and time.time() < deadline, proc.communicate()
        time.sleep(0.02)


def _stream_bytes(out: Path) -> int:
    try:
        return (out / "log.partial.arrows").stat().st_size
    except FileNotFoundError:
        return 0


MOMENTS = {
    # the command has loaded and taken the folder: the run is being set up
    "set-up": lambda out: out.exists(),
    "first second": lambda out: (out / "log.partial.arrows").exists(),
    "mid-run": lambda out: _stream_bytes(out) > 2_000_000,
}


@pytest.mark.parametrize(
    "sig, moment",
    [
        (signal.SIGINT, "set-up"),
        (signal.SIGTERM, "set-up"),
        (signal.SIGTERM, "mid-run"),
    ],
)
def test_interrupt_keeps_the_log(tmp_path, sig, moment):
    """SIGINT / SIGTERM at several moments: exit 130 / 143, one line, no traceback; once the run
    has started, a complete log.parquet and a summary marked interrupted."""
    out = tmp_path / "run"
    proc = _start(out)
    _wait(proc, lambda: MOMENTS[moment](out))
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    err = err.decode()
    assert proc.returncode == (130 if sig == signal.SIGINT else 143), err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    if "log.parquet" in err or moment != "set-up":
        log, summary = load_run(out)
        assert summary.interrupted and summary.log_rows == len(log) > 0
        assert summary.sim_time_s < 600
    assert not (out / "log.partial.arrows").exists()


@pytest.mark.parametrize("moment", ["first second", "mid-run"])
def test_after_sigkill_every_written_block_is_readable(tmp_path, moment):
    """SIGKILL: the rows of every block written before the kill are read back by load_run, and
    they are the rows an uninterrupted run of the same seed logs."""
    out = tmp_path / "killed"
    proc = _start(out)
    # the first block (500 rows, 0.3 MB) or several
    _wait(proc, lambda: _stream_bytes(out) > (300_000 if moment == "first second" else 2_000_000))
    proc.kill()
    proc.communicate(timeout=60)
    log, summary = load_run(out)
    assert summary is None and len(log) > 0 and len(log) % 500 == 0  # whole blocks
    ref = run("hover", tmp_path / "ref", progress=False, duration=(len(log) - 1) / 100)
    full = pq.read_table(ref.log_path).to_pandas()
    assert log.equals(full)


def test_a_second_run_into_the_same_folder_is_refused(tmp_path, capsys):
    """Two runs into one --out: the second exits 2 with one line naming the first's pid; the
    folder keeps only the first run's outputs. Then Ctrl-C in the first's first second: exit
    130, its log complete and its summary marked interrupted."""
    out = tmp_path / "shared"
    first = _start(out)
    _wait(first, lambda: (out / "log.partial.arrows").exists())
    code = main(["simulate", "hover", "--out", str(out), "--duration", "1", "--seed", "7"])
    _, err = capsys.readouterr()
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1, err
    assert f"pid {first.pid}" in err
    first.send_signal(signal.SIGINT)
    _, err = first.communicate(timeout=60)
    assert first.returncode == 130 and "Traceback" not in err.decode(), err
    log, summary = load_run(out)
    assert summary.interrupted and summary.seed == 0 and summary.log_rows == len(log) > 0
    assert not (out / "log.partial.arrows").exists()
    assert load_scenario(str(out / "scenario.yaml")).seed == 0
    # the first run is gone: the folder is free again
    assert main(["simulate", "hover", "--out", str(out), "--duration", "0.5", "--no-plot"]) == 0
    capsys.readouterr()


def test_diverging_physics_fails_with_one_line_and_keeps_the_log(tmp_path, capsys):
    """A push of 1e300 N (past the schema's 100 N bound, so a YAML file is refused at the edge; a
    Scenario built in Python skips that check): the run stops at the push with one error line
    naming the time and the degree of freedom and keeps the log up to then; a non-finite push or
    wind is refused before anything runs."""
    from aerotow.errors import AerotowError
    from aerotow.sim.scenario import Disturbance

    sc = tmp_path / "push.yaml"
    sc.write_text(
        "duration: 5\ndisturbances:\n  - {time: 1.0, duration: 0.1, force: [1e300, 0, 0]}\n"
    )
    code = main(["simulate", str(sc), "--out", str(tmp_path / "edge"), "--no-plot"])
    _, err = capsys.readouterr()
    assert code == 2 and err.count("\n") == 1 and "disturbances.0.force.0" in err, err
    push = Disturbance.model_construct(
        time=1.0, duration=0.1, force=[1e300, 0.0, 0.0], target="payload"
    )
    scenario = load_scenario("hover").model_copy(update={"duration": 5.0, "disturbances": [push]})
    out = tmp_path / "run"
    with pytest.raises(AerotowError, match=r"diverged by t = 1\.0") as info:
        run(scenario, out, progress=False)
    assert "\n" not in str(info.value) and "joint payload" in str(info.value)
    log, summary = load_run(out)
    assert summary.diverged and 1.0 <= log.t.iloc[-1] < 1.05
    assert np.isfinite(log.to_numpy()).all()
    for text in (
        "disturbances:\n  - {time: 1.0, force: [.nan, 0, 0]}\n",
        "wind: {force: [0, .inf, 0]}\n",
    ):
        sc.write_text(text)
        code = main(["simulate", str(sc), "--out", str(tmp_path / "bad"), "--no-plot"])
        _, err = capsys.readouterr()
        assert code == 2 and err.count("\n") == 1 and "finite" in err, err
        assert not (tmp_path / "bad").exists()
