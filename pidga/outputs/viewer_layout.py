"""Where the replay's camera goes, what its labels and legend look like (no Meshcat here).

The robots are framed on the bounding box of every frame origin they pass through (all copies,
the whole motion), seen from a three-quarter view; a planar arm (every controlled joint a
revolute about one world axis, the paper's) is seen face-on, along that axis. The distance
fits the box in Meshcat's 75 degree vertical field of view at a 16:9 aspect, filling
:data:`FILL` of the limiting side.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

#: Meshcat's default perspective camera: vertical field of view [rad]; the aspect framed for.
FOV = math.radians(75.0)
#: The narrowest window (width / height) the first camera frames for: 900 x 1000. Meshcat's own
#: page (the live viewer) cannot refit to its window as pidga's replay page does, so its camera
#: frames the robots for this aspect, and every wider window holds them too.
ASPECT = 0.9
#: Fraction of the limiting image side the robots' box fills.
FILL = 0.8
#: The three-quarter view: from the front right, above (world x, y, z; looking at the box).
THREE_QUARTER = np.array([0.55, -1.0, 0.55])
UP = np.array([0.0, 0.0, 1.0])


def frame_points(
    robot: object, trajectories: Sequence[np.ndarray], offsets: Sequence[np.ndarray], samples: int = 24
) -> np.ndarray:
    """World positions ``(P, 3)`` of every frame of the robot's display model, at ``samples``
    instants of each joint trajectory ``(T, n)``, each copy shifted by its offset."""
    model = robot.full_model  # type: ignore[attr-defined]
    data = model.createData()
    points = []
    for q_traj, offset in zip(trajectories, offsets, strict=True):
        for k in np.unique(np.linspace(0, len(q_traj) - 1, samples).astype(int)):
            pin.framesForwardKinematics(model, data, robot.to_full_q(q_traj[k]))  # type: ignore[attr-defined]
            points += [np.asarray(f.translation) + offset for f in data.oMf]
    return np.array(points)


def geometry_points(
    robot: object,
    geometry: object,
    trajectories: Sequence[np.ndarray],
    offsets: Sequence[np.ndarray],
    samples: int = 12,
) -> np.ndarray:
    """World positions ``(P, 3)`` of the corners of every drawn geometry's box (its local
    bounding box placed where it is), at ``samples`` instants of each trajectory: what the
    picture must hold (a link reaches past its last frame)."""
    model = robot.full_model  # type: ignore[attr-defined]
    data, gdata = model.createData(), pin.GeometryData(geometry)
    boxes = []
    for obj in geometry.geometryObjects:  # type: ignore[attr-defined]
        try:
            obj.geometry.computeLocalAABB()
            lo, hi = np.asarray(obj.geometry.aabb_local.min_), np.asarray(obj.geometry.aabb_local.max_)
        except (AttributeError, RuntimeError):
            lo = hi = np.zeros(3)
        boxes.append(np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]))
    points = []
    for q_traj, offset in zip(trajectories, offsets, strict=True):
        for k in np.unique(np.linspace(0, len(q_traj) - 1, samples).astype(int)):
            pin.updateGeometryPlacements(model, data, geometry, gdata, robot.to_full_q(q_traj[k]))  # type: ignore[attr-defined]
            for box, placement in zip(boxes, gdata.oMg, strict=True):
                points.append(box @ np.asarray(placement.rotation).T + np.asarray(placement.translation) + offset)
    return np.vstack(points) if points else np.zeros((0, 3))


def planar_axis(robot: object) -> np.ndarray | None:
    """The world axis every controlled joint turns about, at home, if they all share one
    (a planar arm); else ``None``."""
    model = robot.full_model  # type: ignore[attr-defined]
    data = model.createData()
    pin.forwardKinematics(model, data, robot.to_full_q(robot.home))  # type: ignore[attr-defined]
    axes = []
    for name, kind in zip(robot.joint_names, robot.joint_types, strict=True):  # type: ignore[attr-defined]
        if kind == "prismatic":
            return None
        jid = model.getJointId(name)
        motion = model.joints[jid].shortname()
        local = {"X": [1, 0, 0], "Y": [0, 1, 0], "Z": [0, 0, 1]}.get(motion[-1], None)
        if "Unaligned" in motion:
            local = list(model.joints[jid].extract().axis)
        if local is None:
            return None
        axes.append(data.oMi[jid].rotation @ np.asarray(local, dtype=float))
    first = axes[0] / np.linalg.norm(axes[0])
    if all(abs(abs(float(a @ first)) / np.linalg.norm(a) - 1.0) < 1e-6 for a in axes):
        return first
    return None


def view_direction(axis: np.ndarray | None = None) -> np.ndarray:
    """Unit direction the camera looks along: the three-quarter view, or face-on along a
    planar arm's ``axis`` (from the front, -y; from above, tilted, for a horizontal arm)."""
    if axis is None:
        view = -THREE_QUARTER
    else:
        view = -np.asarray(axis, float)
        if abs(view[1]) > 0.5 and view[1] < 0:
            view = -view  # face-on from the front (-y), whichever way the axis points
        if abs(view @ UP) > 0.99:
            view = np.array([0.0, 0.3, -1.0])
    return view / np.linalg.norm(view)


