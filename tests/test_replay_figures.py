"""run.png as a new user reads it: phases, events, mode and seed, the tension axis, and the swing's
spectrum when the robots are held (checked against the stability analysis' frequencies)."""

import json

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml
from matplotlib.patches import Polygon, Rectangle

from aerotow.report import plot_run, run_figure, swing_spectrum
from aerotow.report.timeline import phases
from aerotow.sim.runner import run as run_scenario
from aerotow.sim.scenario import Disturbance, Fault, load_scenario


@pytest.fixture(scope="module")
def pose_run(tmp_path_factory):
    """25 s of the pose sequence (take-off, hold 0, move, hold 1) at seed 3, with a fault and a push."""
    out = tmp_path_factory.mktemp("fig") / "pose"
    sc = load_scenario("pose-sequence").model_copy(
        update={
            "seed": 3,
            "duration": 25.0,
            "faults": [Fault(robot=0, start=14.0, end=14.2, thrust_scale=0.3)],
            "disturbances": [Disturbance(time=22.0, force=[2.0, 0.0, 0.0])],
        }
    )
    run_scenario(sc, out, progress=False)
    (out / "scenario.yaml").write_text(yaml.safe_dump(sc.model_dump(), sort_keys=False))
    return sc, out


def _spans(ax):
    # axvspan gives a Rectangle (matplotlib >= 3.9) or a Polygon
    return [p for p in ax.patches if isinstance(p, Rectangle | Polygon)]


def test_run_figure_phases_events_and_tension_axis(pose_run):
    sc, out = pose_run
    summary = json.loads((out / "summary.json").read_text())
    fig = run_figure(out / "log.parquet", "pose-sequence (dashed: commanded)")
    assert "configuration-only" in fig._suptitle.get_text() and "seed 3" in fig._suptitle.get_text()
    ph = phases(sc)
    assert [p.kind for p in ph] == ["take-off", "hold", "move", "hold"]
    time_axes = [ax for ax in fig.axes if ax.get_xlabel() in ("t (s)", "")]
    assert len(time_axes) == 6
    for ax in time_axes:
        assert len(_spans(ax)) == len(ph)
        xs = {
            round(float(line.get_xdata()[0]), 6) for line in ax.lines if len(line.get_xdata()) == 2
        }
        assert {14.0, 22.0} <= xs  # the fault and the push
    tension_ax = next(ax for ax in fig.axes if ax.get_ylabel() == "tension (N)")
    log = pq.read_table(out / "log.parquet").to_pandas()
    hold = np.zeros(len(log), bool)
    for p in ph:
        if p.kind == "hold":
            hold |= (log.t >= p.t0) & (log.t < p.t1)
    tensions = log[[f"tension{i}" for i in range(3)]].to_numpy()
    top = tension_ax.get_ylim()[1]
    # the axis spans every hold tension; snaps past it are marked (the fault's snap at 14.3 s)
    assert tensions[hold].max() <= top
    marks = [line for line in tension_ax.lines if line.get_marker() == "v"]
    assert len(marks) == 1 and len(marks[0].get_xdata()) == len(summary["snaps"])
    assert plot_run(out / "log.parquet", out / "run.png").stat().st_size > 10_000


def test_held_robots_show_the_swing_spectrum(tmp_path):
    """With the robots held, the spectrum of the logged swing peaks at the natural frequencies the
    stability analysis predicts (within the spectral resolution), and the figure shows it."""
    out = tmp_path / "free"
    res = run_scenario(load_scenario("free-oscillation"), out, progress=False)
    predicted = np.array(res.summary.natural_frequencies_hz.predicted)
    log = pq.read_table(out / "log.parquet").to_pandas()
    t = log.t.to_numpy()
    pos = log[["payload_x", "payload_y", "payload_z"]].to_numpy()
    quat = log[["payload_qw", "payload_qx", "payload_qy", "payload_qz"]].to_numpy()
    freq, spectra = swing_spectrum(t, pos, quat)
    resolution = 1.0 / (t[-1] - t[0])
    # the released offset (x and yaw) excites two modes: x's and yaw's spectra peak at one each
    peaks = [freq[np.argmax(spectra[k])] for k in ("x (m)", "rot z (rad)")]
    for f in peaks:
        assert np.min(np.abs(predicted - f)) < 1.5 * resolution, (f, predicted)
    fig = run_figure(out / "log.parquet")
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert "robot control error (m)" not in labels and "swing amplitude spectrum" in labels
    spec_ax = fig.axes[labels.index("swing amplitude spectrum")]
    drawn = sorted(
        float(line.get_xdata()[0])
        for line in spec_ax.lines
        if line.get_linestyle() == "--" and len(line.get_xdata()) == 2
    )
    assert drawn == pytest.approx(sorted(predicted))


