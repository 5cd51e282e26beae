"""Headless Chromium through Playwright for the viewer and report tests (Debian's chromium, offline flags)."""

from __future__ import annotations

import atexit
import io
import os
import shutil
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


_SHARED: dict[str, object] = {}


def _close() -> None:
    browser, playwright = _SHARED.pop("browser", None), _SHARED.pop("playwright", None)
    try:
        if browser is not None:
            browser.close()  # type: ignore[attr-defined]
    finally:
        if playwright is not None:
            playwright.stop()  # type: ignore[attr-defined]


def _browser(fresh: bool = False):
    """One headless Chromium per test process (a launch costs 1.3-1.5 s), started on first use
    and closed when the process exits; ``fresh``: launch it again (it died)."""
    if fresh:
        _close()
    if "browser" not in _SHARED:
        from playwright.sync_api import sync_playwright

        _SHARED["playwright"] = playwright = sync_playwright().start()
        try:
            _SHARED["browser"] = playwright.chromium.launch(executable_path=CHROMIUM, args=FLAGS, headless=True)
        except BaseException:
            _close()
            raise
        atexit.register(_close)
    return _SHARED["browser"]


@contextmanager
def page(width: int = 1280, height: int = 720):
    """A page of its own (a fresh browser context: no cache, cookies or storage from another
    test) in this process's shared browser."""
    from playwright.sync_api import Error

    try:
        context = _browser().new_context(viewport={"width": width, "height": height})
    except Error:  # the shared browser died: one more launch
        context = _browser(fresh=True).new_context(viewport={"width": width, "height": height})
    try:
        yield context.new_page()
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
    """The replay at its end, still: waits (event-driven) until the page has loaded its
    animation (Meshcat receives it after every object it moves), jumps it to its last frame,
    as the played replay ends (its clips clamp there), and returns a screenshot once two in a
    row agree and show something."""
    import time

    pg.wait_for_function(
        "() => typeof viewer !== 'undefined' && viewer.animator && viewer.animator.duration > 0",
        timeout=timeout * 1000,
    )
    pg.evaluate("() => { viewer.animator.pause(); viewer.animator.seek(viewer.animator.duration); }")
    deadline = time.monotonic() + timeout
    last = b""
    while time.monotonic() < deadline:
        frames(pg)
        shot = pg.screenshot()
        if changed_fraction(shot) >= min_fraction and shot == last:
            return shot
        last = shot
    return last
