"""The 3D replay of a run, in a real headless browser (Debian's chromium, SwiftShader WebGL), with
every request that is not a file:// URL blocked: what it draws is checked against the log."""

import json
import re

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from aerotow.cli.main import main
from aerotow.report.replay import decode, run_data, write_replay
from aerotow.sim.runner import run as run_scenario
from aerotow.sim.scenario import Disturbance, Fault, load_scenario

from .replay_browser import hue_share, project

pytest.importorskip("playwright.sync_api")

ROBOT_HUE, PAYLOAD_HUE = 27.7, 216.0  # report.replay.COLORS, degrees


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """The full 75 s pose sequence at 100 Hz, with a 0.3 s thrust fault of robot 1 in hold 2 and a
    push on the payload in hold 3."""
    out = tmp_path_factory.mktemp("replay") / "pose"
    sc = load_scenario("pose-sequence").model_copy(
        update={
            "faults": [Fault(robot=1, start=31.0, end=31.3, thrust_scale=0.0)],
            "disturbances": [Disturbance(time=41.0, force=[0.0, 3.0, 0.0])],
        }
    )
    run_scenario(sc, out, progress=False)
    if not (out / "scenario.yaml").is_file():
        (out / "scenario.yaml").write_text(yaml.safe_dump(sc.model_dump(), sort_keys=False))
    write_replay(out)
    return out


@pytest.fixture(scope="module")
def log(run_dir):
    return pq.read_table(run_dir / "log.parquet").to_pandas()


def _at(log, t):
    return log.iloc[int(np.argmin(np.abs(log.t.to_numpy() - t)))]


def _robots(row, n=3):
    return np.array([[row[f"robot{i}_{a}"] for a in "xyz"] for i in range(n)])


def _payload(row):
    return np.array([[row.payload_x, row.payload_y, row.payload_z]])


def test_size_and_packing(run_dir, log):
    """75 s at 100 Hz fits in 2 MB at the log's full rate; the inlined data decodes back to the log
    within half a quantisation step; the page refers to no external resource."""
    html = (run_dir / "replay.html").read_text()
    assert len(html.encode()) <= 2_000_000
    assert "<script src" not in html and "<link" not in html
    data = run_data(run_dir)
    assert data["frames"] == len(log) == 7501 and data["dt"] == pytest.approx(0.01)
    t, cols = decode(data)
    assert np.allclose(t, log.t, atol=1e-9)
    for name in ("payload_x", "payload_qz", "robot2_z", "tension1"):
        step = data["scale"][data["channels"].index(name)]
        assert np.abs(cols[name] - log[name].to_numpy()).max() <= 0.51 * step
    assert np.abs(cols["robot0_x"] - log.robot0_x).max() < 1e-4  # m
    # errors: independent of the page, as the summary's rms
    summary = json.loads((run_dir / "summary.json").read_text())
    rms = np.sqrt(np.mean(cols["position_error"] ** 2))
    assert rms == pytest.approx(summary["payload_position_error_rms_m"], rel=0.02)
    # a budget forces whole-factor decimation, still spanning the run
    small = run_data(run_dir, budget=200_000)
    assert small["dt"] > 0.01 and round(small["dt"] / 0.01) * 0.01 == pytest.approx(small["dt"])
    assert len(small["values"]) <= 200_000
    kinds = {e["kind"] for e in data["events"]}
    assert kinds == {"fault", "push", "snap"}
    assert [p["kind"] for p in data["phases"]][:3] == ["take-off", "hold", "move"]
    assert data["phases"][-1]["kind"] == "landing"


