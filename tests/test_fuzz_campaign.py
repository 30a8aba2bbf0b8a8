"""Hostile campaigns: scheduler addresses, sizes, seeds, duplicate keys, encodings, interrupts at
any moment and status lines for a stderr that is not a terminal. Every refusal is one line, comes
before anything is created (no --out folder), and within seconds; real Dask clusters where a
campaign runs."""

from __future__ import annotations

import io
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from aerotow.errors import AerotowError

from .test_fuzz import run_here

SRC = Path(__file__).resolve().parent.parent / "src"
BASE = "name: c\nscenario: hover\nset: {duration: 0.3}\n"


def _refused(argv, needle, limit_s=10.0):
    t0 = time.perf_counter()
    code, out, err, warned = run_here(argv)
    took = time.perf_counter() - t0
    assert code == 2, f"{argv}: exit {code}; {err[-300:]!r}"
    assert out == "" and err.startswith("error: ") and err.count("\n") == 1, err
    assert needle in err, f"{err!r} does not name {needle!r}"
    assert not warned, warned
    assert took < limit_s, f"{argv}: refused after {took:.1f} s"
    return err


@pytest.mark.parametrize(
    ("address", "needle"),
    [
        ("garbage", "port"),
        ("", "needs an address"),
        ("   ", "needs an address"),
        ("http://127.0.0.1:1", "scheme 'http'"),
        ("tcp://127.0.0.1:1", "cannot connect"),
        ("127.0.0.1:1", "cannot connect"),
        ("tcp://127.0.0.1:99999", "Port out of range"),
        ("tcp://127.0.0.1:0", "port in [1, 65535]"),
        ("tcp://127.0.0.1:x", "not an address"),
        ("tcp://:8786", "not an address"),
        ("tcp://127.0.0.1:1/path", "not an address"),
    ],
)
def test_scheduler_address_refused_in_one_line_and_nothing_created(tmp_path, address, needle):
    spec = tmp_path / "c.yaml"
    spec.write_text(BASE)
    out = tmp_path / "out"
    _refused(["campaign", str(spec), "--out", str(out), "--scheduler", address], needle)
    assert not out.exists()


def test_unreachable_scheduler_from_python(tmp_path):
    from aerotow.campaign import run as campaign_run

    with pytest.raises(AerotowError, match="cannot connect") as info:
        campaign_run({"scenario": "hover"}, tmp_path / "out", scheduler="tcp://127.0.0.1:1")
    assert "\n" not in str(info.value) and not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        # 10^6 combinations: refused with the size, before any scenario is built
        (
            "grid: {rates.latency_s: ["
            + ", ".join(str(k * 1e-5) for k in range(1000))
            + "], noise.position_m: ["
            + ", ".join(str(k * 1e-6) for k in range(1000))
            + "]}\n",
            "1,000,000 runs",
        ),
        ("random: {n: 1000000000, fields: {rates.latency_s: {uniform: [0, 0.01]}}}\n", "random.n"),
        (
            "random: {n: 10, seed: -1, fields: {rates.latency_s: {uniform: [0, 0.01]}}}\n",
            "random.seed",
        ),
        (
            "random: {n: 10, seed: 1e30, fields: {rates.latency_s: {uniform: [0, 0.01]}}}\n",
            "random.seed",
        ),
        ("seeds: 1000000000\n", "seeds"),
        ("seeds: [-1, 2]\n", "seeds"),
        ("grid: {seed: [1, 2]}\nseeds: 3\n", "grid.seed and seeds"),
        ("zip: {seed: [1, 2]}\nseeds: [4, 5]\n", "zip.seed and seeds"),
    ],
)
def test_campaign_sizes_and_seeds_refused_up_front(tmp_path, text, needle):
    spec = tmp_path / "c.yaml"
    spec.write_text(BASE + text)
    out = tmp_path / "out"
    _refused(["campaign", str(spec), "--out", str(out)], needle, limit_s=5.0)
    assert not out.exists()


