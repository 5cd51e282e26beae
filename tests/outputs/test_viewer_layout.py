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


@pytest.mark.parametrize("robot_name", ["paper", "ur5-3"])
def test_copies_side_by_side_never_share_space(robot_name):
    """Tuned beside the baseline: what each copy's drawn geometry sweeps over the replay, taken
    across the image, does not reach the next copy's (the paper's arm and a 3-joint arm touched
    when the gap came from the frames alone)."""
    import pidga
    from pidga.outputs.meshcat_static import recording_visualizer
    from pidga.outputs.viewer import Rollout, build_animation

    if robot_name == "paper":
        preset = pidga.paper_preset()
    else:
        arm = pidga.load_robot("ur5", joints=["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"])
        preset = pidga.robot_preset(arm)
    robot = preset.robot
    sim = pidga.SimConfig(dt=preset.dt, record=True)
    result = pidga.simulate(robot, preset.baseline, preset.task, None, sim)
    runs = [Rollout("PID1", result), Rollout("tuned", result)]
    scene = build_animation(robot, recording_visualizer(), runs)
    right, _ = layout.screen_axes(layout.view_direction(layout.planar_axis(robot)))
    spans = []
    for r in runs:
        pts = layout.geometry_points(robot, scene._geom, [r.result.q[0]], [scene.offsets[r.label]])
        x = pts @ right
        spans.append((x.min(), x.max()))
    spans.sort()
    assert spans[0][1] < spans[1][0], spans