def screen_axes(view: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(right, up)`` unit vectors of the image for a camera looking along ``view``."""
    up = UP - (UP @ view) * view
    up = up / np.linalg.norm(up) if np.linalg.norm(up) > 1e-9 else np.array([0.0, 1.0, 0.0])
    return np.cross(view, up), up


def side_by_side(count: int, gap: float, view: np.ndarray) -> list[np.ndarray]:
    """Offsets of ``count`` copies in a row across the image (horizontal, centred)."""
    right, _ = screen_axes(view)
    right = np.array([right[0], right[1], 0.0])
    right = right / np.linalg.norm(right) if np.linalg.norm(right) > 1e-9 else np.array([1.0, 0.0, 0.0])
    return [(i - 0.5 * (count - 1)) * gap * right for i in range(count)]


def camera(
    points: np.ndarray, view: np.ndarray, margin: float = 0.0, above: float = 0.0, aspect: float = ASPECT
) -> tuple[np.ndarray, np.ndarray]:
    """``(center, eye)``: the point to look at and the camera position [m], world frame, for a
    camera looking along ``view`` that frames every point with ``margin`` [m] around them in
    the image and ``above`` [m] more on top (the labels)."""
    right, up = screen_axes(view)
    x, y, z = points @ right, points @ up, points @ view
    x0, x1 = x.min() - margin, x.max() + margin
    y0, y1 = y.min() - margin, y.max() + margin + above
    center = 0.5 * ((x0 + x1) * right + (y0 + y1) * up + (z.min() + z.max()) * view)
    half_w, half_h = max(0.5 * (x1 - x0), 1e-3), max(0.5 * (y1 - y0), 1e-3)
    tan = math.tan(FOV / 2.0)
    distance = max(half_h / (FILL * tan), half_w / (FILL * tan * aspect)) + 0.5 * float(np.ptp(z))
    return center, center - distance * view


def label_png(text: str, color: Sequence[float]) -> bytes:
    """A PNG of ``text`` on a translucent white card with a ``color`` swatch (for a label in
    the scene)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3.2, 0.8), dpi=100)
    fig.patch.set_alpha(0.0)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_axis_off()
    ax.add_patch(matplotlib.patches.FancyBboxPatch((0.02, 0.08), 0.96, 0.84, boxstyle="round,pad=0.02",
                                                   fc=(1, 1, 1, 0.85), ec=(0.3, 0.3, 0.3, 0.8)))  # fmt: skip
    ax.add_patch(matplotlib.patches.Rectangle((0.06, 0.3), 0.12, 0.4, fc=tuple(color[:3]), ec="k", lw=0.5))
    ax.text(0.23, 0.5, text, fontsize=18, va="center", ha="left", color="black")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", transparent=True)
    # Meshcat maps the image onto the card's camera-facing side upside down: store it flipped.
    import matplotlib.image as mpimg

    image = mpimg.imread(io.BytesIO(buf.getvalue()), format="png")[::-1]
    out = io.BytesIO()
    mpimg.imsave(out, image, format="png")
    return out.getvalue()


