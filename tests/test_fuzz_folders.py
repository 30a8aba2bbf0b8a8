"""Damaged run and plan folders, as a crash, a full disk or a hand edit leaves them: every reader
(``load_run``, ``aerotow replay``, ``aerotow report``, a campaign resuming) goes through
``aerotow.sim.folders`` and refuses each in one line naming the file and the field, writes
nothing, and never hangs. A folder of runs holding a damaged one is reported without it, the
damaged one named in a warning.

The runs are real (a one-second hover simulated once); each case damages a copy of it.
"""

from __future__ import annotations

import json
import shutil
import time

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from aerotow.errors import AerotowError
from aerotow.sim import load_run
from aerotow.sim.runner import run as run_scenario

from .test_fuzz import run_here


@pytest.fixture(scope="module")
def good_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("good") / "hover"
    run_scenario("hover", out, progress=False, duration=1.0)
    return out


def _log(folder):
    return pq.read_table(folder / "log.parquet")


def _write_log(folder, table):
    pq.write_table(table, folder / "log.parquet")


def _set_column(folder, name, values):
    t = _log(folder)
    k = t.column_names.index(name)
    _write_log(folder, t.set_column(k, name, pa.array(values, type=t.schema.types[k])))


def _summary(folder, **changes):
    s = json.loads((folder / "summary.json").read_text())
    s.update(changes)
    (folder / "summary.json").write_text(json.dumps(s))


def _t(folder):
    return _log(folder).column("t").to_numpy().copy()


def _damage_nan_t(f):
    t = _t(f)
    t[3] = np.nan
    _set_column(f, "t", t)


def _damage_inf_t(f):
    t = _t(f)
    t[-1] = np.inf
    _set_column(f, "t", t)


def _damage_huge_t(f):
    t = _t(f)
    t[-1] = 1e300
    _set_column(f, "t", t)


def _damage_back_t(f):
    t = _t(f)
    t[5] = t[2]
    _set_column(f, "t", t)


def _damage_zero_rows(f):
    _write_log(f, _log(f).slice(0, 0))


def _damage_zero_quaternion(f):
    t = _log(f)
    for a in "wxyz":
        q = t.column(f"payload_q{a}").to_numpy().copy()
        q[7] = 0.0
        t = t.set_column(t.column_names.index(f"payload_q{a}"), f"payload_q{a}", pa.array(q))
    _write_log(f, t)


def _damage_text_column(f):
    t = _log(f)
    k = t.column_names.index("tension0")
    _write_log(f, t.set_column(k, "tension0", pa.array(["x"] * t.num_rows)))


def _damage_no_t(f):
    _write_log(f, _log(f).drop_columns(["t"]))


def _damage_not_parquet(f):
    (f / "log.parquet").write_bytes(b"PAR1 not really")


def _damage_summary_types(f):
    _summary(f, max_tension_n="big")


def _damage_summary_snaps(f):
    _summary(f, snaps=[1, 2, 3])


def _damage_summary_list(f):
    (f / "summary.json").write_text("[1, 2]")


def _damage_summary_latin1(f):
    (f / "summary.json").write_bytes('{"scenario": "caf\xe9"}'.encode("latin-1"))


