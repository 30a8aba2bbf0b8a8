"""Replays of plans and the HTML reports of runs, campaigns and folders of results, in headless
chromium with the network blocked. The plan is a straight move of the paper's team computed here
from the closed-form statics; the runs are real simulations."""

import json

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import yaml
from matplotlib.figure import Figure

from aerotow.cli.main import main
from aerotow.report.replay import plan_data, write_replay
from aerotow.sim.runner import run as run_scenario
from aerotow.sim.scenario import load_scenario
from aerotow.statics import solve_normalized

from .replay_browser import hue_share, project

pytest.importorskip("playwright.sync_api")

ROBOT_HUE, PAYLOAD_HUE, OBSTACLE_HUE = 27.7, 216.0, 0.0
FIG9B = (-0.2724, -0.3054, -0.3054)
OBSTACLE = {"center": [2.2, 1.6, 0.6], "size": [0.5, 0.5, 1.2]}


def _ready(frame_or_page):
    frame_or_page.wait_for_selector("body[data-ready='1']", timeout=30_000)


@pytest.fixture(scope="module")
def plan_dir(tmp_path_factory, team):
    """A level payload moved 1.2 m in x and 0.3 m in y in 6 s (quintic timing, uneven samples), the
    robots placed by the closed form of the inverse problem in the Fig. 9(b) configuration."""
    out = tmp_path_factory.mktemp("plan")
    s = np.linspace(0, 1, 121) ** 1.3  # uneven times, as a time-parameterised plan has
    t = 6.0 * s
    w = s**3 * (10 - 15 * s + 6 * s * s)
    pos = np.stack([1.2 * w, 0.3 * w, np.full_like(w, 1.2)], axis=1)
    sol = solve_normalized(team, pos, np.broadcast_to(np.eye(3), (len(t), 3, 3)), *FIG9B)
    cols = {"t": t}
    for k, a in enumerate("xyz"):
        cols[f"payload_{a}"] = pos[:, k]
    cols.update(payload_qw=np.ones_like(t), payload_qx=0 * t, payload_qy=0 * t, payload_qz=0 * t)
    for i in range(3):
        for k, a in enumerate("xyz"):
            cols[f"robot{i}_{a}"] = sol.robots[:, i, k]
            cols[f"robot{i}_v{a}"] = np.gradient(sol.robots[:, i, k], t)
        cols[f"tension{i}"] = sol.tensions[:, i]
    pq.write_table(pa.table(cols), out / "plan.parquet")
    meta = {
        "room": {"min": [-1.5, -1.5, 0.0], "max": [3.0, 2.2, 2.75]},
        "obstacles": [OBSTACLE],
        "radius": 0.3,
    }
    (out / "plan.json").write_text(json.dumps(meta))
    fig = Figure(figsize=(4, 3))
    fig.add_subplot().plot(t, pos[:, 0])
    fig.savefig(out / "plan.png")
    return out


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "pose"
    run_scenario(load_scenario("pose-sequence"), out, progress=False, duration=15.0)
    fig = Figure(figsize=(4, 3))
    fig.add_subplot().plot([0, 1], [0, 1])
    fig.savefig(out / "run.png")
    return out


def _plan_at(plan_dir, t):
    df = pq.read_table(plan_dir / "plan.parquet").to_pandas()
    robots = np.array([[np.interp(t, df.t, df[f"robot{i}_{a}"]) for a in "xyz"] for i in range(3)])
    payload = np.array([[np.interp(t, df.t, df[f"payload_{a}"]) for a in "xyz"]])
    return robots, payload


def test_plan_replay_draws_room_obstacle_and_team(page, plan_dir):
    path = write_replay(plan_dir)
    data = plan_data(plan_dir)
    assert data["kind"] == "plan" and data["room"]["max"] == [3.0, 2.2, 2.75]
    # resampled on a uniform grid at the plan's finest step
    assert (
        data["frames"] > 121
        and data["dt"]
        <= np.diff(pq.read_table(plan_dir / "plan.parquet")["t"].to_numpy()).min() + 1e-9
    )
    for t in (1.5, 4.0):
        page.open(path, f"?t={t}&paused=1&camera=top")
        img = page.screenshot()
        m = page.matrices()
        robots, payload = _plan_at(plan_dir, t)
        seen = [xy for xy in project(m, robots) if not page.covered(xy)]
        assert len(seen) >= 2
        assert all(hue_share(img, xy, ROBOT_HUE) > 0.5 for xy in seen), t
        assert hue_share(img, project(m, payload)[0], PAYLOAD_HUE) > 0.5
        top = np.array(OBSTACLE["center"]) + [0, 0, OBSTACLE["size"][2] / 2]
        assert (
            hue_share(img, project(m, top[None])[0], OBSTACLE_HUE, tol=20, min_saturation=0.2) > 0.5
        )
    # the room's edges: its floor corners project inside the canvas in the top view
    c = page.matrices()["canvas"]
    corners = project(page.matrices(), np.array([[-1.5, -1.5, 0.0], [3.0, 2.2, 0.0]]))
    assert np.all((corners[:, 0] > 0) & (corners[:, 0] < c["width"]))