@pytest.mark.parametrize("workers", ["1000000", "0", "-3", "100000000000000000000"])
def test_workers_bounded(tmp_path, workers):
    spec = tmp_path / "c.yaml"
    spec.write_text(BASE)
    out = tmp_path / "out"
    _refused(["campaign", str(spec), "--out", str(out), "--workers", workers], "workers")
    assert not out.exists()


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("name: a\nname: b\nscenario: hover\n", "'name'"),
        ("scenario: hover\nset: {duration: 1.0, duration: 2.0}\n", "'duration'"),
        (
            "scenario: hover\ngrid:\n  rates.latency_s: [0.0]\n  rates.latency_s: [0.01]\n",
            "'rates.latency_s'",
        ),
    ],
)
def test_duplicate_keys_refused_naming_the_key(tmp_path, text, key):
    spec = tmp_path / "c.yaml"
    spec.write_text(text)
    err = _refused(["campaign", str(spec), "--out", str(tmp_path / "out")], key)
    assert "twice" in err and not (tmp_path / "out").exists()


def test_duplicate_keys_refused_in_every_yaml():
    """The one YAML parser (aerotow.io.parse_yaml) refuses them, so every file type does: a
    scenario, a team, a mission."""
    from aerotow.io import parse_yaml
    from aerotow.model.team_file import team_from_dict  # noqa: F401  (it reads through parse_yaml)

    for text in ("a: 1\na: 2\n", "planner: {seed: 1, seed: 2}\n", "- {x: 1, x: 1}\n"):
        with pytest.raises(AerotowError, match="given twice"):
            parse_yaml(text, "f.yaml")
    # merge keys and equal-looking keys of other types are not duplicates
    assert parse_yaml("b: &b {x: 1}\nc: {<<: *b, x: 2}\n", "f.yaml") == {
        "b": {"x": 1},
        "c": {"x": 2},
    }
    assert parse_yaml("1: a\n'1': b\n", "f.yaml") == {1: "a", "1": "b"}


@pytest.mark.parametrize(
    "data",
    [
        "name: caf\xe9\nscenario: hover\n".encode("latin-1"),
        "name: x\nscenario: hover\n".encode("utf-16"),
        bytes(range(256)),
    ],
    ids=["latin1", "utf16", "binary"],
)
def test_campaign_file_encodings(tmp_path, data):
    spec = tmp_path / "c.yaml"
    spec.write_bytes(data)
    _refused(["campaign", str(spec), "--out", str(tmp_path / "out")], "c.yaml")
    assert not (tmp_path / "out").exists()


def test_seed_paths_are_what_the_runs_use(tmp_path):
    """A grid over ``seed`` and a dotted ``set: {seed: ...}`` give each run that seed (the
    scenario the run is given, and its row), instead of the seeds block's."""
    from aerotow.campaign import expand, load_campaign

    spec = tmp_path / "c.yaml"
    spec.write_text(BASE.replace("set: {duration: 0.3}", "set: {duration: 0.3, seed: 7}"))
    runs = expand(load_campaign(spec))
    assert [r.seed for r in runs] == [7] and runs[0].scenario["seed"] == 7
    spec.write_text(BASE + "grid: {seed: [3, 5]}\n")
    runs = expand(load_campaign(spec))
    assert [r.seed for r in runs] == [3, 5]
    assert [r.scenario["seed"] for r in runs] == [3, 5]
    assert len({r.run_id for r in runs}) == 2


def test_grid_over_seed_runs(tmp_path):
    """The campaign itself (a real local cluster): two runs, seeds 3 and 5, the table's seed column
    and each run's scenario.yaml agree."""
    import yaml

    from aerotow.campaign import run as campaign_run

    spec = tmp_path / "c.yaml"
    spec.write_text(BASE + "grid: {seed: [3, 5]}\n")
    df = campaign_run(str(spec), tmp_path / "out", workers=1)
    assert list(df["status"]) == ["ok", "ok"] and list(df["seed"]) == [3, 5]
    assert list(df.columns).count("seed") == 1
    for rid, seed in zip(df["run_id"], df["seed"], strict=True):
        sc = yaml.safe_load((tmp_path / "out" / "runs" / rid / "scenario.yaml").read_text())
        assert sc["seed"] == seed


