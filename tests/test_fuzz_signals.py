"""Signals and concurrency on the newer surfaces: a child process ends with its parent (the OMPL
planner's forked child after a SIGKILL of ``plan``), an output is complete or absent (a replay
killed while it writes), every writer of a result folder takes its lock, and a folder holds one
kind of result (a command refuses a folder holding another's). Real processes, real signals."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from .test_fuzz import run_here
from .test_fuzz_campaign import _alive

SRC = Path(__file__).resolve().parent.parent / "src"
ENV = {**os.environ, "PYTHONPATH": str(SRC)}


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    from aerotow.sim.runner import run as run_scenario

    out = tmp_path_factory.mktemp("run") / "hover"
    run_scenario("hover", out, progress=False, duration=1.0)
    return out


def test_sigkill_of_the_planner_parent_ends_its_child(tmp_path):
    """RRT* uses its whole time limit (60 s here) in a forked child; the parent is killed outright
    after the child started: the child goes with it, within seconds."""
    script = textwrap.dedent(
        """
        import numpy as np, sys
        from aerotow.model import paper_team
        from aerotow.plan.forces import ForceChecker
        from aerotow.plan.mission import load_mission
        from aerotow.plan.planner import plan_path
        from aerotow.plan.space import initial_states, space_bounds
        ms = load_mission("reorient")
        chk = ForceChecker.of(paper_team(), ms)
        st = initial_states(chk, ms)
        sp = space_bounds(chk, ms, np.array([s[:6] for s in st]))
        print("planning", flush=True)
        plan_path(chk, sp, st, "RRTstar", time_limit=60.0)
        """
    )
    p = subprocess.Popen(
        [sys.executable, "-c", script],
        stdout=subprocess.PIPE,
        env=ENV,
        start_new_session=True,
    )
    try:
        assert p.stdout.readline().strip() == b"planning"
        deadline = time.monotonic() + 30
        while len(_alive(p.pid, wait_s=0)) < 2:  # the parent and its planning child
            assert time.monotonic() < deadline, "the planning child never started"
            time.sleep(0.1)
        os.kill(p.pid, signal.SIGKILL)
        p.wait(timeout=10)
        assert _alive(p.pid, wait_s=10) == [], "the planning child outlived its parent"
    finally:
        if p.poll() is None:
            p.kill()
        for pid in _alive(p.pid, wait_s=0):
            os.kill(int(pid), signal.SIGKILL)


@pytest.mark.parametrize("delay", [0.8, 1.6, 2.4, 3.2])
def test_killed_replay_leaves_its_page_complete_or_absent(run_folder, tmp_path, delay):
    import shutil

    folder = tmp_path / "run"
    shutil.copytree(run_folder, folder)
    p = subprocess.Popen(
        [sys.executable, "-m", "aerotow.cli.main", "replay", str(folder)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=ENV,
    )
    time.sleep(delay)
    p.kill()
    p.wait(timeout=10)
    page = folder / "replay.html"
    if page.exists():
        text = page.read_text()
        assert text.endswith("</html>\n") and "aerotow-data" in text
    # no partial page under the name a browser opens; a killed writer's temporary file is
    # hidden (a dot name) and is no result
    assert all(p.name.startswith(".") or p.name in _RUN_FILES for p in folder.iterdir())


_RUN_FILES = {"log.parquet", "summary.json", "scenario.yaml", "replay.html"}


def _hold(folder: Path) -> subprocess.Popen:
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys\nfrom aerotow.sim.outdir import claim\nwith claim(sys.argv[1]):\n"
            "    print('held', flush=True)\n    sys.stdin.read()\n",
            str(folder),
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env=ENV,
    )
    assert holder.stdout.readline().strip() == "held"
    return holder


def test_replay_and_report_take_the_folders_lock(run_folder, tmp_path):
    """While another command writes the run folder (here: holds its lock), replay and report
    refuse it in one line naming that command's pid, and write nothing."""
    import shutil

    folder = tmp_path / "run"
    shutil.copytree(run_folder, folder)
    holder = _hold(folder)
    try:
        for command in ("replay", "report"):
            code, _, err, _ = run_here([command, str(folder)])
            assert code == 2 and err.count("\n") == 1 and f"pid {holder.pid}" in err, err
        assert not (folder / "replay.html").exists() and not (folder / "report.html").exists()
    finally:
        holder.stdin.close()
        holder.wait(timeout=30)
    code, _, err, _ = run_here(["replay", str(folder)])
    assert code == 0, err
    assert not (folder / ".aerotow.lock").exists()