def test_run_report_with_embedded_replay(page, run_dir, capsys):
    """The report shows the resolved scenario (scenario.yaml), else the built-in one it names, the
    summary, the figures and a working replay."""
    sc = load_scenario("pose-sequence").model_copy(update={"description": "resolved for the test"})
    (run_dir / "scenario.yaml").write_text(yaml.safe_dump(sc.model_dump(), sort_keys=False))
    code = main(["report", str(run_dir), "--json"])
    info = json.loads(capsys.readouterr().out)
    assert code == 0 and info["path"] == str(run_dir / "report.html")
    page.page.goto((run_dir / "report.html").as_uri())
    frame = page.page.frame_locator("iframe.replay")
    frame.locator("body[data-ready='1']").wait_for(timeout=30_000)
    assert frame.locator("canvas").count() == 1
    # embedded replays start paused (a report may hold several)
    iframe = page.page.frames[1]
    assert iframe.evaluate("() => window.aerotowReplay.state.playing") is False
    text = page.page.locator("body").inner_text()
    assert "resolved for the test" in text and "the resolved scenario of the run" in text
    assert "configuration-only" in text and "payload_position_error_rms_m" in text
    widths = page.page.evaluate("() => Array.from(document.images).map(i => i.naturalWidth)")
    assert widths and all(w > 0 for w in widths)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert f"{summary['max_tension_n']:.6g}" in text
    assert (
        len(summary["holds"])
        == page.page.locator("h3:text('holds') + div.scroll table tbody tr").count()
    )
    # without scenario.yaml: the built-in scenario named in the summary
    (run_dir / "scenario.yaml").unlink()
    assert main(["report", str(run_dir)]) == 0
    capsys.readouterr()
    page.page.goto((run_dir / "report.html").as_uri())
    text = page.page.locator("body").inner_text()
    assert "built-in scenario 'pose-sequence'" in text and "resolved for the test" not in text


def test_campaign_report_sorts(page, tmp_path, capsys):
    """results.parquet from three real hover runs (seeds 0-2); sorting by a column orders them."""
    folder = tmp_path / "campaign"
    rows = []
    for seed in range(3):
        res = run_scenario(load_scenario("hover"), None, progress=False, duration=1.0, seed=seed)
        sm = res.summary.to_dict()
        rows.append(
            {
                "seed": seed,
                "payload_position_error_rms_m": sm["payload_position_error_rms_m"],
                "max_tension_n": sm["max_tension_n"],
            }
        )
    (folder / "plots").mkdir(parents=True)
    df = pd.DataFrame(rows)
    pq.write_table(pa.Table.from_pandas(df), folder / "results.parquet")
    (folder / "campaign.json").write_text(json.dumps({"scenario": "hover", "seeds": [0, 1, 2]}))
    fig = Figure(figsize=(4, 3))
    fig.add_subplot().bar(df.seed, df.payload_position_error_rms_m)
    fig.savefig(folder / "plots" / "errors.png")
    assert main(["report", str(folder)]) == 0
    capsys.readouterr()
    page.page.goto((folder / "report.html").as_uri())
    col = list(df.columns).index("max_tension_n")
    header = page.page.locator("table.sortable th").nth(col)
    cells = page.page.locator(f"table.sortable tbody td:nth-child({col + 1})")

    def shown():
        return [float(x) for x in cells.all_inner_texts()]

    header.click()
    assert shown() == pytest.approx(sorted(df.max_tension_n), rel=1e-5)
    header.click()
    assert shown() == pytest.approx(sorted(df.max_tension_n, reverse=True), rel=1e-5)
    seeds = page.page.locator("table.sortable tbody td:nth-child(1)").all_inner_texts()
    order = df.sort_values("max_tension_n", ascending=False).seed.astype(str).tolist()
    assert seeds == order  # whole rows move together
    assert page.page.evaluate("() => document.images[0].naturalWidth") > 0


