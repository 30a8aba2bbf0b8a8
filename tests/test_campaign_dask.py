"""The campaign engine on real Dask clusters: a worker killed by PID mid-campaign, a client
killed and restarted, the same campaign twice, an external scheduler by address, Ctrl-C, and
``simulate --seeds`` as a campaign over seeds. Each compares against runs done alone."""

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import psutil
import pytest
import yaml

from aerotow.campaign import expand, run, spec_from_dict, summary_numbers
from aerotow.campaign.table import TIMING_COLUMNS, same_results
from aerotow.cli.main import main
from aerotow.sim.runner import run as run_alone


def _alone(r, folder: Path) -> dict[str, float]:
    """The numbers of the same resolved scenario run here, in this process."""
    sm = run_alone(r.to_scenario(), folder / r.run_id, progress=False).summary
    return {k: v for k, v in summary_numbers(sm).items() if k not in TIMING_COLUMNS}


def _null(v):
    """A metric that did not happen: None in the summary, NaN (or <NA>) in the table."""
    return None if v is None or v is pd.NA or (isinstance(v, float) and v != v) else v


def _assert_rows_equal_runs_alone(df: pd.DataFrame, spec, folder: Path) -> None:
    runs = expand(spec)
    assert list(df["run_id"]) == [r.run_id for r in runs]
    for r, (_, row) in zip(runs, df.iterrows(), strict=True):
        assert row["status"] == "ok" and row["seed"] == r.seed
        want = {k: _null(v) for k, v in _alone(r, folder).items()}
        got = {k: _null(row[k]) for k in want}
        assert got == want, r.run_id  # bit for bit, every number but the wall time


def _workers_of_this_process() -> list[psutil.Process]:
    """The local cluster's worker processes: spawned children of this process."""
    out = []
    for p in psutil.Process().children():
        try:
            if any("spawn_main" in part for part in p.cmdline()):
                out.append(p)
        except psutil.Error:
            continue  # gone, or a zombie of an earlier test
    return out


def test_a_worker_killed_mid_campaign_loses_nothing(tmp_path):
    """SIGKILL one worker process (by its PID) while runs are in progress: Dask re-runs its run
    on the other worker, the nanny restarts it, and every row equals the run done alone."""
    spec = spec_from_dict(
        {"name": "kill", "scenario": "hover", "seeds": 6, "set": {"duration": 4.0}}
    )
    out = tmp_path / "c"
    killed: dict = {}

    def killer():
        deadline = time.time() + 60
        while time.time() < deadline:
            busy = list((out / "runs").glob(".*.tmp")) if (out / "runs").exists() else []
            workers = _workers_of_this_process()
            if busy and len(workers) == 2:
                killed["in_progress"] = {p.name.split(".")[1] for p in busy}
                killed["pid"] = workers[0].pid
                os.kill(workers[0].pid, signal.SIGKILL)
                return
            time.sleep(0.01)

    th = threading.Thread(target=killer)
    th.start()
    df = run(spec, out, workers=2)
    th.join()
    assert killed, "no run was seen in progress"
    info = json.loads((out / "campaign.json").read_text())
    assert info["ok"] == 6 and info["failed"] == 0 and info["missing"] == 0
    for rid in killed["in_progress"]:
        assert (out / "runs" / rid / "summary.json").is_file()  # re-done elsewhere
    assert not list((out / "runs").glob(".*"))  # no partial run left behind
    _assert_rows_equal_runs_alone(df, spec, tmp_path / "alone")


SCRIPT = """
import json, sys
from aerotow.campaign import run
df = run(sys.argv[1], sys.argv[2], workers=1)
print(json.dumps({"rows": len(df)}))
"""


def test_killed_client_resumes_without_rerunning_and_repeats_its_table(tmp_path):
    """A campaign from a script piped to ``python -`` (no __main__ guard): SIGKILL the client and
    its workers part-way, start it again: it runs only what was not done (finished folders
    untouched) and its table equals the same campaign run from scratch elsewhere."""
    spec_file = tmp_path / "c.yaml"
    spec_file.write_text(
        yaml.safe_dump(
            {
                "name": "resume",
                "scenario": "hover",
                "seeds": 3,
                "set": {"duration": 2.0},
                "grid": {"noise.position_m": [0.001, 0.003]},
                "metrics": ["payload_position_error_rms_m"],
            }
        )
    )
    out = tmp_path / "out"
    cmd = [sys.executable, "-", str(spec_file), str(out)]
    proc = subprocess.Popen(
        cmd,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    proc.stdin.write(SCRIPT.encode())
    proc.stdin.close()
    deadline = time.time() + 90
    done: list[Path] = []
    while time.time() < deadline and len(done) < 2 and proc.poll() is None:
        done = list((out / "runs").glob("*/summary.json")) if (out / "runs").exists() else []
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    done = list((out / "runs").glob("*/summary.json"))
    assert 2 <= len(done) < 6, proc.stderr.read().decode()[-2000:]
    before = {p: (p.stat().st_ino, p.stat().st_mtime_ns) for p in done}
    again = subprocess.run(cmd, input=SCRIPT.encode(), capture_output=True, timeout=120)
    assert again.returncode == 0, again.stderr.decode()[-2000:]
    assert json.loads(again.stdout) == {"rows": 6}
    info = json.loads((out / "campaign.json").read_text())
    assert info["already_done"] == len(done) and info["executed"] == 6 - len(done)
    assert {p: (p.stat().st_ino, p.stat().st_mtime_ns) for p in done} == before
    assert not list((out / "runs").glob(".*"))  # the killed runs' partial folders are gone
    first = pd.read_parquet(out / "results.parquet")
    fresh = run(spec_file, tmp_path / "fresh", workers=1)
    assert same_results(first, fresh) and len(fresh) == 6 and (fresh["status"] == "ok").all()
    assert not first["wall_time_s"].equals(fresh["wall_time_s"])  # really run twice
    assert (out / "plots" / "payload_position_error_rms_m__noise.position_m.png").is_file()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=15)