def test_canvas_moments_and_positions(page, run_dir, log):
    """?t= opens a paused moment; the robots and the payload are drawn where the log puts them
    (projected here with the page's camera matrices); two moments give different pictures."""
    shots = {}
    for t in (14.0, 23.0):
        page.open(run_dir / "replay.html", f"?t={t}&paused=1&camera=top")
        state = page.page.evaluate("() => window.aerotowReplay.state")
        assert state["t"] == pytest.approx(t) and not state["playing"]
        kind = page.page.evaluate(
            "() => window.aerotowReplay.renderer.getContext().constructor.name"
        )
        assert kind.startswith("WebGL")
        img = page.screenshot()
        shots[t] = img
        m = page.matrices()
        row = _at(log, t)
        robots = project(m, _robots(row))
        payload = project(m, _payload(row))[0]
        seen = [xy for xy in robots if not page.covered(xy)]
        assert len(seen) >= 2
        for xy in seen:
            assert hue_share(img, xy, ROBOT_HUE) > 0.5, (t, xy)
        assert not page.covered(payload)
        assert hue_share(img, payload, PAYLOAD_HUE) > 0.5, (t, payload)
        # and the page's own projection agrees with ours
        own = page.page.evaluate(
            "([x, y, z]) => window.aerotowReplay.project(x, y, z)", list(_payload(row)[0])
        )
        assert np.allclose(own, payload, atol=0.5)
        # off the payload (the robots of the other moment): no robot there
        other = project(m, _robots(_at(log, 37.0 - t)))
        assert min(hue_share(img, xy, ROBOT_HUE) for xy in other) < 0.5
    canvas = page.page.evaluate("() => window.aerotowReplay.matrices().canvas")
    h = int(canvas["height"])
    diff = np.abs(shots[14.0][:h].astype(int) - shots[23.0][:h].astype(int)).sum(axis=2) > 30
    assert diff.mean() > 0.005


def test_side_camera_and_tilt(page, run_dir, log):
    """In the side view (looking along +y) the robots sit at their logged x and z."""
    t = 33.0  # hold 2: payload yawed and tilted
    page.open(run_dir / "replay.html", f"?t={t}&paused=1&camera=side")
    img = page.screenshot()
    robots = project(page.matrices(), _robots(_at(log, t)))
    seen = [xy for xy in robots if not page.covered(xy)]
    assert len(seen) >= 2
    assert all(hue_share(img, xy, ROBOT_HUE) > 0.5 for xy in seen)
    # the camera looks along +y, nearly level
    view = np.asarray(page.matrices()["view"]).reshape(4, 4).T
    forward = -view[2, :3]
    assert forward[1] > 0.98
    assert page.page.locator(".camera").input_value() == "side"


def test_slider_play_speed_and_fps(page, run_dir):
    """Clicking the slider moves the scene to that time; play advances it at the chosen speed; the
    frame rate is measured and shown."""
    page.open(run_dir / "replay.html", "?t=5&paused=1")
    before = page.screenshot()
    box = page.page.locator(".slider").bounding_box()
    page.page.mouse.click(box["x"] + 0.75 * box["width"], box["y"] + box["height"] / 2)
    page.page.evaluate(
        "() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))"
    )
    t = page.page.evaluate("() => window.aerotowReplay.state.t")
    assert t == pytest.approx(0.75 * 75.0, abs=2.0)
    assert f"t = {t:.2f} s" in page.page.locator(".overlay").inner_text()
    after = page.screenshot()
    assert (np.abs(before.astype(int) - after.astype(int)).sum(axis=2) > 30).mean() > 0.005
    # paused stays put
    page.page.wait_for_timeout(300)
    assert page.page.evaluate("() => window.aerotowReplay.state.t") == t
    # play at 4x: the clock runs about four times faster than the wall clock
    page.page.select_option(".speed", "4")
    t0, w0 = page.page.evaluate("() => [window.aerotowReplay.state.t, performance.now()]")
    page.page.click(".play")
    page.page.wait_for_timeout(1300)
    t1, w1, fps = page.page.evaluate(
        "() => [window.aerotowReplay.state.t, performance.now(), window.aerotowReplay.state.fps]"
    )
    rate = (t1 - t0) / ((w1 - w0) / 1000)
    assert 2.5 < rate < 4.5
    assert fps > 1
    shown = page.page.locator(".fps").inner_text()
    assert re.fullmatch(r"\d+ fps", shown) and int(shown.split()[0]) > 0


def test_timeline_marks_and_camera_select(page, run_dir, log):
    """The fault, the push and the snaps are marks on the timeline; clicking the fault's mark jumps to it; the
    follow camera keeps the payload at the same place on the screen."""
    page.open(run_dir / "replay.html", "?paused=1&camera=follow&t=20")
    summary = json.loads((run_dir / "summary.json").read_text())
    assert page.page.locator(".mark.snap").count() == len(summary["snaps"])
    assert page.page.locator(".mark.fault").count() == 1
    assert page.page.locator(".mark.push").count() == 1
    assert "push (0, 3, 0) N" in page.page.locator(".mark.push").get_attribute("title")
    assert page.page.locator(".phase.hold").count() == 5
    page.page.locator(".mark.fault").click()
    page.page.evaluate(
        "() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))"
    )
    assert page.page.evaluate("() => window.aerotowReplay.state.t") == pytest.approx(31.0)
    m = page.matrices()
    at_fault = project(m, _payload(_at(log, 31.0)))[0]
    page.page.evaluate("() => window.aerotowReplay.setTime(45)")
    page.page.evaluate(
        "() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))"
    )
    later = project(page.matrices(), _payload(_at(log, 45.0)))[0]
    assert np.allclose(at_fault, later, atol=3.0)  # pixels; the payload moved 0.6 m meanwhile
    assert page.page.locator(".camera").input_value() == "follow"


