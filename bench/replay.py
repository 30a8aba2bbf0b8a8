"""Benchmark: frame rate of the 3D replay of a 70 s pose-sequence run (100 Hz log), 800x500, in
headless chromium with software WebGL (SwiftShader), the way a machine without a GPU shows it.

Replay: frames drawn per second while it plays (every frame updates the robots, cables, payload,
ghost and overlay and renders the scene), at 1x and 4x, camera orbit and follow.
Baseline, in the same run: a bare page that only clears a WebGL canvas of the same size every
animation frame (the ceiling of the browser's frame loop with this rasteriser).

    python bench/replay.py [--seconds 4]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from playwright.sync_api import sync_playwright

from aerotow.report.replay import write_replay
from aerotow.sim.runner import run
from aerotow.sim.scenario import load_scenario

ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]

CLEAR_PAGE = """<!DOCTYPE html><html><body style="margin:0"><canvas width=800 height=464></canvas>
<script>
const gl = document.querySelector("canvas").getContext("webgl2");
window.frames_drawn = 0;
function f() { gl.clearColor(Math.random(), 0.5, 0.5, 1); gl.clear(gl.COLOR_BUFFER_BIT);
  window.frames_drawn++; requestAnimationFrame(f); }
requestAnimationFrame(f); document.body.dataset.ready = "1";
</script></body></html>"""


def measure(browser, url: str, counter: str, seconds: float) -> float:
    page = browser.new_page(viewport={"width": 800, "height": 500})
    page.route("**/*", lambda r: r.continue_() if r.request.url.startswith("file:") else r.abort())
    page.goto(url)
    page.wait_for_selector("body[data-ready='1']", timeout=30_000)
    page.wait_for_timeout(1000)  # warm-up: shader compilation, first layouts
    f0, w0 = page.evaluate(f"() => [{counter}, performance.now()]")
    page.wait_for_timeout(1000 * seconds)
    f1, w1 = page.evaluate(f"() => [{counter}, performance.now()]")
    page.close()
    return (f1 - f0) / ((w1 - w0) / 1000)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=4.0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "pose"
        run(load_scenario("pose-sequence"), out, progress=False)
        page = write_replay(out)
        clear = Path(tmp) / "clear.html"
        clear.write_text(CLEAR_PAGE)
        size = page.stat().st_size
        results = {"replay_bytes": size}
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
            t = time.perf_counter()
            results["baseline_clear_fps"] = measure(
                browser, clear.as_uri(), "window.frames_drawn", args.seconds
            )
            counter = "window.aerotowReplay.state.frames"
            for name, query in (
                ("replay_1x_orbit_fps", "?t=10&speed=1"),
                ("replay_4x_orbit_fps", "?t=10&speed=4"),
                ("replay_1x_follow_fps", "?t=10&speed=1&camera=follow"),
            ):
                results[name] = measure(browser, page.as_uri() + query, counter, args.seconds)
            results["bench_seconds"] = time.perf_counter() - t
            browser.close()
    base = results["baseline_clear_fps"]
    print(f"replay.html of a 70 s pose-sequence run at 100 Hz: {size / 1e6:.2f} MB")
    print(f"baseline (clear a WebGL canvas each frame): {base:.1f} fps")
    for k in ("replay_1x_orbit_fps", "replay_4x_orbit_fps", "replay_1x_follow_fps"):
        print(
            f"{k.removesuffix('_fps').replace('_', ' ')}: {results[k]:.1f} fps ({results[k] / base:.2f}x baseline)"
        )
    ok = min(results[k] for k in results if k.startswith("replay_") and k.endswith("fps"))
    print(
        f"bar: >= 30 fps at 800x500 in software WebGL: {'met' if ok >= 30 else 'NOT met'} ({ok:.1f})"
    )
    print(json.dumps(results))


if __name__ == "__main__":
    main()
