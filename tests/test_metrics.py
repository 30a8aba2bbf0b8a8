"""Metrics that say what they measure: censored times are null with their flag, every scalar and
flag of a summary is a results column, the maximum tension names its phase, run.png's tension
axis is scaled on the run's data."""

from __future__ import annotations

import numpy as np
import pandas as pd

from aerotow.campaign.table import make_table, row, summary_numbers
from aerotow.campaign.task import RunResult, RunStatus
from aerotow.report import run_figure
from aerotow.report.timeline import phases
from aerotow.sim import RunSummary, load_run, load_scenario, run
from aerotow.sim.metrics import recovery


def test_a_recovery_that_did_not_happen_is_null_with_its_flag():
    t = np.arange(0.0, 8.0, 0.01)
    # error 0.2 m after the event at 2 s, decaying with tau = 1 s toward a 3 cm offset: back within
    # 5 cm, never within 1 cm before the end
    err = np.where(t < 2.0, 0.002, 0.03 + 0.2 * np.exp(-(t - 2.0) / 1.0))
    rec = recovery(t, err, 2.0)
    assert rec["returned_within_5cm"] and 1.5 < rec["within_5cm_after_s"] < 2.5
    assert rec["returned_within_1cm"] is False and rec["within_1cm_after_s"] is None
    # never back within 5 cm either
    rec = recovery(t, np.where(t < 2.0, 0.002, 0.2), 2.0)
    assert rec["within_5cm_after_s"] is None and rec["returned_within_5cm"] is False
    # never out of the band: settled at once (a measurement, 0 s)
    rec = recovery(t, np.full_like(t, 0.002), 2.0)
    assert rec["within_1cm_after_s"] == 0.0 and rec["returned_within_1cm"]


def test_every_scalar_and_flag_of_the_summary_is_a_results_column(tmp_path):
    """A short push run: the table row holds every scalar field of the summary (flags as booleans,
    censored times as NaN beside their False flag), the recoveries' and holds' too."""
    sc = load_scenario("disturbance-fig9b").model_copy(update={"duration": 6.0})
    res = run(sc, tmp_path, progress=False)
    sm = res.summary.to_dict()
    cells = summary_numbers(res.summary)
    scalar = [k for k, v in sm.items() if v is None or isinstance(v, (int, float, bool, str))]
    assert set(scalar) <= set(cells), set(scalar) - set(cells)
    for k in ("interrupted", "diverged", "max_tension_phase", "max_tension_t_s",
              "contacts_robot_floor_onsets", "statics_tensions_n_2"):  # fmt: skip
        assert k in cells, k
    (rec,) = sm["recoveries"]
    for k, v in rec.items():
        if k != "event":
            assert cells[f"recovery0_{k}"] == v
    assert rec["returned_within_1cm"] is False and rec["within_1cm_after_s"] is None
    other = res.summary.model_copy(update={"interrupted": True})
    ok, failed = RunStatus.OK, RunStatus.FAILED
    df = make_table(
        [row("a", 0, {}, RunResult(ok, summary=res.summary)),
         row("b", 1, {}, RunResult(ok, summary=other)),
         row("c", 2, {}, RunResult(failed, "x"))],
        [],
    )  # fmt: skip
    assert df["status"].tolist() == ["ok", "ok", "failed"]  # the enum's values, as text
    assert str(df["interrupted"].dtype) == "boolean" and df["interrupted"].tolist()[:2] == [
        False,
        True,
    ]
    assert pd.isna(df["interrupted"].iloc[2])
    assert str(df["recovery0_returned_within_1cm"].dtype) == "boolean"
    assert df["recovery0_within_1cm_after_s"].isna().all()
    assert df["max_tension_phase"].iloc[0] == "hold 0"
    assert df["recovery0_peak_error_m"].dtype == float


def test_max_tension_says_where_it_was_taken(tmp_path):
    """disturbance-fig9b: the largest tension is the push's (at 5 s, in the hold), now that the
    start does not snap; the holds' maximum is reported apart."""
    res = run(load_scenario("disturbance-fig9b"), tmp_path, progress=False)
    sm = res.summary
    assert sm.max_tension_phase == "hold 0" and 5.0 <= sm.max_tension_t_s < 6.5
    # over the hold's second half (12.5-25 s), long after the push: near the statics
    lam = np.array(sm.statics_tensions_n)
    assert sm.max_tension_holds_n < 1.05 * lam.max() < sm.max_tension_n
    short = run(load_scenario("disturbance-fig9b"), None, progress=False, duration=8.0)
    assert short.summary.max_tension_holds_n is None  # the hold's second half was not reached
    lam = max(sm.statics_tensions_n)
    assert 1.05 * lam < sm.max_tension_n < 1.5 * lam  # the push, not a start transient
    back = RunSummary.read(tmp_path / "summary.json")
    assert back.max_tension_phase == "hold 0"


def test_run_figure_tension_axis_is_scaled_on_the_data(tmp_path):
    """hover (hold_s = 0: a zero-length first segment) and thrust-failure: the phases cover the run
    and the tension axis spans the logged tensions (it was scaled on one zero sample)."""
    for name in ("hover", "thrust-failure"):
        out = tmp_path / name
        res = run(load_scenario(name), out, progress=False, duration=6.0)
        sc = load_scenario(out / "scenario.yaml")
        ph = phases(sc, res.schedule)
        assert ph[-1].t1 == sc.duration
        fig = run_figure(out / "log.parquet", name)
        ax = next(a for a in fig.axes if a.get_ylabel() == "tension (N)")
        log, _ = load_run(out)
        hold = log[[f"tension{i}" for i in range(3)]].to_numpy()
        lo, hi = ax.get_ylim()
        assert lo == 0.0 and np.percentile(hold, 99) < hi < 3.0 * hold.max()
