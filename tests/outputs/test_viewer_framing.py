"""The replay in a real browser: the floor under the robots' bases, both robots and their labels
inside the window whatever its shape, the labels never hidden behind the other robot."""

from __future__ import annotations

import io
import warnings

import numpy as np
import pytest

import pidga
from pidga.outputs.viewer import FIRST, Rollout, ViewConfig, export_html
from tests.browser import frames, page, require_browser, wait_for_scene

HIDE_OVERLAY = "() => { document.getElementById('pidga-overlay').style.display = 'none'; }"


def _image(png: bytes) -> np.ndarray:
    import matplotlib.image as mpimg

    return mpimg.imread(io.BytesIO(png), format="png")[..., :3]


def _mask(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pixels that differ between two screenshots (the control bar excluded)."""
    diff = np.abs(a - b).max(axis=-1) > 0.06
    diff[:30] = False
    return diff


def _replay(tmp_path, name: str, clean: bool):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", pidga.PidgaWarning)
        robot = pidga.load_robot(pidga.tuning.presets.PAPER_URDF if name == "paper" else name)
        task = pidga.default_task(robot, duration=1.0)
        res = pidga.simulate(robot, pidga.default_gains(robot), task)
    rollouts = [Rollout("tuned", res), Rollout("baseline", res)]
    return export_html(tmp_path / f"{name}.html", robot, rollouts, task.reference.target, ViewConfig(clean=clean))


def _show(pg, robots: bool, labels: bool, floor: bool) -> np.ndarray:
    pg.evaluate(
        f"""() => {{
        const pidga = viewer.scene_tree.find(['meshcat', 'pidga']).object;
        const show = {{labels: {str(labels).lower()}, robots: {str(robots).lower()}}};
        pidga.children.forEach(c => {{ c.visible = c.name === 'labels' ? show.labels : show.robots; }});
        const f = viewer.scene_tree.find(['meshcat', 'pidga_floor']);
        if (f && f.object) f.object.visible = {str(floor).lower()};
        viewer.scene_tree.find(['Axes']).object.visible = false;
        if (viewer.set_dirty) viewer.set_dirty(); }}"""
    )
    frames(pg)
    return _image(pg.screenshot())


def _floor_under_the_bases(pg) -> None:
    empty = _show(pg, robots=False, labels=False, floor=False)
    floor = _mask(_show(pg, robots=False, labels=False, floor=True), empty)
    robots = _mask(_show(pg, robots=True, labels=False, floor=False), empty)
    rows, cols = np.nonzero(robots)
    lowest = rows.max()
    base_cols = cols[rows >= lowest - 4]
    floor_rows = np.nonzero(floor)[0]
    assert floor_rows.size > 0 and floor_rows.max() > lowest  # the floor reaches below the lowest point
    # Right under each base (the lowest robot pixels), the floor is there too.
    near = floor[max(lowest - 25, 0) : lowest + 25][:, base_cols]
    assert near.any(), "no floor pixels at the robots' bases"


def _inside_and_on_top(pg, width: int, height: int) -> None:
    empty = _show(pg, robots=False, labels=False, floor=False)
    labels_only = _show(pg, robots=False, labels=True, floor=False)
    full = _show(pg, robots=True, labels=True, floor=False)
    content = _mask(full, empty)
    rows, cols = np.nonzero(content)
    assert rows.size > 0.002 * width * height
    assert rows.min() > 32 and rows.max() < height - 3 and cols.min() > 2 and cols.max() < width - 3, (
        f"clipped at {width}x{height}: rows {rows.min()}-{rows.max()}, cols {cols.min()}-{cols.max()}"
    )
    cards = _mask(labels_only, empty)
    assert cards.sum() > 200  # both labels drawn
    # Nothing covers a label: its pixels are the same with the robots drawn.
    same = np.abs(full[cards] - labels_only[cards]).max(axis=-1) < 0.06
    assert same.mean() > 0.98, f"labels covered at {width}x{height}"


@pytest.mark.parametrize("name", ["panda", "paper"])
def test_the_floor_is_under_the_bases_and_robots_and_labels_inside_any_window_on_top(tmp_path, name):
    """One page (the replay as ``pidga tune`` writes it, with its floor), resized: the camera is
    refitted on every resize. Each check compares screenshots of the same page with and without
    the floor, the robots or the labels, so the background and grid cancel out."""
    require_browser()
    path = _replay(tmp_path, name, clean=False)
    with page(1280, 720) as pg:
        pg.goto(path.as_uri())
        wait_for_scene(pg)
        pg.evaluate(HIDE_OVERLAY)
        _floor_under_the_bases(pg)
        for width, height in ((900, 1000), (1400, 1000), (1920, 1080)):
            pg.set_viewport_size({"width": width, "height": height})
            frames(pg)
            _inside_and_on_top(pg, width, height)


def test_the_legend_swatch_is_the_colour_the_robot_is_drawn_in(tmp_path):
    path = _replay(tmp_path, "paper", clean=True)
    text = path.read_text()
    r, g, b = (int(255 * c) for c in FIRST[:3])
    assert f"background:rgba({r},{g},{b},1)" in text  # the first copy is drawn in FIRST, solid
