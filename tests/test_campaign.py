"""Campaign files and their expansion, the modal fit of a swing, and the CLI's errors (no
cluster here: tests/test_campaign_dask.py runs the engine)."""

import json
import os

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from aerotow.campaign import expand, load_campaign, run_hash, spec_from_dict
from aerotow.campaign.modal_fit import displacement, fit_damped_sinusoid, modal_decay
from aerotow.cli.main import main
from aerotow.errors import AerotowError


@pytest.mark.parametrize(
    ("block", "near"),
    [
        ({"grid": {"rates.latency": [0.0]}}, "'rates.latency_s'"),
        ({"grid": {"noise.positon_m": [0.0]}}, "'noise.position_m'"),
        ({"zip": {"vehicle.kp_at": [1.0]}}, "'vehicle.kp_att'"),
        ({"set": {"durration": 2.0}}, "'duration'"),
        ({"random": {"n": 2, "fields": {"control.kpp": {"uniform": [1, 2]}}}}, "'control.kp'"),
    ],
)
def test_every_path_is_checked_with_the_nearest_valid_one(block, near):
    with pytest.raises(AerotowError) as err:
        spec_from_dict({"scenario": "hover", **block})
    msg = str(err.value)
    assert "\n" not in msg and f"nearest valid: {near}" in msg


def test_bad_values_and_indices_name_the_run_and_field():
    with pytest.raises(AerotowError, match=r"kp_att has 3 elements \(indices 0-2\), not '3'"):
        spec_from_dict({"grid": {"vehicle.kp_att.3": [1.0]}})
    # each resolved scenario is validated: a latency that is not a whole number of steps
    spec = spec_from_dict({"grid": {"rates.latency_s": [0.0, 0.0005]}})
    with pytest.raises(AerotowError, match=r"rates.latency_s=0.0005, seed=0.*whole number"):
        expand(spec)
    with pytest.raises(AerotowError, match=r"vehicle.mass = -1: .*greater than 0"):
        expand(spec_from_dict({"grid": {"vehicle.mass": [-1.0]}}))
    with pytest.raises(AerotowError, match="zip: every path needs the same number"):
        spec_from_dict({"zip": {"rates.latency_s": [0.0], "noise.position_m": [0.0, 0.1]}})
    with pytest.raises(AerotowError, match="in both grid and zip"):
        spec_from_dict({"grid": {"duration": [1.0]}, "zip": {"duration": [2.0]}})
    with pytest.raises(AerotowError, match=r"compare\.x = 'duration': not a varied path"):
        spec_from_dict(
            {
                "grid": {"rates.latency_s": [0.0, 0.02]},
                "compare": {
                    "path": "rates.latency_s",
                    "values": [0.0, 0.02],
                    "metric": "m",
                    "x": "duration",
                },
            }
        )