def test_cli_replay_json_and_errors(capsys, run_dir, tmp_path):
    code = main(["replay", str(run_dir), "--out", str(tmp_path / "r.html"), "--json"])
    out, _ = capsys.readouterr()
    info = json.loads(out)
    assert code == 0 and info["frames"] == 7501 and info["bytes"] <= 2_000_000
    assert info["bytes"] == (tmp_path / "r.html").stat().st_size
    code = main(["replay", str(tmp_path)])
    _, err = capsys.readouterr()
    assert code == 2 and err.startswith("error: DIR = ") and err.count("\n") == 1
    # a log without a robot's tension column is named
    bad = tmp_path / "bad"
    bad.mkdir()
    table = pq.read_table(run_dir / "log.parquet")
    pq.write_table(table.drop(["taut2"]), bad / "log.parquet")
    code = main(["replay", str(bad)])
    _, err = capsys.readouterr()
    assert code == 2 and "taut2" in err and err.count("\n") == 1
    assert not (bad / "replay.html").exists()


def test_overlay_tensions_slack_and_errors(page, run_dir, log):
    """The overlay's tensions, taut/slack states and payload errors are the log's at that moment
    (errors recomputed here from the logged and commanded poses)."""
    from scipy.spatial.transform import Rotation

    taut = log[[f"taut{i}" for i in range(3)]].to_numpy() > 0.5
    mixed = float(log.t[np.flatnonzero(taut.any(axis=1) & ~taut.all(axis=1))[0]])
    slack = float(log.t[np.flatnonzero(~taut.any(axis=1))[50]])
    for t in (slack, mixed, 31.15, 40.0):
        page.open(run_dir / "replay.html", f"?t={t:.2f}&paused=1")
        text = page.page.locator(".overlay").inner_text()
        row = _at(log, round(t, 2))
        for i in range(3):
            m = re.search(rf"cable {i}: ([0-9.]+) N (taut|slack)", text)
            assert m, text
            assert float(m.group(1)) == pytest.approx(row[f"tension{i}"], abs=2e-3)
            assert (m.group(2) == "taut") == bool(row[f"taut{i}"] > 0.5)
        m = re.search(r"payload error ([0-9.]+) mm, ([0-9.]+) deg", text)
        err = np.linalg.norm([row[f"payload_{a}"] - row[f"payload_ref_{a}"] for a in "xyz"])
        q = Rotation.from_quat([row[f"payload_q{a}"] for a in "xyzw"])
        qr = Rotation.from_quat([row[f"payload_ref_q{a}"] for a in "xyzw"])
        ang = np.degrees((q * qr.inv()).magnitude())
        assert float(m.group(1)) == pytest.approx(1e3 * err, abs=0.11)
        assert float(m.group(2)) == pytest.approx(ang, abs=0.011)
        # the scene's objects: payload, ghost (the command) and robots at the logged poses, the
        # robots turned by their logged quaternions (robot 1 tumbles in the fault at 31 s)
        drawn = page.page.evaluate("() => window.aerotowReplay.drawn()")

        def same(got, prefix, row=row):
            want = [row[f"{prefix}{a}"] for a in ("x", "y", "z", "qx", "qy", "qz", "qw")]
            sign = np.sign(np.dot(got[3:], want[3:]))
            assert np.allclose(got[:3], want[:3], atol=1e-4)
            assert np.allclose(np.array(got[3:]) * sign, want[3:], atol=2e-4)

        same(drawn["payload"], "payload_")
        same(drawn["ghost"], "payload_ref_")
        for i in range(3):
            same(drawn["robots"][i], f"robot{i}_")
            assert drawn["slack"][i] == (row[f"taut{i}"] < 0.5)
