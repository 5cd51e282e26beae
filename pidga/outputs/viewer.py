"""Watching rollouts in Meshcat: tuned beside baseline, the target as a ghost, a time slider.

The viewer only reads :class:`~pidga.sim.result.SimResult` objects. Each rollout is drawn by its
own Pinocchio ``MeshcatVisualizer`` under ``/pidga/<name>``; the animation (Meshcat's controls:
play, pause, time slider) samples the recorded trajectories at ``fps`` frames per second of
wall time, ``time_scale`` seconds of simulation per second. ``export_html`` writes the scene
and animation as one self-contained page that plays from a file, with no server and no network.
Needs the ``viz`` extra (meshcat).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from pidga.model.robot import Robot
from pidga.model.urdf import collada_visuals
from pidga.outputs import viewer_props as props
from pidga.outputs.meshcat_server import MeshcatServer, ViewerError
from pidga.outputs.results import atomic_write_text
from pidga.sim.result import SimResult

#: Colours (RGBA) of the rollouts after the first, which keeps its URDF colours.
PALETTE = ((0.95, 0.45, 0.1, 0.45), (0.3, 0.4, 0.95, 0.45), (0.6, 0.2, 0.7, 0.45))
GHOST = (0.2, 0.75, 0.3, 0.22)
#: The first copy's colour, solid (its legend swatch is the same: not the URDF's many colours).
FIRST = (0.25, 0.5, 0.85, 1.0)
GEOMETRIES = ("auto", "visual", "collision")
LAYOUTS = ("side", "overlay")


@dataclass(frozen=True)
class ViewConfig:
    """How rollouts are shown.

    Attributes:
        time_scale: Simulated seconds per second of playback (1: real time).
        fps: Animation frames per second of playback.
        geometry: ``"auto"``, ``"visual"`` or ``"collision"`` (see :func:`geometry_model`).
        clean: White background, no grid or axes (for screenshots).
        spacing: Distance [m] between copies side by side; default from the robot's size.
        layout: ``"side"`` (copies side by side) or ``"overlay"`` (all at one place, the others
            translucent ghosts over the first).
        labels: Label each copy in the scene (its gain set's name and colour).
    """

    time_scale: float = 1.0
    fps: int = 30
    geometry: str = "auto"
    clean: bool = False
    spacing: float | None = None
    layout: str = "side"
    labels: bool = True

    def __post_init__(self) -> None:
        if not (np.isfinite(self.time_scale) and self.time_scale > 0):
            raise ViewerError(f"time scale must be > 0, got {self.time_scale}")
        if not (isinstance(self.fps, int) and self.fps >= 1):
            raise ViewerError(f"fps must be a whole number >= 1, got {self.fps}")
        if self.geometry not in GEOMETRIES:
            raise ViewerError(f"geometry must be one of {', '.join(GEOMETRIES)}, got '{self.geometry}'")
        if self.layout not in LAYOUTS:
            raise ViewerError(f"layout must be one of {', '.join(LAYOUTS)}, got '{self.layout}'")


@dataclass(frozen=True)
class Rollout:
    """One individual of a recorded simulation, to show.

    Attributes:
        label: Name of the rollout (a node name in the scene).
        result: A simulation with ``record=True``.
        index: Which individual of ``result``.
    """

    label: str
    result: SimResult
    index: int = 0


def _meshcat() -> Any:
    try:
        import meshcat
        import meshcat.animation  # noqa: F401
        import meshcat.transformations  # noqa: F401
    except ImportError:
        raise ViewerError("the viewer needs meshcat: pip install 'pidga[viz]'") from None
    return meshcat


def geometry_model(robot: Robot, kind: str = "auto") -> pin.GeometryModel:
    """The robot's visual (or collision) geometry for its full model, meshes resolved.

    ``"auto"`` takes the visual geometry unless it uses COLLADA (``.dae``) meshes, which
    Meshcat renders with parts missing; then the collision geometry.
    """
    return _geometry(robot, kind)[0]


def _geometry(robot: Robot, kind: str = "auto") -> tuple[pin.GeometryModel, str]:
    if kind not in GEOMETRIES:
        raise ViewerError(f"geometry must be one of {', '.join(GEOMETRIES)}, got '{kind}'")
    if robot.geometry is not None or robot.source.startswith("<pinocchio model") or robot.mjcf_xml:
        visual_given, collision_given = robot.geometry or (None, None)
        if visual_given is None and collision_given is None:
            if robot.mjcf_xml:
                raise ViewerError(
                    f"{robot.source}: Pinocchio could not load this MJCF's geometry (an MJCF given as text, "
                    "or its meshes missing): the motion runs, the viewer has nothing to draw"
                )
            raise ViewerError(
                f"{robot.source} has no geometry to draw: pass visual_model= or collision_model= to "
                "load_robot (or load a RobotWrapper)"
            )
        if kind == "collision" or visual_given is None:
            assert collision_given is not None
            return _as_triangles(collision_given.copy()), "collision"
        return visual_given.copy(), "visual"
    dirs = list(robot.package_dirs)

    def build(gtype: Any) -> pin.GeometryModel:
        try:
            return pin.buildGeomFromUrdfString(robot.full_model, robot.urdf_xml, gtype, package_dirs=dirs)
        except (RuntimeError, ValueError) as exc:
            hint = (
                "; give the folders its package:// paths are in with --package-dir DIR"
                if "package://" in str(robot.urdf_xml)
                else ""
            )
            raise ViewerError(f"{robot.source}: cannot load its geometry ({exc}){hint}") from None

    if kind == "collision" or (kind == "auto" and collada_visuals(robot.urdf_xml)):
        return _as_triangles(build(pin.GeometryType.COLLISION)), "collision"
    return build(pin.GeometryType.VISUAL), "visual"


def _as_triangles(geom: pin.GeometryModel) -> pin.GeometryModel:
    """Send collision meshes to Meshcat as triangles rather than as files.

    A mesh file reaches the browser as a whole object that keeps its own (black, for STL)
    material and ignores the colour we give; the triangles coal has already loaded take it.
    """
    for obj in geom.geometryObjects:
        if str(obj.meshPath).lower().endswith((".stl", ".obj")):
            obj.meshPath = ""
    return geom


def reach(robot: Robot) -> float:
    """A length scale of the robot [m]: its joint placements plus the farthest centre of mass
    beyond the last joint (for the paper's arm, l1 + l2)."""
    model = robot.full_model
    total = sum(float(np.linalg.norm(p.translation)) for p in model.jointPlacements)
    lever = max((float(np.linalg.norm(i.lever)) for i in model.inertias), default=0.0)
    return max(total + lever, 0.3)


class Scene:
    """Several copies of one robot in a Meshcat scene.

    Args:
        robot: The robot.
        vis: A ``meshcat.Visualizer`` connected to a server.
        geometry: ``"auto"``, ``"visual"`` or ``"collision"`` (see :func:`geometry_model`).
        clean: White background, no grid or axes (for screenshots).
    """

    def __init__(self, robot: Robot, vis: Any, geometry: str = "auto", clean: bool = False) -> None:
        from pinocchio.visualize import MeshcatVisualizer

        self.robot = robot
        self.vis = vis
        self._geom, self.geometry = _geometry(robot, geometry)
        self.uses_collision = self.geometry == "collision"
        self._cls = MeshcatVisualizer
        self.copies: dict[str, Any] = {}
        self.legend: list[tuple[str, Sequence[float]]] = []
        self.time_scale, self.duration = 1.0, 0.0
        self.framing: dict[str, Any] = {}
        self.offsets: dict[str, np.ndarray] = {}
        if clean:
            vis["/Grid"].set_property("visible", False)
            vis["/Axes"].set_property("visible", False)
            vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
            vis["/Background"].set_property("bottom_color", [1.0, 1.0, 1.0])

    def add(
        self, name: str, color: Sequence[float] | None = None, offset: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0)
    ) -> Any:
        """Add a copy of the robot under ``/pidga/<name>``, optionally tinted and shifted."""
        mt = _meshcat().transformations
        viz = self._cls(self.robot.full_model, self._geom.copy(), self._geom.copy())
        viz.initViewer(viewer=self.vis)
        root = f"pidga/{name}"
        viz.loadViewerModel(rootNodeName=root, visual_color=None if color is None else list(color))
        if color is not None:
            # Meshes loaded as whole objects ignore visual_color: set each node's colour too.
            for obj in viz.visual_model.geometryObjects:
                node = viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)
                self.vis[node].set_property("color", [float(c) for c in color])
        self.vis[root].set_transform(mt.translation_matrix(list(offset)))
        self.copies[name] = viz
        self.offsets[name] = np.asarray(offset, dtype=float)
        return viz

    def pose(self, name: str, q: np.ndarray, frame: Any = None) -> None:
        """Show copy ``name`` at joint coordinates ``q`` (optionally into an animation frame)."""
        viz = self.copies[name]
        if frame is None:
            viz.display(self.robot.to_full_q(q))
            return
        viewer = viz.viewer
        viz.viewer = frame  # Pinocchio's visualizer writes through .viewer; point it at the frame
        try:
            viz.display(self.robot.to_full_q(q))
        finally:
            viz.viewer = viewer

    def look_from(self, position: Sequence[float]) -> None:
        """Put the default camera at ``position`` [m] (world x, y, z), looking at the origin."""
        x, y, z = (float(c) for c in position)
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])