def overlay_html(
    title: str,
    legend: Sequence[tuple[str, Sequence[float]]],
    time_scale: float,
    duration: float,
    framing: dict[str, object] | None = None,
) -> str:
    """A legend (each copy's name and colour) and the simulated time while the replay plays,
    drawn over the Meshcat page; plain HTML and an inline script, nothing fetched. With
    ``framing`` (``view`` direction, the ``points`` to keep in the picture relative to where the
    camera looks, a ``margin`` [m]) the script refits the camera's distance to the window's own
    shape on load and on every resize (:data:`FILL` of the limiting side), and draws the labels
    over everything (no depth test: never hidden behind the other robot)."""
    import html as escape
    import json

    rows = "".join(
        f'<div class="pidga-row"><span class="pidga-swatch" style="background:rgba({int(255 * c[0])},'
        f'{int(255 * c[1])},{int(255 * c[2])},1)"></span>{escape.escape(label)}</div>'
        for label, c in legend
    )
    return f"""
<div id="pidga-overlay" style="position:absolute;top:10px;left:10px;z-index:10;font:14px sans-serif;
 background:rgba(255,255,255,0.88);border:1px solid #888;border-radius:6px;padding:8px 12px;color:#111">
 <div style="font-weight:bold;margin-bottom:4px">{escape.escape(title)}</div>{rows}
 <div id="pidga-time" style="margin-top:6px;font-family:monospace">t = 0.00 s of {duration:.2f} s</div>
</div>
<style>.pidga-swatch{{display:inline-block;width:14px;height:14px;margin-right:8px;border:1px solid #333;
 vertical-align:middle}}.pidga-row{{margin:2px 0}}</style>
<script>
(function () {{
  var frame = {json.dumps(framing or {})}, FILL = {FILL!r};
  function dot(a, b) {{ return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }}
  function fit() {{
    if (typeof viewer === "undefined" || !frame.points) return;
    var view = frame.view, up = [0, 0, 1], k = dot(up, view);
    up = [up[0] - k * view[0], up[1] - k * view[1], up[2] - k * view[2]];
    var n = Math.sqrt(dot(up, up)); up = n > 1e-9 ? [up[0] / n, up[1] / n, up[2] / n] : [0, 1, 0];
    var right = [view[1] * up[2] - view[2] * up[1], view[2] * up[0] - view[0] * up[2],
                 view[0] * up[1] - view[1] * up[0]];
    var cam = viewer.camera, aspect = window.innerWidth / Math.max(window.innerHeight, 1);
    var tv = Math.tan(cam.fov * Math.PI / 360) * FILL, th = tv * aspect, m = frame.margin, d = 0;
    frame.points.forEach(function (p) {{
      var x = Math.abs(dot(p, right)) + m, y = Math.abs(dot(p, up)) + m, z = dot(p, view);
      d = Math.max(d, x / th - z, y / tv - z);
    }});
    cam.aspect = aspect;
    cam.position.set(-d * view[0], -d * view[2], d * view[1]);  // the camera's frame is y-up
    cam.updateProjectionMatrix();
    if (viewer.controls) viewer.controls.update();
    var labels = viewer.scene_tree.find(["meshcat", "pidga", "labels"]);
    if (labels && labels.object) labels.object.traverse(function (o) {{
      if (o.material) o.material.depthTest = false;
    }});
    if (viewer.set_dirty) viewer.set_dirty();
  }}
  window.addEventListener("resize", function () {{ setTimeout(fit, 0); }});
  // The scene's own commands set the camera after this script runs: refit once they have.
  var tries = 0, eye = frame.eye;
  function when_set() {{
    var cam = typeof viewer !== "undefined" ? viewer.camera : null;
    var set = cam && eye && Math.abs(cam.position.x - eye[0]) + Math.abs(cam.position.y - eye[2])
              + Math.abs(cam.position.z + eye[1]) < 1e-6;
    if (set || ++tries > 100) {{ fit(); return; }}
    setTimeout(when_set, 50);
  }}
  when_set();
  var el = document.getElementById("pidga-time"), scale = {time_scale!r}, total = {duration!r};
  function tick() {{
    if (typeof viewer !== "undefined" && viewer.animator) {{
      var t = Math.min(viewer.animator.time * scale, total);
      el.textContent = "t = " + t.toFixed(2) + " s of " + total.toFixed(2) + " s";
    }}
    requestAnimationFrame(tick);
  }}
  tick();
}})();
</script>
"""
