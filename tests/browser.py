"""Headless Chromium through Playwright for the viewer and report tests (Debian's chromium, offline flags)."""

from __future__ import annotations

import io
import os
import shutil
import tempfile
from contextlib import contextmanager

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-gl=angle",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]


def require_browser() -> None:
    """Skip on a developer machine without Chromium; in CI (CI=true) a missing browser fails."""
    missing = not os.path.exists(CHROMIUM)
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        missing = True
    if missing:
        if os.environ.get("CI"):
            pytest.fail("CI needs Debian's chromium and playwright (installed by .ci/run)")
        pytest.skip("needs Debian's chromium and the playwright package")


@contextmanager
def page(width: int = 1280, height: int = 720):
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as profile, sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            profile, executable_path=CHROMIUM, args=FLAGS, headless=True, viewport={"width": width, "height": height}
        )
        try:
            yield context.pages[0] if context.pages else context.new_page()
        finally:
            context.close()


#: Animation frames to wait for a change to reach the screen: Meshcat draws a dirty scene on the
#: next one, and the compositor shows it on the one after.
FRAMES = 3


def frames(pg, count: int = FRAMES) -> None:
    """Wait until the page has drawn ``count`` animation frames (event-driven: no fixed sleep)."""
    pg.evaluate(
        "(count) => new Promise(done => { const step = k => k ? requestAnimationFrame(() => step(k - 1)) : done();"
        " step(count); })",
        count,
    )


def changed_fraction(png: bytes, background=(1.0, 1.0, 1.0)) -> float:
    """Share of pixels that differ from the background colour (the control panel excluded)."""
    import matplotlib.image as mpimg

    img = mpimg.imread(io.BytesIO(png), format="png")[..., :3]
    img = img[30:]  # the "Open Controls" bar at the top
    diff = np.abs(img - np.asarray(background)).max(axis=-1) > 0.08
    return float(diff.mean())


def wait_for_scene(pg, min_fraction: float = 0.002, timeout: float = 30.0) -> bytes:
    """Screenshots until the scene stops changing and shows something; returns the last one."""
    import time

    deadline = time.monotonic() + timeout
    last = b""
    while time.monotonic() < deadline:
        shot = pg.screenshot()
        if changed_fraction(shot) >= min_fraction and shot == last:
            return shot
        last = shot
        pg.wait_for_timeout(700)
    return last