def test_expansion_order_values_and_content_hash():
    spec = spec_from_dict(
        {
            "scenario": "hover",
            "seeds": [3, 7],
            "set": {"duration": 2.0},
            "grid": {"rates.latency_s": [0.0, 0.05], "noise.position_m": [0.001, 0.002, 0.003]},
            "zip": {"tag.w": [20, 40], "vehicle.kp_att.0": [1.4, 5.6]},
            "random": {"n": 2, "seed": 5, "fields": {"wind.gust_std": {"loguniform": [0.01, 1.0]}}},
        }
    )
    runs = expand(spec)
    assert len(runs) == 2 * 3 * 2 * 2 * 2
    assert len({r.run_id for r in runs}) == len(runs)  # every scenario differs: every id too
    first = runs[0]
    assert first.seed == 3 and runs[1].seed == 7 and runs[1].values == first.values
    # grid first path slowest, then zip rows, then random draws, then seeds
    assert [r.values["rates.latency_s"] for r in runs[:: len(runs) // 2]] == [0.0, 0.05]
    assert runs[8].values["noise.position_m"] == 0.002
    sc = runs[4].to_scenario()
    assert sc.vehicle["kp_att"] == [5.6, 1.4, 0.05] and sc.duration == 2.0 and sc.seed == 3
    assert sc.rates.latency_s == 0.0 and "tag" not in runs[4].scenario
    gusts = [r.values["wind.gust_std"] for r in runs[:8]]
    assert min(gusts) >= 0.01 and max(gusts) <= 1.0 and gusts[0] != gusts[2]
    # the same spec gives the same ids; the id is the scenario's hash, seed included
    assert [r.run_id for r in expand(spec)] == [r.run_id for r in runs]
    assert first.run_id == run_hash(first.scenario)
    other = dict(first.scenario, seed=4)
    assert run_hash(other) != first.run_id
    # a tag names runs without changing them: same scenario, same folder
    tagged = expand(spec_from_dict({"scenario": "hover", "grid": {"tag.label": ["a", "b"]}}))
    assert tagged[0].run_id == tagged[1].run_id == expand(spec_from_dict({}))[0].run_id


def test_builtin_fig10_campaign_is_valid_and_keeps_the_attitude_damping():
    spec = load_campaign("fig10-sensitivity")
    runs = expand(spec)
    assert len(runs) == 2 * 3 * 6 * 2
    inertia = 0.0035
    for r in runs:
        v = r.to_scenario().vehicle
        w = r.values["tag.attitude_bandwidth_rad_s"]
        kp, kv = v["kp_att"][0], v["kv_att"][0]
        assert kp == v["kp_att"][1] and kv == v["kv_att"][1]
        assert np.sqrt(kp / inertia) == pytest.approx(w, rel=1e-9)
        assert kv / (2 * np.sqrt(kp * inertia)) == pytest.approx(0.8, rel=1e-9)
        assert r.to_scenario().physics.timestep == 0.002


def test_damped_sinusoid_fit_recovers_a_known_decay():
    t = np.arange(0, 12, 0.01)
    rng = np.random.default_rng(0)
    y = 0.2 * np.exp(-0.37 * t) * np.cos(2 * np.pi * 0.62 * t + 0.4) + 0.01
    f = fit_damped_sinusoid(t + 5.1, y + rng.normal(0, 1e-4, t.size))
    assert f["decay_rate_1_s"] == pytest.approx(0.37, rel=0.01)
    assert f["frequency_hz"] == pytest.approx(0.62, rel=0.002)
    assert f["amplitude"] == pytest.approx(0.2, rel=0.01) and f["r2"] > 0.999


def test_modal_fit_separates_the_modes_of_a_synthetic_swing():
    """A payload pose built from the three mode shapes of the fig9b configuration, each decaying
    at its own known rate: the projection and fit give every rate back, and the dominant mode."""
    from aerotow.sim.runner import setup
    from aerotow.sim.scenario import load_scenario
    from aerotow.statics.settle import settle
    from aerotow.statics.stability import analyze, mass_matrix

    s = setup(load_scenario("disturbance-fig9b"))
    eq = settle(s.team, s.targets, s.pose)
    st = analyze(s.team, s.targets, eq)
    M = mass_matrix(s.team, eq)
    assert st.modes.shape == (3, 6)
    np.testing.assert_allclose(st.modes @ M @ st.modes.T, np.eye(3), atol=1e-9)
    t = np.arange(0, 12, 0.01)
    sigma = np.array([0.25, 0.6, 1.1])
    amp = np.array([0.03, 0.1, 0.02])
    omega = 2 * np.pi * st.frequencies_hz
    eta = amp * np.exp(-sigma * t[:, None]) * np.cos(omega * t[:, None] + [0.3, -1.0, 2.0])
    d = eta @ st.modes  # (k, 6): dr, rotation vector
    ref_q = np.tile(Rotation.from_matrix(eq.rotation).as_quat()[[3, 0, 1, 2]], (len(t), 1))
    quat = (Rotation.from_rotvec(d[:, 3:]) * Rotation.from_matrix(eq.rotation)).as_quat()
    disp = displacement(
        eq.position + d[:, :3], quat[:, [3, 0, 1, 2]], np.tile(eq.position, (len(t), 1)), ref_q
    )
    np.testing.assert_allclose(disp, d, atol=1e-12)
    out = modal_decay(t, disp, st.modes, M, st.frequencies_hz)
    for k in range(3):
        assert out[f"mode{k}_decay_rate_1_s"] == pytest.approx(sigma[k], rel=0.01)
        assert out[f"mode{k}_frequency_hz"] == pytest.approx(st.frequencies_hz[k], rel=1e-3)
    energy = 0.5 * (omega * amp) ** 2
    assert out["dominant_mode"] == int(np.argmax(energy))
    assert out["decay_rate_slowest_1_s"] == pytest.approx(0.25, rel=0.01)


def test_cli_bad_campaign_is_one_line_and_writes_nothing(capsys, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nscenario: hover\ngrid: {rates.latencys: [0.0]}\n")
    code = main(["campaign", str(bad), "--out", str(tmp_path / "out")])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith("error: ") and "'rates.latency_s'" in err
    assert not (tmp_path / "out").exists()
    bad.write_text("seeds: 0\n")
    code = main(["campaign", str(bad), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "seeds = 0" in err and err.count("\n") == 1
    code = main(["campaign", "nosuch", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "not a built-in campaign (fig10-sensitivity)" in err
    code = main(["simulate", "hover", "--out", str(tmp_path / "s"), "--seeds", "0"])
    assert code == 2 and "--seeds = 0" in capsys.readouterr().err


def test_modal_decay_of_a_real_push_agrees_with_the_error_envelope(tmp_path):
    """Both Fig. 10 configurations, noise off, 20 rad/s attitude loop: the dominant mode's fitted
    decay rate against an independent route, the runner's fit of the payload error's envelope
    (recoveries.0.time_constant_s, all modes together), and the ranking they share."""
    import pandas as pd

    from aerotow.campaign.modal_fit import run_modal_decay
    from aerotow.sim.runner import run as run_alone
    from aerotow.sim.scenario import load_scenario

    rates = {}
    for name in ("disturbance-fig9b", "disturbance-max-frequency"):
        sc = load_scenario(name)
        sc = sc.model_copy(
            update={
                "duration": 18.0,
                "noise": sc.noise.model_copy(update={"position_m": 0.0, "attitude_rad": 0.0}),
                "physics": sc.physics.model_copy(update={"timestep": 0.002}),
            }
        )
        res = run_alone(sc, tmp_path / name, progress=False)
        fit = run_modal_decay(sc, pd.read_parquet(res.log_path))
        k = fit["dominant_mode"]
        assert fit[f"mode{k}_r2"] > 0.7
        # the swing's frequency in closed loop is near the held-robot prediction
        assert fit[f"mode{k}_frequency_hz"] == pytest.approx(fit[f"mode{k}_predicted_hz"], rel=0.2)
        envelope = 1.0 / res.summary.recoveries[0].time_constant_s
        assert fit["decay_rate_dominant_1_s"] == pytest.approx(envelope, rel=0.35)
        rates[name] = fit["decay_rate_dominant_1_s"]
    # measured here (frame payload, drag, elastic cables): 0.51 vs 0.30 1/s (0.61 vs 0.21 with the
    # plate and no drag); the paper's ranking does not hold at this bandwidth
    assert rates["disturbance-fig9b"] > 1.5 * rates["disturbance-max-frequency"]


def test_a_run_task_skips_done_work_and_never_counts_a_partial_folder(tmp_path):
    """execute_run (the task, called here without a cluster): a folder holding a partial log
    but no summary is not done, so it is simulated and replaced; the second call reads it."""
    from aerotow.campaign import RunStatus, execute_run

    run = expand(spec_from_dict({"scenario": "hover", "set": {"duration": 1.0}}))[0]
    final = tmp_path / "runs" / run.run_id
    final.mkdir(parents=True)
    (final / "log.parquet").write_bytes(b"PAR1 half a file")
    first = execute_run(run.run_id, run.scenario, str(tmp_path))
    assert first.status is RunStatus.OK and first.executed, first.error
    # the typed result's summary is the object of the summary.json written, key for key
    written = json.loads((final / "summary.json").read_text())
    assert json.loads(json.dumps(first.to_dict()["summary"])) == written
    assert first.to_dict()["status"] == "ok" and first.worker_pid == os.getpid()
    import pandas as pd

    assert len(pd.read_parquet(final / "log.parquet")) == 101  # the real log, 1 s at 100 Hz
    stamp = (final / "summary.json").stat().st_mtime_ns
    second = execute_run(run.run_id, run.scenario, str(tmp_path))
    assert not second.executed and second.to_dict()["summary"] == first.to_dict()["summary"]
    assert (final / "summary.json").stat().st_mtime_ns == stamp
    assert [p.name for p in (tmp_path / "runs").iterdir()] == [run.run_id]
    # a run that raises is a failed result with one line, and leaves no folder
    bad = dict(run.scenario, team=str(tmp_path / "nosuch.yaml"))
    res = execute_run("f" * 16, bad, str(tmp_path))
    assert res.status is RunStatus.FAILED and res.summary is None and not res.disk_full
    assert "nosuch.yaml" in res.error and "\n" not in res.error
    assert res.to_dict()["status"] == "failed"
    assert [p.name for p in (tmp_path / "runs").iterdir()] == [run.run_id]


def test_crossover_is_found_where_the_difference_changes_sign():
    """A table where alternative a's metric is 1 + x/10 and b's is 3 - x/10 (medians over two
    seeds that straddle them): they cross at x = 10 for series 0; shifted by the series value."""
    import pandas as pd

    from aerotow.campaign.compare import crossover
    from aerotow.campaign.spec import Compare

    rows = []
    for s in (0.0, 2.0):
        for x in (0.0, 5.0, 15.0, 20.0):
            for alt, m in (("a", 1 + x / 10), ("b", 3 - x / 10 + s / 5)):
                for noise in (-0.01, 0.01):
                    rows.append({"status": "ok", "alt": alt, "x": x, "s": s, "m": m + noise})
    rows.append({"status": "failed", "alt": "a", "x": 0.0, "s": 0.0, "m": 100.0})
    cmp = Compare(path="alt", values=("a", "b"), metric="m", x="x", series="s")
    out = crossover(pd.DataFrame(rows), cmp)
    assert [c["series"] for c in out["curves"]] == [0.0, 2.0]
    assert out["curves"][0]["crossover"] == pytest.approx(10.0)
    assert out["curves"][1]["crossover"] == pytest.approx(12.0)
    assert out["curves"][0]["a"][0] == pytest.approx(1.0)  # the failed row is left out
    flat = Compare(path="alt", values=("a", "b"), metric="m", x="x")
    one = crossover(pd.DataFrame([r for r in rows if r["s"] == 0.0]), flat)
    assert one["curves"][0]["series"] is None and one["curves"][0]["crossover"] == pytest.approx(10)


def test_a_second_campaign_into_the_same_folder_is_refused(tmp_path, capsys):
    """While another process holds the folder (a run or a campaign writing there), a campaign
    into it, or ``simulate --seeds``, exits 2 with one line naming that process; nothing is
    written. Once it ends, the folder is free."""
    import subprocess
    import sys

    out = tmp_path / "c"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys\nfrom aerotow.sim.outdir import claim\nwith claim(sys.argv[1]):\n"
            "    print('held', flush=True)\n    sys.stdin.read()\n",
            str(out),
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        spec = tmp_path / "c.yaml"
        spec.write_text("name: c\nscenario: hover\nset: {duration: 0.5}\n")
        for args in (
            ["campaign", str(spec), "--out", str(out)],
            ["simulate", "hover", "--out", str(out), "--seeds", "2", "--duration", "0.5"],
        ):
            code = main(args)
            err = capsys.readouterr().err
            assert code == 2 and err.count("\n") == 1 and f"pid {holder.pid}" in err, err
        assert sorted(p.name for p in out.iterdir()) == [".aerotow.lock"]
    finally:
        holder.stdin.close()
        holder.wait(timeout=30)
    from aerotow.campaign import run as campaign_run

    df = campaign_run(str(spec), out, workers=1)
    assert list(df["status"]) == ["ok"] and not (out / ".aerotow.lock").exists()


def test_table_statistics_and_number_columns():
    """campaign.table.statistics: median, min, max over the ok rows with NaN left out (a failed
    row's numbers never count); number_columns: what follows the leading and varied columns."""
    from aerotow.campaign.table import make_table, number_columns, statistics

    rows = [
        {"run_id": "a", "status": "ok", "error": "", "seed": 0, "x": 1, "m": 3.0},
        {"run_id": "b", "status": "ok", "error": "", "seed": 1, "x": 2, "m": float("nan")},
        {"run_id": "c", "status": "ok", "error": "", "seed": 2, "x": 3, "m": 1.0},
        {"run_id": "d", "status": "failed", "error": "boom", "seed": 3, "x": 4, "m": 100.0},
    ]
    df = make_table(rows, ["x"])
    assert number_columns(df, ["x"]) == ["m"]
    assert statistics(df, ["m"]) == {"m": {"median": 2.0, "min": 1.0, "max": 3.0}}
    empty = make_table([{**rows[0], "m": float("nan")}], ["x"])
    assert statistics(empty, ["m"]) == {}