def test_team_file_set_in_a_campaign_is_found_beside_it(tmp_path, monkeypatch):
    """``set: {team: t.yaml}`` names a file beside the campaign file, wherever the command runs."""
    import shutil

    from aerotow.campaign import expand, load_campaign

    from .conftest import EXAMPLES

    folder = tmp_path / "study"
    folder.mkdir()
    shutil.copy(EXAMPLES / "triangle-offset.yaml", folder / "t.yaml")
    (folder / "c.yaml").write_text("name: c\nscenario: hover\nset: {duration: 0.3, team: t.yaml}\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    spec = load_campaign(folder / "c.yaml")
    assert Path(spec.set["team"]) == (folder / "t.yaml").resolve()
    runs = expand(spec)
    assert Path(runs[0].scenario["team"]) == (folder / "t.yaml").resolve()


def test_status_lines_for_a_stderr_that_is_not_a_terminal():
    """At least one line every interval whatever the main thread waits on (here: a sleep), with
    runs done / total, elapsed and estimated remaining."""
    from aerotow.campaign.status import StatusLines

    stream = io.StringIO()
    status = StatusLines(10, stream=stream, every=0.05)
    status.start("starting 2 local worker processes")
    time.sleep(0.3)
    status.runs_started()
    status.update(4, 1)
    time.sleep(0.3)
    status.stop(final=True)
    lines = stream.getvalue().splitlines()
    assert lines[0] == "campaign: starting 2 local worker processes"
    assert sum("starting 2 local worker processes," in ln for ln in lines) >= 2
    runs = [ln for ln in lines if "5 of 10 runs done (4 ok, 1 failed)" in ln]
    assert len(runs) >= 3 and all("elapsed, about" in ln and "remaining" in ln for ln in runs)
    n = len(stream.getvalue())
    time.sleep(0.15)
    assert len(stream.getvalue()) == n  # stopped: silent


def _campaign_process(spec: Path, out: Path, *extra: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "aerotow.cli.main",
            "campaign",
            str(spec),
            "--out",
            str(out),
            "--workers",
            "2",
            *extra,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
        start_new_session=True,  # a process group, as a terminal's Ctrl-C reaches it
    )


def test_campaign_piped_says_what_it_does(tmp_path):
    spec = tmp_path / "c.yaml"
    spec.write_text("name: c\nscenario: hover\nseeds: 3\nset: {duration: 0.5}\n")
    p = _campaign_process(spec, tmp_path / "out")
    _, err = p.communicate(timeout=240)
    lines = err.decode().splitlines()
    assert p.returncode == 0, lines
    assert lines[0] == "campaign: 3 runs to do; starting 2 local worker processes"
    assert lines[-1].startswith("campaign: 3 of 3 runs done (3 ok, 0 failed)"), lines
    assert all(ln.startswith("campaign: ") for ln in lines), lines


@pytest.mark.parametrize("delay", [0.6, 3.0, 7.0])
def test_ctrl_c_at_any_moment_ends_in_one_line(tmp_path, delay):
    """SIGINT to the whole process group (what Ctrl-C in a terminal does: the Dask workers get it
    too) while the campaign loads, while its cluster starts, while it runs: exit 130, one line
    (beside the status lines), no worker traceback, no process left."""
    spec = tmp_path / "c.yaml"
    # 600 s runs (about 5 s each at 100x real time): still running at the last delay on a quiet
    # machine, where 30 s runs had all finished by then and the signal found nothing to stop
    spec.write_text("name: c\nscenario: hover\nseeds: 6\nset: {duration: 600.0}\n")
    p = _campaign_process(spec, tmp_path / "out")
    time.sleep(delay)
    assert p.poll() is None, "the campaign ended before the interrupt: lengthen its runs"
    os.killpg(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=60)
    lines = [ln for ln in err.decode().splitlines() if not ln.startswith("campaign: ")]
    assert p.returncode == 130, err.decode()[-2000:]
    assert len(lines) == 1 and lines[0].startswith("interrupted"), err.decode()[-2000:]
    assert _alive(p.pid) == [], "processes of the campaign left running"


def _alive(group: int, wait_s: float = 15.0) -> list[str]:
    """Processes of a process group still running (zombies awaiting their reaper aside), after
    waiting up to ``wait_s``."""
    deadline = time.monotonic() + wait_s
    while True:
        left = []
        for entry in Path("/proc").iterdir():
            if not entry.name.isdigit():
                continue
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == group and fields[0] != "Z":
                left.append(entry.name)
        if not left or time.monotonic() > deadline:
            return left
        time.sleep(0.2)


def test_no_port_warning_while_another_cluster_holds_8787(tmp_path):
    """A campaign while port 8787 (Dask's dashboard default) is taken: no multi-line warning."""
    spec = tmp_path / "c.yaml"
    spec.write_text(BASE)
    holder = socket.socket()
    try:
        holder.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            holder.bind(("0.0.0.0", 8787))
            holder.listen(1)
        except OSError:
            pass  # another program holds it already: the case itself
        code, out, err, warned = run_here(
            ["campaign", str(spec), "--out", str(tmp_path / "out"), "--json"]
        )
    finally:
        holder.close()
    assert code == 0, err
    assert not [w for w in warned if "8787" in w or "already in use" in w], warned
    assert "8787" not in err and "already in use" not in err
    assert json.loads(out)["ok"] == 1


def _tmpfs(tmp_path, size: str):
    mount = tmp_path / "small"
    mount.mkdir()
    p = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(mount)], capture_output=True
    )
    if p.returncode != 0:
        pytest.skip("cannot mount a small tmpfs here (needs root)")
    return mount


