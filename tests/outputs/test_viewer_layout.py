"""The first camera of a view: every point inside the image of any window from 900 x 1000 up
(Meshcat's own page, the live viewer, cannot refit to its window as the replay page does)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pidga.outputs import viewer_layout as layout


def _inside(points: np.ndarray, center: np.ndarray, eye: np.ndarray, width: int, height: int) -> bool:
    view = (center - eye) / np.linalg.norm(center - eye)
    right, up = layout.screen_axes(view)
    rel = points - eye
    depth = rel @ view
    tan = math.tan(layout.FOV / 2.0)
    x, y = (rel @ right) / (depth * tan * width / height), (rel @ up) / (depth * tan)
    return bool(np.all(depth > 0) and np.all(np.abs(x) <= 1.0) and np.all(np.abs(y) <= 1.0))


@pytest.mark.parametrize("width,height", [(900, 1000), (1400, 1000), (1920, 1080)])
def test_two_arms_side_by_side_fit_every_window(width, height):
    rng = np.random.default_rng(0)
    arm = rng.uniform([-0.3, -0.3, 0.0], [0.3, 0.3, 1.1], (200, 3))
    view = -layout.THREE_QUARTER / np.linalg.norm(layout.THREE_QUARTER)
    offsets = layout.side_by_side(2, 2.0, view)
    points = np.vstack([arm + o for o in offsets])
    center, eye = layout.camera(points, view, margin=0.1, above=0.2)
    assert _inside(points, center, eye, width, height)


def test_the_old_16_9_framing_clipped_a_narrow_window():
    """What the test above guards against: framed for 16:9, the pair leaves a 900 x 1000 window."""
    rng = np.random.default_rng(0)
    arm = rng.uniform([-0.3, -0.3, 0.0], [0.3, 0.3, 1.1], (200, 3))
    view = -layout.THREE_QUARTER / np.linalg.norm(layout.THREE_QUARTER)
    points = np.vstack([arm + o for o in layout.side_by_side(2, 2.0, view)])
    center, eye = layout.camera(points, view, margin=0.1, above=0.2, aspect=16 / 9)
    assert not _inside(points, center, eye, 900, 1000)