def test_folder_report_links_every_result(page, tmp_path, run_dir, plan_dir, capsys):
    """A folder holding a run and a plan (as aerotow-demo does): one section each, both replays."""
    import shutil

    top = tmp_path / "results"
    shutil.copytree(run_dir, top / "pose", ignore=shutil.ignore_patterns("*.html"))
    shutil.copytree(plan_dir, top / "move", ignore=shutil.ignore_patterns("*.html"))
    (top / "summary.json").write_text(json.dumps({"note": "two results"}))
    (top / "table1.md").write_text("| a | b |\n|---|---|\n| 1 | 2 |\n")
    assert main(["report", str(top)]) == 0
    capsys.readouterr()
    page.page.goto((top / "report.html").as_uri())
    links = page.page.locator("nav a").all_inner_texts()
    assert links == ["move (plan)", "pose (run)"]
    # one live replay at a time (one WebGL context): the first shown, the other on demand
    assert page.page.locator("div.replay-slot").count() == 2
    for k in range(2):
        if k:
            page.page.locator("div.replay-slot button.load-replay").first.click()
        assert page.page.locator("iframe.replay").count() == 1
        page.page.frame_locator("iframe.replay").locator("body[data-ready='1']").wait_for(
            timeout=30_000
        )
        slot = page.page.locator("div.replay-slot").nth(k)
        assert slot.locator("iframe.replay").count() == 1
    assert not page.errors, page.errors
    assert "table1.md" in page.page.locator("body").inner_text()


def test_report_bad_input(capsys, tmp_path):
    code = main(["report", str(tmp_path)])
    _, err = capsys.readouterr()
    assert code == 2 and err.startswith("error: DIR = ") and err.count("\n") == 1
    (tmp_path / "results.parquet").write_text("not parquet")
    code = main(["report", str(tmp_path)])
    _, err = capsys.readouterr()
    assert code == 2 and "results.parquet" in err and err.count("\n") == 1
    assert not (tmp_path / "report.html").exists()


@pytest.mark.parametrize(
    ("meta", "needle"),
    [
        ({"room": {"min": [0, 0, 0], "max": [1, 1]}}, "room.max"),
        ({"room": {"min": [0, 0, 3], "max": [1, 1, 2]}}, "room"),
        ({"obstacles": [{"center": [0, 0, 1], "size": [1, -1, 1]}]}, "obstacles.0.size"),
        ({"obstacles": [{"size": [1, 1, 1]}]}, "obstacles.0.center"),
        ({"radius": "big"}, "radius"),
        ("[1, 2]", "JSON object"),
        ("{not json", "not readable JSON"),
    ],
)
def test_plan_bad_input(capsys, tmp_path, plan_dir, meta, needle):
    """A bad plan.json gives one error line naming the field; nothing is written."""
    import shutil

    shutil.copy(plan_dir / "plan.parquet", tmp_path / "plan.parquet")
    (tmp_path / "plan.json").write_text(meta if isinstance(meta, str) else json.dumps(meta))
    code = main(["replay", str(tmp_path)])
    _, err = capsys.readouterr()
    assert code == 2 and err.startswith("error: ") and needle in err and err.count("\n") == 1
    assert not (tmp_path / "replay.html").exists()


def test_four_robot_team_replay(page, tmp_path):
    """Another team (examples/square-hover.yaml: four robots, a square plate from its own team
    file): the plate's outline is the square's, and the four robots are drawn where the log puts
    them."""
    from aerotow.report.replay import run_data

    from .conftest import EXAMPLES

    sc = load_scenario(str(EXAMPLES / "square-hover.yaml"))
    out = tmp_path / "square"
    run_scenario(sc, out, progress=False, duration=8.0)
    (out / "scenario.yaml").write_text(yaml.safe_dump(sc.model_dump(), sort_keys=False))
    data = run_data(out)
    assert data["n"] == 4 and len(data["outline"]) == 4
    # the outline goes around the plate: consecutive corners are its 1 m edges, not a diagonal
    o = np.array(data["outline"])
    assert np.allclose(np.linalg.norm(o - np.roll(o, 1, axis=0), axis=1), 1.0)
    path = write_replay(out)
    t = 7.5
    page.open(path, f"?t={t}&paused=1&camera=top")
    img = page.screenshot()
    log = pq.read_table(out / "log.parquet").to_pandas()
    row = log.iloc[int(np.argmin(np.abs(log.t.to_numpy() - t)))]
    robots = np.array([[row[f"robot{i}_{a}"] for a in "xyz"] for i in range(4)])
    m = page.matrices()
    seen = [xy for xy in project(m, robots) if not page.covered(xy)]
    assert len(seen) >= 3
    assert all(hue_share(img, xy, ROBOT_HUE) > 0.5 for xy in seen)
    payload = np.array([[row.payload_x, row.payload_y, row.payload_z]])
    assert hue_share(img, project(m, payload)[0], PAYLOAD_HUE) > 0.5