@pytest.fixture
def small_fs(tmp_path):
    """A 400 kB file system (tmpfs), where a campaign of a few runs fills the disk."""
    mount = _tmpfs(tmp_path, "400k")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


@pytest.fixture
def tiny_fs(tmp_path):
    """A 64 kB file system: room for a workspace mask, not for its figure too."""
    mount = _tmpfs(tmp_path, "64k")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


def test_full_disk_workspace_writes_whole_files_or_none(tiny_fs):
    """``workspace --out --plot`` into 64 kB: the mask fits and is whole (it loads, every
    array), the figure does not: one line naming it, exit 2, and no partial or temporary file."""
    import numpy as np

    code, stdout, err, _ = run_here(
        [
            "workspace",
            "--grid",
            "151",
            "--out",
            str(tiny_fs / "map.npz"),
            "--plot",
            str(tiny_fs / "map.png"),
        ]
    )
    assert code == 2 and stdout == "", err
    assert len(err.strip().splitlines()) == 1 and "map.png" in err and "No space left" in err, err
    assert sorted(p.name for p in tiny_fs.iterdir()) == ["map.npz"]
    with np.load(tiny_fs / "map.npz") as d:
        assert d["mask"].shape == (151, 151, 151)


def test_full_disk_stops_the_campaign_without_a_partial_table(small_fs, tmp_path):
    """Runs fail for want of space: the campaign stops in one line saying how many finished,
    keeps them (a run again resumes), and writes no results.parquet of the part done."""
    spec = tmp_path / "c.yaml"
    spec.write_text("name: c\nscenario: hover\nseeds: 8\nset: {duration: 2.0}\n")
    out = small_fs / "out"
    code, stdout, err, _ = run_here(["campaign", str(spec), "--out", str(out), "--workers", "2"])
    lines = [ln for ln in err.splitlines() if not ln.startswith("campaign: ")]
    assert code == 2 and stdout == "", err
    assert len(lines) == 1 and "no space left on the device" in lines[0], err
    assert not (out / "results.parquet").exists()
    # every run folder kept is a whole run; no temporary folder is left
    for run in (out / "runs").iterdir():
        assert not run.name.startswith(".") and (run / "summary.json").is_file()
