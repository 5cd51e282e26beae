"""What the replay draws besides the robots: a floor under them and a label above each copy."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from pidga.outputs import viewer_layout as layout

#: Colour of the floor grid's lines (what the browser test looks for).
FLOOR_COLOR = 0x8C8C8C


def add_floor(vis: Any, meshcat: Any, points: np.ndarray, size: float, shift: np.ndarray) -> None:
    """A square grid on the floor (the bases' height, or the lowest point swept, if lower) under
    everything the robots sweep, half their size beyond it, about six squares per robot."""
    floor = min(0.0, float(points[:, 2].min()))
    raw = max(size / 6.0, 1e-3)  # about six squares across one robot, at a round 1-2-5 step
    decade = 10 ** np.floor(np.log10(raw))
    spacing = float(decade * min((1, 2, 5, 10), key=lambda m: abs(m * decade - raw)))
    lo = np.floor((points[:, :2].min(axis=0) - 0.5 * size) / spacing) * spacing
    hi = np.ceil((points[:, :2].max(axis=0) + 0.5 * size) / spacing) * spacing
    segments = []
    for x in np.arange(lo[0], hi[0] + 0.5 * spacing, spacing):
        segments += [[x, lo[1], floor], [x, hi[1], floor]]
    for y in np.arange(lo[1], hi[1] + 0.5 * spacing, spacing):
        segments += [[lo[0], y, floor], [hi[0], y, floor]]
    g = meshcat.geometry
    lines = g.LineSegments(
        g.PointsGeometry(np.array(segments, dtype=np.float32).T), g.LineBasicMaterial(color=FLOOR_COLOR)
    )
    vis["pidga_floor"].set_object(lines)
    vis["pidga_floor"].set_transform(meshcat.transformations.translation_matrix(list(shift)))


def add_labels(
    vis: Any,
    meshcat: Any,
    legend: Sequence[tuple[str, Sequence[float]]],
    points: np.ndarray,
    offsets: list[np.ndarray],
    size: float,
    eye: np.ndarray,
    side: bool,
) -> np.ndarray:
    """A card with each copy's name and colour above it, turned to face the camera; returns
    the cards' corners ``(4 m, 3)`` [m, world] (they are framed too)."""
    g = meshcat.geometry
    top = float(points[:, 2].max())
    width = 0.35 * size
    view = -eye / np.linalg.norm(eye)
    right, up = layout.screen_axes(view)
    rotation = np.eye(4)
    rotation[:3, :3] = np.column_stack([right, -view, up])  # the card's +y face looks at the camera
    corners: list[np.ndarray] = []
    for i, (label, color) in enumerate(legend):
        texture = g.ImageTexture(image=g.PngImage(layout.label_png(label, color)))
        card = g.Box([width, 1e-4, width / 4.0])
        node = vis[f"pidga/labels/{label}"]
        node.set_object(card, g.MeshBasicMaterial(map=texture, transparent=True))
        # Above each copy side by side; stacked above the one place when overlaid.
        where = np.array([offsets[i][0], offsets[i][1], top + 0.08 * size]) + (0.0 if side else i * 0.3 * width) * up
        placement = rotation.copy()
        placement[:3, 3] = where
        node.set_transform(placement)
        node.set_property("renderOrder", 10)  # drawn after the robots (the page also turns off its depth test)
        corners += [where + sx * 0.5 * width * right + sy * 0.125 * width * up for sx in (-1, 1) for sy in (-1, 1)]
    return np.array(corners).reshape(-1, 3)