def test_external_scheduler_by_address_and_a_failing_run(tmp_path, capsys):
    """``dask scheduler`` and ``dask worker`` started here on 127.0.0.1: the CLI runs the campaign
    there by address; a run that raises is recorded with its one-line error and the rest go on."""
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    procs = [
        subprocess.Popen(
            [*dask, "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        procs.append(
            subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", addr, "--nworkers", "2"]
                + ["--nthreads", "1", "--no-dashboard"],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        from distributed import Client

        deadline = time.time() + 60
        while True:
            try:
                with Client(addr, timeout="2s") as c:
                    if len(c.nthreads()) == 2:
                        pids = c.run(os.getpid)
                        break
            except OSError:
                pass
            assert time.time() < deadline, "the external cluster did not start"
            time.sleep(0.3)
        spec = {
            "name": "external",
            "scenario": "hover",
            "seeds": 2,
            "set": {"duration": 2.0},
            "grid": {"team": [None, str(tmp_path / "missing-team.yaml")]},
        }
        (tmp_path / "c.yaml").write_text(yaml.safe_dump(spec))
        out = tmp_path / "out"
        code = main(
            ["campaign", str(tmp_path / "c.yaml"), "--out", str(out), "--scheduler", addr, "--json"]
        )
        text = capsys.readouterr().out
        assert code == 1  # some runs failed
        info = json.loads(text)
        assert text.count("\n") == 1 and info["scheduler"] == addr and info["workers"] == 2
        assert info["ok"] == 2 and info["failed"] == 2
        df = pd.read_parquet(out / "results.parquet")
        # the status column holds RunStatus's values as plain text (the typed results came back
        # from the workers pickled)
        import pyarrow.parquet as pq

        from aerotow.campaign import RunStatus

        kind = pq.read_schema(out / "results.parquet").field("status").type
        assert str(kind) in ("string", "large_string"), kind
        assert sorted(df["status"]) == ["failed", "failed", "ok", "ok"]
        assert {s.value for s in RunStatus} == {"ok", "failed"}
        bad = df[df["status"] == "failed"]
        assert len(bad) == 2 and all(
            "missing-team.yaml" in e and "\n" not in e for e in bad["error"]
        )
        assert bad["payload_position_error_rms_m"].isna().all()
        ok = df[df["status"] == "ok"]
        runs = [r for r in expand(spec_from_dict(spec)) if r.values["team"] is None]
        for r, (_, row) in zip(runs, ok.iterrows(), strict=True):
            want = {k: _null(v) for k, v in _alone(r, tmp_path / "alone").items()}
            assert {k: _null(row[k]) for k in want} == want
        assert len(set(pids.values())) == 2
        assert not [p for p in psutil.Process().children() if p.pid in pids.values()]
    finally:
        _stop(procs[::-1])


def test_simulate_seeds_is_a_campaign_over_seeds(capsys, tmp_path):
    """--seeds: each seed's run in a worker equals the same seed run in this process, log and
    summary; seeds.json holds the statistics over the seeds."""
    out = tmp_path / "s"
    code = main(
        ["simulate", "hover", "--out", str(out), "--duration", "1", "--seeds", "3"]
        + ["--seed", "4", "--workers", "2", "--json"]
    )
    text = capsys.readouterr().out
    assert code == 0
    d = json.loads(text)
    assert d["seeds"] == [4, 5, 6]
    report = json.loads((out / "seeds.json").read_text())
    errs = [report["runs"][str(k)]["payload_position_error_rms_m"] for k in (4, 5, 6)]
    st = d["statistics"]["payload_position_error_rms_m"]
    assert st["median"] == pytest.approx(np.median(errs)) and st["min"] == min(errs)
    from aerotow.sim.scenario import load_scenario

    here = run_alone(
        load_scenario("hover"), tmp_path / "here", progress=False, duration=1.0, seed=5
    )
    assert here.summary.payload_position_error_rms_m == errs[1]
    a = pd.read_parquet(out / report["folders"]["5"] / "log.parquet")
    assert a.equals(pd.read_parquet(here.log_path))


def test_interrupted_seed_campaign_keeps_nothing_partial(tmp_path):
    """Ctrl-C (SIGINT to the process group, as a terminal sends it) during --seeds: exit 130,
    the runs in progress are dropped whole (a partial run never counts as done), seeds.json and
    the table list what finished (nothing), and no temporary file or folder is left."""
    out = tmp_path / "camp"
    cmd = [sys.executable, "-m", "aerotow.cli.main", "simulate", "hover", "--out", str(out)]
    cmd += ["--duration", "600", "--seeds", "4", "--workers", "2", "--no-plot"]
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.time() + 90
    while time.time() < deadline and len(list(out.glob("runs/.*.tmp"))) < 2:
        time.sleep(0.1)
    time.sleep(1.0)  # both workers are inside their runs
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=90)
    why = err.decode()[-2000:]
    assert proc.returncode == 130 and "interrupted: 0 of 4 runs finished" in why, why
    assert json.loads((out / "seeds.json").read_text())["seeds"] == [], why
    assert len(pd.read_parquet(out / "results.parquet")) == 0
    assert json.loads((out / "campaign.json").read_text())["interrupted"]
    assert not list((out / "runs").iterdir()), why
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")], why