def test_scenario_of_a_run_folder(tmp_path):
    """scenario.yaml first; else the built-in scenario the summary names, in the control mode the
    summary records (the mode is a field: a name such as with_mode writes is not parsed)."""
    from aerotow.report.timeline import scenario_of_run
    from aerotow.sim.experiments import with_mode

    assert scenario_of_run(tmp_path, {"scenario": "hover"}).name == "hover"
    aware = scenario_of_run(
        tmp_path, {"scenario": "pose-sequence", "control_mode": "payload_aware"}
    )
    assert aware.control.payload_aware.enabled and aware.plan == load_scenario("pose-sequence").plan
    assert aware.control_mode == "payload_aware" and aware.name == "pose-sequence"
    only = scenario_of_run(
        tmp_path, {"scenario": "lift-failure", "control_mode": "configuration_only"}
    )
    assert not only.control.payload_aware.enabled and len(only.faults) == 1
    # a name is a built-in's or nothing: with_mode's display names are not taken apart
    assert scenario_of_run(tmp_path, {"scenario": "pose-sequence (payload aware)"}) is None
    assert (
        scenario_of_run(tmp_path, {"scenario": "no-such", "control_mode": "payload_aware"}) is None
    )
    assert scenario_of_run(tmp_path, {"scenario": "hover", "control_mode": "no-such"}) is None
    sc = load_scenario("hover").model_copy(update={"seed": 7})
    (tmp_path / "scenario.yaml").write_text(yaml.safe_dump(sc.model_dump()))
    assert scenario_of_run(tmp_path, {"scenario": "pose-sequence"}).seed == 7
    # a run in a mode records it in its summary; its folder's scenario.yaml carries the field
    res = run_scenario(
        with_mode(load_scenario("hover"), "payload_aware"), tmp_path / "aware", progress=False,
        duration=0.05,
    )  # fmt: skip
    assert res.summary.control_mode == "payload_aware"
    assert res.summary.scenario == "hover (payload aware)"  # the name people read, unchanged
    assert scenario_of_run(tmp_path / "aware").control_mode == "payload_aware"


def test_workspace_figure_states_pose_labels_dots_and_clears_corners(team):
    from aerotow.model import Pose
    from aerotow.report import workspace_figure
    from aerotow.statics import Limits, workspace_map

    pose = Pose.from_euler([0.2, 0.0, 1.4], 0.1, 0.0, 0.0)
    wmap = workspace_map(team, pose, Limits.fig9(team), grid=31)
    configs = {"Fig. 9(b)": (-0.2724, -0.3054, -0.3054), "Fig. 9(c)": (0.0, 0.0, -0.9)}
    fig = workspace_figure([wmap], ["fig9"], configs)
    panel, cbar = fig.axes  # the 3-D panel and its colour bar
    assert "pose: C = (0.2, 0, 1.4) m, roll 0.1, pitch 0, yaw 0 rad" in panel.get_title()
    assert "y}_2" in cbar.get_ylabel()
    texts = [t.get_text() for t in panel.texts]
    assert "1" in texts and "2" in texts
    assert any("1: Fig. 9(b) (-0.27, -0.31, -0.31)" in t for t in texts)
    # no tick at an end of an axis, where the box's corners put two axes' labels together
    for axis, k in ((panel.xaxis, 0), (panel.yaxis, 1), (panel.zaxis, 2)):
        ticks = axis.get_ticklocs()
        lo, hi = wmap.axes[k][0], wmap.axes[k][-1]
        assert len(ticks) >= 2 and np.all(
            (ticks > lo + 0.05 * (hi - lo)) & (ticks < hi - 0.05 * (hi - lo))
        )


def test_figure_process_draws_what_this_process_draws(pose_run, tmp_path):
    """The second process (started before the run, as ``simulate`` does) writes the same PNG, byte
    for byte, as ``plot_run`` here, from the run's own schedule; errors come back as one line."""
    from aerotow.errors import AerotowError
    from aerotow.report import FigureProcess

    sc, out = pose_run
    ph = phases(sc)
    here = plot_run(out / "log.parquet", tmp_path / "here.png", "pose", phases=ph)
    with FigureProcess() as fp:
        there = fp.draw(out / "log.parquet", tmp_path / "there.png", "pose", ph)
    assert there == tmp_path / "there.png"
    assert there.read_bytes() == here.read_bytes()
    assert not list(tmp_path.glob(".*.tmp"))
    with FigureProcess() as fp, pytest.raises(AerotowError) as err:
        fp.draw(tmp_path / "missing" / "log.parquet", tmp_path / "x.png")
    assert "\n" not in str(err.value) and "missing" in str(err.value)
    assert not (tmp_path / "x.png").exists()
    # closed without a request: the process ends and writes nothing
    fp = FigureProcess()
    proc = fp._proc
    fp.close()
    assert proc.poll() is not None


def test_figure_process_stopped_mid_figure_leaves_nothing(pose_run, tmp_path):
    """Stopped while it writes run.png (the caller interrupted), the process removes the
    half-written file: no run.png, no temporary file. On a quiet machine the write may finish
    between seeing its temporary file and the signal: that try must then have left a whole
    run.png and nothing else, and the test tries again until a signal lands mid-write."""
    import json as _json
    import time

    from aerotow.report import FigureProcess

    _, out = pose_run
    png = tmp_path / "run.png"
    for _ in range(10):
        fp = FigureProcess()
        proc = fp._proc
        proc.stdin.write(
            _json.dumps(
                {"log": str(out / "log.parquet"), "png": str(png), "title": "", "phases": None}
            )
            + "\n"
        )
        proc.stdin.flush()
        deadline = time.monotonic() + 60
        while not list(tmp_path.glob(".run.png.*.tmp")) and time.monotonic() < deadline:
            time.sleep(0.002)
        assert list(tmp_path.glob(".run.png.*.tmp")) or png.is_file(), (
            "the figure was never being written"
        )
        fp.close()
        if proc.returncode == 0:  # the figure was done before the signal: whole, and alone
            assert [p.name for p in tmp_path.iterdir()] == ["run.png"]
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
            png.unlink()
            continue
        break
    assert proc.returncode == 143
    assert list(tmp_path.iterdir()) == []