def _damage_summary_truncated(f):
    text = (f / "summary.json").read_text()
    (f / "summary.json").write_text(text[: len(text) // 2])


def _damage_scenario_latin1(f):
    (f / "scenario.yaml").write_bytes("name: caf\xe9\n".encode("latin-1"))


def _damage_scenario_utf16(f):
    (f / "scenario.yaml").write_bytes("name: x\n".encode("utf-16"))


def _damage_scenario_binary(f):
    (f / "scenario.yaml").write_bytes(bytes(range(256)))


def _damage_scenario_duplicate(f):
    text = (f / "scenario.yaml").read_text()
    (f / "scenario.yaml").write_text(text + "duration: 3.0\n")


#: case: (damage, what the one error line names)
RUN_CASES = {
    "log-nan-t": (_damage_nan_t, "t = nan"),
    "log-inf-t": (_damage_inf_t, "t = inf"),
    "log-huge-t": (_damage_huge_t, "t = 1e+300"),
    "log-t-backwards": (_damage_back_t, "times must increase"),
    "log-zero-rows": (_damage_zero_rows, "0 rows"),
    "log-zero-quaternion": (_damage_zero_quaternion, "payload_qw..qz at row 7"),
    "log-text-column": (_damage_text_column, "column tension0"),
    "log-no-t": (_damage_no_t, "column t"),
    "log-not-parquet": (_damage_not_parquet, "not a readable Parquet file"),
    "summary-types": (_damage_summary_types, "max_tension_n = 'big'"),
    "summary-snaps": (_damage_summary_snaps, "snaps.0"),
    "summary-list": (_damage_summary_list, "JSON object"),
    "summary-latin1": (_damage_summary_latin1, "not UTF-8"),
    "summary-truncated": (_damage_summary_truncated, "not readable JSON"),
    "scenario-latin1": (_damage_scenario_latin1, "not UTF-8"),
    "scenario-utf16": (_damage_scenario_utf16, "not UTF-8"),
    "scenario-binary": (_damage_scenario_binary, "scenario.yaml"),
    "scenario-duplicate-key": (_damage_scenario_duplicate, "duration"),
}
#: the file each case names
FILES = {"log": "log.parquet", "summary": "summary.json", "scenario": "scenario.yaml"}


def _refused(code, out, err, case, needle):
    assert code == 2, f"{case}: exit {code}; {err[-300:]!r}"
    assert out == "" and err.startswith("error: ") and err.count("\n") == 1, f"{case}: {err!r}"
    assert needle in err, f"{case}: {err!r} does not name {needle!r}"
    assert "Traceback" not in err


@pytest.mark.parametrize("case", sorted(RUN_CASES))
def test_damaged_run_folder_refused_in_one_line(good_run, tmp_path, case):
    damage, needle = RUN_CASES[case]
    folder = tmp_path / "run"
    shutil.copytree(good_run, folder)
    damage(folder)
    name = FILES[case.split("-")[0]]
    for command in ("replay", "report"):
        t0 = time.perf_counter()
        code, out, err, warned = run_here([command, str(folder)])
        assert time.perf_counter() - t0 < 30, f"{case}: {command} took too long"
        _refused(code, out, err, f"{case} ({command})", needle)
        assert name in err, f"{case}: {err!r} does not name {name}"
        assert not warned, warned
    assert not (folder / "replay.html").exists() and not (folder / "report.html").exists()
    if not case.startswith("scenario"):  # load_run reads the log and the summary
        with pytest.raises(AerotowError) as info:
            load_run(folder)
        assert "\n" not in str(info.value) and needle in str(info.value)


def test_one_row_run_is_read_and_reported_but_not_replayed(good_run, tmp_path):
    """A run interrupted after its first log row: load_run and report read it; replay says in one
    line that it needs two rows."""
    folder = tmp_path / "run"
    shutil.copytree(good_run, folder)
    _write_log(folder, _log(folder).slice(0, 1))
    log, summary = load_run(folder)
    assert len(log) == 1 and summary is not None
    code, out, err, _ = run_here(["replay", str(folder)])
    _refused(code, out, err, "one row", "needs at least 2")
    code, out, err, _ = run_here(["report", str(folder)])
    assert code == 0, err
    assert "nothing to replay" in (folder / "report.html").read_text()


def test_long_times_do_not_hang_the_replay(good_run, tmp_path):
    """Times up to the longest a log may hold (ten days) with a fine first step: the replay
    resamples straight onto its decimated grid (the fine grid would need terabytes)."""
    folder = tmp_path / "run"
    shutil.copytree(good_run, folder)
    t = _t(folder)
    t[-1] = 8.0e5
    _set_column(folder, "t", t)
    t0 = time.perf_counter()
    code, _, err, _ = run_here(["replay", str(folder), "--json"])
    assert code == 0, err
    assert time.perf_counter() - t0 < 20
    assert (folder / "replay.html").stat().st_size < 3_000_000


def test_read_only_buffers_replay(good_run):
    """Columns read straight from Arrow buffers are read-only (pandas 3 and pyarrow hand out
    views): the reader and the replay work on them without writing into them."""
    from aerotow.model import paper_team
    from aerotow.report.replay import ViewerGeometry, replay_data
    from aerotow.sim.folders import read_run

    run = read_run(good_run)
    assert run.complete and run.scenario.name == "hover"
    frame = run.frame()
    cols = {}
    for c in frame.columns:
        v = frame[c].to_numpy()
        assert not v.flags.writeable  # the case this test is about
        cols[c] = v
    t = cols.pop("t")
    data = replay_data(t, cols, ViewerGeometry.of(paper_team()), kind="run", title="read-only")
    assert data["frames"] >= 2


# ---- plan folders ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def plan_folder(tmp_path_factory, good_run):
    """A plan folder whose samples are the hover run's (the columns a plan has)."""
    out = tmp_path_factory.mktemp("plan")
    t = _log(good_run)
    keep = ["t"] + [c for c in t.column_names if c.startswith(("payload_", "robot", "tension"))]
    keep = [
        c
        for c in keep
        if ("ref" not in c and not c.endswith(("_qw", "_qx", "_qy", "_qz")))
        or c.startswith("payload_q")
    ]
    pq.write_table(t.select(keep), out / "plan.parquet")
    (out / "plan.json").write_text(
        json.dumps({"room": {"min": [-3, -3, 0], "max": [3, 3, 3]}, "obstacles": [], "radius": 0.2})
    )
    return out


PLAN_CASES = {
    "team-list": ({"team": [1, 2]}, "team"),
    "obstacles-flat": ({"obstacles": [[1, 2, 3]]}, "obstacles.0"),
    "obstacles-mapping": ({"obstacles": {"a": 1}}, "obstacles"),
    "obstacle-size-two": ({"obstacles": [{"center": [0, 0, 1], "size": [1, 1]}]}, "size"),
    "obstacle-nan": ({"obstacles": [{"center": [0, 0, "nan"], "size": [1, 1, 1]}]}, "center"),
    "room-text": ({"room": "big"}, "room"),
    "radius-list-wrong": ({"radius": [0.1, 0.2]}, "radius"),
    "radius-negative": ({"radius": -1}, "radius"),
}


@pytest.mark.parametrize("case", sorted(PLAN_CASES))
def test_damaged_plan_json_refused_in_one_line(plan_folder, tmp_path, case):
    meta, needle = PLAN_CASES[case]
    folder = tmp_path / "plan"
    shutil.copytree(plan_folder, folder)
    (folder / "plan.json").write_text(json.dumps(meta))
    for command in ("replay", "report"):
        code, out, err, _ = run_here([command, str(folder)])
        _refused(code, out, err, f"{case} ({command})", needle)
        assert "plan.json" in err
    assert not (folder / "replay.html").exists()


def test_plan_folder_replays(plan_folder, tmp_path):
    folder = tmp_path / "plan"
    shutil.copytree(plan_folder, folder)
    code, out, err, _ = run_here(["replay", str(folder), "--json"])
    assert code == 0, err
    assert json.loads(out)["kind"] == "plan"


def test_plan_folder_with_only_plan_json_is_refused(plan_folder, tmp_path):
    folder = tmp_path / "plan"
    folder.mkdir()
    shutil.copy(plan_folder / "plan.json", folder / "plan.json")
    for command in ("replay", "report"):
        code, out, err, _ = run_here([command, str(folder)])
        _refused(code, out, err, f"plan.json alone ({command})", "no plan.parquet")
    assert sorted(p.name for p in folder.iterdir()) == ["plan.json"]


# ---- a folder of runs holding a damaged one ----------------------------------------------------


def test_folder_report_skips_a_damaged_run_and_names_it(good_run, tmp_path):
    top = tmp_path / "runs"
    for name in ("a", "b", "c"):
        shutil.copytree(good_run, top / name)
    _damage_nan_t(top / "b")
    _write_log(top / "c", _log(top / "c").slice(0, 1))  # interrupted after one row: reported
    code, out, err, _ = run_here(["report", str(top), "--json"])
    assert code == 0, err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("warning: skipped ") and "/b:" in lines[0]
    assert "t = nan" in lines[0]
    info = json.loads(out)
    assert len(info["skipped"]) == 1
    page = (top / "report.html").read_text()
    assert "id='a'" in page and "id='c'" in page and "id='b'" not in page
    assert "Skipped" in page


def test_campaign_reruns_a_run_whose_summary_is_damaged(tmp_path):
    """A campaign resuming: a finished run whose summary.json was damaged is run again, not read
    as done (nor a traceback)."""
    from aerotow.campaign import run as campaign_run

    spec = {"name": "c", "scenario": "hover", "seeds": 1, "set": {"duration": 0.3}}
    df = campaign_run(spec, tmp_path / "c", workers=1)
    rid = df["run_id"][0]
    summary = tmp_path / "c" / "runs" / rid / "summary.json"
    summary.write_text('{"snaps": [1, 2]}')
    df2 = campaign_run(spec, tmp_path / "c", workers=1)
    assert list(df2["status"]) == ["ok"]
    assert json.loads((tmp_path / "c" / "campaign.json").read_text())["executed"] == 1
    from aerotow.sim.folders import read_summary

    assert read_summary(summary).log_rows > 0  # a whole summary again