def _plan_folder(path: Path, run_folder: Path) -> Path:
    import pyarrow.parquet as pq

    path.mkdir()
    t = pq.read_table(run_folder / "log.parquet")
    pq.write_table(t, path / "plan.parquet")
    (path / "plan.json").write_text("{}")
    return path


def test_a_folder_holds_one_kind_of_result(run_folder, tmp_path):
    """simulate into a plan folder, plan or a campaign into a run folder, simulate into a
    campaign folder: refused in one line naming what is there; nothing changed."""
    import shutil

    plan = _plan_folder(tmp_path / "plan", run_folder)
    run = tmp_path / "run"
    shutil.copytree(run_folder, run)
    campaign = tmp_path / "campaign"
    campaign.mkdir()
    (campaign / "campaign.json").write_text("{}")
    spec = tmp_path / "c.yaml"
    spec.write_text("name: c\nscenario: hover\nset: {duration: 0.3}\n")
    before = {d: sorted(p.name for p in d.iterdir()) for d in (plan, run, campaign)}
    cases = [
        (["simulate", "hover", "--out", str(plan), "--duration", "0.3"], "holds a plan"),
        (["plan", "reorient", "--out", str(run)], "holds a run"),
        (["campaign", str(spec), "--out", str(run)], "holds a run"),
        (["simulate", "hover", "--out", str(campaign), "--duration", "0.3"], "holds a campaign"),
        (["simulate", "hover", "--out", str(plan), "--seeds", "2"], "holds a plan"),
    ]
    for argv, needle in cases:
        code, _, err, _ = run_here(argv)
        assert code == 2 and err.count("\n") == 1 and needle in err, (argv, err)
    after = {d: sorted(p.name for p in d.iterdir()) for d in (plan, run, campaign)}
    assert after == before


def test_a_new_run_replaces_the_old_one_whole(run_folder, tmp_path):
    """simulate into a folder holding an earlier run and its replay: the old replay.html (a page
    of the other run) does not stay beside the new log."""
    import shutil

    folder = tmp_path / "run"
    shutil.copytree(run_folder, folder)
    assert run_here(["replay", str(folder)])[0] == 0
    code, _, err, _ = run_here(
        ["simulate", "hover", "--out", str(folder), "--duration", "0.5", "--no-plot", "--json"]
    )
    assert code == 0, err
    assert not (folder / "replay.html").exists()


def test_an_interrupt_while_the_temporary_file_is_made_leaves_nothing(tmp_path, monkeypatch):
    """Ctrl-C landing inside ``mkstemp`` after it created the file (where the figure process's
    SIGTERM once left ``.run.png.*.tmp`` behind): the interrupt is raised where the file is
    removed, so it still ends the write, and nothing is left in the folder. SIGTERM too."""
    import signal as _signal
    import tempfile as _tempfile

    from aerotow.io import atomic_write

    real = _tempfile.mkstemp
    for sig, exc in ((_signal.SIGINT, KeyboardInterrupt), (_signal.SIGTERM, SystemExit)):

        def mkstemp_then_signal(*a, sig=sig, **k):
            fd, name = real(*a, **k)
            _signal.raise_signal(sig)  # the file exists; mkstemp has not returned yet
            return fd, name

        def terminated(signum, frame):
            raise SystemExit(128 + signum)

        old = _signal.signal(_signal.SIGTERM, terminated)
        monkeypatch.setattr(_tempfile, "mkstemp", mkstemp_then_signal)
        try:
            with pytest.raises(exc):
                atomic_write(tmp_path / "x.bin", lambda f: f.write(b"data"))
        finally:
            monkeypatch.setattr(_tempfile, "mkstemp", real)
            _signal.signal(_signal.SIGTERM, old)
        assert list(tmp_path.iterdir()) == []
