"""A report of a folder of 100 runs in headless chromium: one live replay (one WebGL context) at a
time, the others shown on demand, no console error, a page that stays small (the viewer inlined
once, each run's data once), wide tables scrolling inside the page."""

from __future__ import annotations

import json
import shutil

import pytest

from aerotow.cli.main import main
from aerotow.sim.runner import run as run_scenario

pytest.importorskip("playwright.sync_api")

N_RUNS = 100


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    top = tmp_path_factory.mktemp("runs")
    first = top / "run000"
    run_scenario("hover", first, progress=False, duration=2.0)
    for k in range(1, N_RUNS):
        shutil.copytree(first, top / f"run{k:03d}")
    return top


def _ready(page) -> None:
    page.page.frame_locator("iframe.replay").locator("body[data-ready='1']").wait_for(
        timeout=60_000
    )


def test_folder_of_100_runs(page, folder, capsys):
    assert main(["report", str(folder), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    size = (folder / "report.html").stat().st_size
    assert info["skipped"] == [] and size < 15e6, size  # 100 whole replay pages would be 60 MB+
    page.page.goto((folder / "report.html").as_uri())
    assert page.page.locator("div.replay-slot").count() == N_RUNS
    _ready(page)
    for k in (57, 99, 1):
        page.page.evaluate(f"() => window.aerotowReport.show({k})")
        _ready(page)
        frames = page.page.locator("iframe.replay")
        assert frames.count() == 1  # one live WebGL context
        assert page.page.locator("div.replay-slot").nth(k).locator("iframe.replay").count() == 1
        # the others are buttons again
        assert page.page.locator("div.replay-slot button.load-replay").count() == N_RUNS - 1
    assert len(page.page.frames) == 2  # the page and one replay


def test_wide_campaign_table_scrolls_inside_the_page(page, tmp_path, capsys):
    """A results table of 60 columns: the page is as wide as the window, the table scrolls in its
    own box."""
    import pandas as pd

    rows = [
        {"run_id": f"r{i}", "status": "ok", "error": "", "seed": i}
        | {f"metric_with_a_long_name_{j}": i * 0.1 + j for j in range(60)}
        for i in range(5)
    ]
    pd.DataFrame(rows).to_parquet(tmp_path / "results.parquet")
    assert main(["report", str(tmp_path)]) == 0
    capsys.readouterr()
    page.page.goto((tmp_path / "report.html").as_uri())
    width = page.page.evaluate("() => document.documentElement.scrollWidth")
    view = page.page.evaluate("() => window.innerWidth")
    assert width <= view
    box = page.page.locator("div.scroll").first
    assert box.evaluate("(e) => e.scrollWidth > e.clientWidth")
