"""Headless chromium for the replay tests and bench/replay.py: Debian's browser driven by Playwright,
WebGL on SwiftShader, every request that is not a file:// URL aborted and recorded."""

from __future__ import annotations

import colorsys
import io
import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]


def launch(playwright):
    """Debian's chromium; without it the tests skip, except in CI (AEROTOW_REQUIRE_BROWSER=1)."""
    if not Path(CHROMIUM).is_file():
        message = f"{CHROMIUM} is missing: apt-get install chromium (.ci/run does)"
        if os.environ.get("AEROTOW_REQUIRE_BROWSER"):
            pytest.fail(message)
        pytest.skip(message)
    return playwright.chromium.launch(executable_path=CHROMIUM, args=ARGS)


class Page:
    """A page at 800x500 that blocks the network and keeps console errors and requests."""

    def __init__(self, browser, width: int = 800, height: int = 500):
        self.page = browser.new_page(viewport={"width": width, "height": height})
        self.errors: list[str] = []
        self.blocked: list[str] = []
        self.requests: list[str] = []
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.route("**/*", self._route)

    def _route(self, route) -> None:
        url = route.request.url
        self.requests.append(url)
        if url.startswith("file:") or url.startswith("about:") or url.startswith("data:"):
            route.continue_()
        else:
            self.blocked.append(url)
            route.abort()

    def open(self, path: Path, query: str = "") -> Page:
        self.page.goto(path.resolve().as_uri() + query)
        self.page.wait_for_selector("body[data-ready='1']", timeout=30_000)
        # two animation frames: the first render after the state is set
        self.page.evaluate(
            "() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))"
        )
        return self

    def screenshot(self) -> np.ndarray:
        """(h, w, 3) uint8 RGB of the viewport."""
        png = self.page.screenshot()
        return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))

    def matrices(self) -> dict:
        return self.page.evaluate("() => window.aerotowReplay.matrices()")

    def covered(self, xy) -> bool:
        """Whether page pixel xy lies under the overlay boxes drawn over the canvas."""
        for sel in (".overlay", ".title"):
            b = self.page.locator(sel).bounding_box()
            if (
                b
                and b["x"] - 4 <= xy[0] <= b["x"] + b["width"] + 4
                and b["y"] - 4 <= xy[1] <= b["y"] + b["height"] + 4
            ):
                return True
        return False

    def close(self) -> None:
        self.page.close()


def project(matrices: dict, points: np.ndarray) -> np.ndarray:
    """(k, 3) world points, m -> (k, 2) page pixels (x right, y down) with the page's camera
    (three.js matrices are column-major), computed here independently of the page's own code."""
    P = np.asarray(matrices["projection"]).reshape(4, 4).T
    V = np.asarray(matrices["view"]).reshape(4, 4).T
    h = np.c_[points, np.ones(len(points))] @ (P @ V).T
    ndc = h[:, :3] / h[:, 3:4]
    r = matrices["canvas"]
    return np.stack(
        [
            r["left"] + (ndc[:, 0] + 1) / 2 * r["width"],
            r["top"] + (1 - ndc[:, 1]) / 2 * r["height"],
        ],
        axis=1,
    )


def hue_share(
    img: np.ndarray,
    xy: np.ndarray,
    hue_deg: float,
    radius: int = 3,
    tol: float = 18.0,
    min_saturation: float = 0.3,
) -> float:
    """Share of the pixels in a (2 radius + 1)^2 window at xy whose hue is within tol degrees of
    hue_deg and whose saturation is above min_saturation (coloured, not the grey floor or background)."""
    x, y = int(np.rint(xy[0])), int(np.rint(xy[1]))
    win = img[max(y - radius, 0) : y + radius + 1, max(x - radius, 0) : x + radius + 1].reshape(
        -1, 3
    )
    hits = 0
    for r, g, b in win / 255.0:
        h, s, _ = colorsys.rgb_to_hsv(r, g, b)
        d = abs(360 * h - hue_deg)
        hits += s > min_saturation and min(d, 360 - d) < tol
    return hits / max(len(win), 1)


@pytest.fixture(scope="module")
def browser():
    """One chromium per test module (import this fixture with ``page``)."""
    from playwright import sync_api

    with sync_api.sync_playwright() as p:
        b = launch(p)
        yield b
        b.close()


@pytest.fixture
def page(browser):
    """A fresh page; afterwards it must have logged no console error and made no request but the
    file itself."""
    pg = Page(browser)
    yield pg
    assert pg.errors == []
    assert pg.blocked == []
    pg.close()