def _positions(r: Rollout) -> np.ndarray:
    """Recorded joint positions ``(T, n)`` of a rollout."""
    if r.result.q is None:
        raise ViewerError(f"rollout '{r.label}' was simulated without recording (record=False)")
    return r.result.q[r.index]


def build_animation(
    robot: Robot,
    vis: Any,
    rollouts: Sequence[Rollout],
    target: np.ndarray | None = None,
    view: ViewConfig | None = None,
) -> Scene:
    """Put the rollouts side by side (first at the origin, in its URDF colours; the others
    translucent), a ghost of the target pose with each, and their motion as an animation."""
    view = view or ViewConfig()
    if not rollouts:
        raise ViewerError("nothing to show: no rollout given")
    for r in rollouts:
        if r.result.q is None:
            raise ViewerError(f"rollout '{r.label}' was simulated without recording (record=False)")
    meshcat = _meshcat()
    from pidga.outputs import viewer_layout as layout

    scene = Scene(robot, vis, view.geometry, view.clean)
    looking = layout.view_direction(layout.planar_axis(robot))
    right, _ = layout.screen_axes(looking)
    # The size that matters is what one copy sweeps, across the image and overall: its frames
    # and its drawn geometry (a link's mesh or cylinder reaches past its frames; with frames
    # alone the copies of the paper's arm touched).
    paths, origin = [_positions(r) for r in rollouts], [np.zeros(3)] * len(rollouts)
    alone = np.vstack(
        [layout.frame_points(robot, paths, origin), layout.geometry_points(robot, scene._geom, paths, origin)]
    )
    across = float(np.ptp(alone @ right))
    size = max(float(np.ptp(alone, axis=0).max()), 0.1)
    gap = max(1.3 * across, 0.6 * size) if view.spacing is None else view.spacing
    m = len(rollouts)
    side = view.layout == "side"
    offsets = layout.side_by_side(m, gap if side else 0.0, looking)
    scene.legend = []
    for i, r in enumerate(rollouts):
        color = FIRST if i == 0 else PALETTE[(i - 1) % len(PALETTE)]
        scene.add(r.label, color, offsets[i])  # in a row across the image, centred; or overlaid
        scene.legend.append((r.label, color))
        if target is not None and (side or i == 0):
            scene.add(f"{r.label}_target", GHOST, offsets[i])
            scene.pose(f"{r.label}_target", np.asarray(target, dtype=float))
        scene.pose(r.label, _positions(r)[0])
    # Frame the box of everything the robots sweep (their frames and their drawn shapes),
    # three-quarter view (a planar arm face-on).
    trajectories = [_positions(r) for r in rollouts]
    points = np.vstack([layout.frame_points(robot, trajectories, offsets),
                        layout.geometry_points(robot, scene._geom, trajectories, offsets)])  # fmt: skip
    # The links' thickness around their frames, and the labels above them, are in the picture too.
    above = (0.1 + 0.1 + (0 if side else 0.1 * (m - 1))) * size if view.labels else 0.0
    center, eye = layout.camera(points, looking, margin=0.1 * size, above=above)
    # The box centre to the origin, where the camera looks. The robots live under the viewer's
    # own path; the axes are Meshcat's built-in /Axes (vis["Axes"] would be a new, empty node).
    # Meshcat's own /Grid, a floor at the origin, is hidden for a floor under the bases (or
    # below anything that reaches lower) drawn over what the robots sweep.
    shift = meshcat.transformations.translation_matrix
    vis["pidga"].set_transform(shift(list(-center)))
    vis["/Axes"].set_transform(shift(list(-center)))
    vis["/Grid"].set_property("visible", False)
    if not view.clean:
        props.add_floor(vis, meshcat, points, size, -center)
    scene.look_from(eye - center)
    cards = np.zeros((0, 3))
    if view.labels:
        cards = props.add_labels(vis, meshcat, scene.legend, points, offsets, size, eye - center, side)
    # What a page refits its camera to, for its own window (viewer_layout.overlay_html).
    every = np.vstack([points[:: max(1, len(points) // 600)], cards]) - center
    scene.framing = {
        "view": looking.tolist(), "points": np.round(every, 4).tolist(), "margin": 0.1 * size,
        "eye": [float(c) for c in eye - center],
    }  # fmt: skip

    fps, time_scale = view.fps, view.time_scale
    anim = meshcat.animation.Animation(default_framerate=fps)
    duration = max(r.result.duration for r in rollouts)
    frames = int(np.floor(duration / time_scale * fps)) + 1
    for f in range(frames):
        t = min(f * time_scale / fps, duration)
        with anim.at_frame(vis, f) as frame:
            for r in rollouts:
                k = min(int(round(t / r.result.dt)), r.result.t.size - 1)
                scene.pose(r.label, _positions(r)[k], frame)
    vis.set_animation(anim, play=True, repetitions=1)
    scene.time_scale, scene.duration = time_scale, duration
    return scene


def connect(server: MeshcatServer) -> Any:
    """A ``meshcat.Visualizer`` on ``server`` (its URL banner kept off our stdout)."""
    import contextlib
    import io

    meshcat = _meshcat()
    with contextlib.redirect_stdout(io.StringIO()):
        return meshcat.Visualizer(zmq_url=server.zmq_url)


def export_html(
    path: str | Path,
    robot: Robot,
    rollouts: Sequence[Rollout],
    target: np.ndarray | None = None,
    view: ViewConfig | None = None,
) -> Path:
    """Write a self-contained HTML replay (Meshcat's static export) and return its path.

    The scene is recorded in this process (:mod:`pidga.outputs.meshcat_static`, no server);
    the page inlines the viewer's JavaScript and the whole scene and animation, so it plays
    from a file with no server and no network.
    """
    from pidga.outputs.meshcat_static import recording_visualizer
    from pidga.outputs.viewer_layout import overlay_html

    _meshcat()
    vis = recording_visualizer()
    scene = build_animation(robot, vis, rollouts, target, view)
    html = vis.static_html()

    page = overlay_html(robot.name, scene.legend, scene.time_scale, scene.duration, scene.framing)
    return atomic_write_text(path, html.replace("</body>", page + "</body>", 1))


def serve(
    robot: Robot,
    rollouts: Sequence[Rollout],
    target: np.ndarray | None = None,
    view: ViewConfig | None = None,
    port: int | None = None,
    on_ready: Any = None,
    wait: bool = True,
    host: str = "127.0.0.1",
) -> None:
    """Start a Meshcat server, show the rollouts, call ``on_ready(url)``, and wait for Ctrl-C.

    The server is stopped on return, on Ctrl-C and on error. It listens on ``host`` only
    (loopback by default; ``"0.0.0.0"`` shares it with the network).
    """
    with MeshcatServer(port=port, host=host) as server:
        vis = connect(server)
        build_animation(robot, vis, rollouts, target, view)
        if on_ready is not None:
            on_ready(server.web_url)
        if wait:
            import signal
            import time

            def stop(_signum: int, _frame: Any) -> None:
                raise KeyboardInterrupt

            previous = signal.signal(signal.SIGTERM, stop)  # SIGTERM too stops the server cleanly
            try:
                while server.process.poll() is None:
                    time.sleep(0.2)
            except KeyboardInterrupt:
                pass
            finally:
                signal.signal(signal.SIGTERM, previous)
