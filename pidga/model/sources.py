"""Where a robot description comes from: a URDF file, URDF text, or example-robot-data.

:func:`resolve_source` turns what a user passes as ``--robot`` (or to
:func:`pidga.load_robot`) into the URDF text, the folders its ``package://`` meshes resolve in,
and the robot's reference posture when example-robot-data ships an SRDF.
"""

from __future__ import annotations

import difflib
import math
import os
import tempfile
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from pidga.exceptions import PidgaWarning, RobotError
from pidga.model.identified import read_identified
from pidga.model.mjcf_robot import is_mjcf, mjcf_file, read_mjcf
from pidga.model.urdf import captured_stderr, read_urdf_file

#: The label of a robot given as URDF text rather than a file or a name.
URDF_LABEL = "<urdf string>"


def example_robot_names() -> list[str]:
    """Names of the robots example-robot-data ships with a URDF."""
    import example_robot_data as erd

    return sorted(name for name, loader in erd.ROBOTS.items() if getattr(loader, "urdf_filename", ""))


def example_robot_at(path: str | os.PathLike[str]) -> str | None:
    """The example-robot-data robot whose URDF file ``path`` is (``None``: none is)."""
    try:
        import example_robot_data as erd
    except ImportError:
        return None
    real = os.path.realpath(path)
    if "example-robot-data" not in real and "example_robot_data" not in real:
        return None  # only erd's own folders hold its files: no need to look further
    found = []
    for name in example_robot_names():
        loader = erd.ROBOTS[name]
        sub = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
        try:
            if os.path.realpath(os.path.join(erd.getModelPath(sub), sub)) == real:
                found.append(name)
        except OSError:
            continue
    # Two loaders may share a file (erd's ur3 loads ur5.urdf): the one the file is named for.
    named = [n for n in found if n in os.path.basename(real)]
    return (named or found)[0] if found else None


def is_floating_base(name: str) -> bool:
    """Whether ``name`` is an example-robot-data robot that it loads with a free-flyer base."""
    try:
        import example_robot_data as erd
    except ImportError:
        return False
    loader = erd.ROBOTS.get(name)
    return bool(getattr(loader, "free_flyer", False))


def example_robot(name: str) -> tuple[str, str, tuple[str, ...], dict[str, float]]:
    """Return URDF path, text, package dirs and reference posture of an example-robot-data robot."""
    import example_robot_data as erd

    loader = erd.ROBOTS.get(name)
    if loader is None or not getattr(loader, "urdf_filename", ""):
        names = example_robot_names()
        close = difflib.get_close_matches(name, names, n=5, cutoff=0.5)
        hint = f"; did you mean {', '.join(close)}?" if close else f"; known: {', '.join(names)}"
        raise RobotError(name, f"no such file and not an example-robot-data robot{hint}")
    sub = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    model_path = erd.getModelPath(sub)
    path = os.path.normpath(os.path.join(model_path, sub))
    xml = read_urdf_file(path)
    path, xml = _named_robot(name, path, xml, set(erd.ROBOTS))
    posture: dict[str, float] = {}
    if getattr(loader, "srdf_filename", ""):
        srdf = os.path.join(model_path, loader.path, loader.srdf_subpath, loader.srdf_filename)
        try:
            full = pin.buildModelFromXML(xml)
            pin.loadReferenceConfigurations(full, srdf)
            if loader.ref_posture in full.referenceConfigurations:
                q = np.array(full.referenceConfigurations[loader.ref_posture])
                posture = joint_positions(full, q)
        except Exception:  # a broken SRDF only loses the home pose, never the robot
            posture = {}
    package_dirs = (os.path.normpath(model_path), os.path.normpath(os.path.join(model_path, "..", "..")))
    return path, xml, package_dirs, posture


def joint_positions(model: pin.Model, q: np.ndarray) -> dict[str, float]:
    """Joint coordinates of the 1-DoF joints of ``model`` at Pinocchio configuration ``q``."""
    out: dict[str, float] = {}
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        if joint.nv != 1:
            continue
        iq = joint.idx_q
        if joint.nq == 2:
            out[model.names[jid]] = float(math.atan2(q[iq + 1], q[iq]))
        else:
            out[model.names[jid]] = float(q[iq])
    return out


@dataclass(frozen=True)
class Source:
    """What a robot source resolves to.

    Attributes:
        label: How pidga names the source in messages (a path, a name, ``"<urdf string>"``).
        xml: URDF text (an MJCF robot's tree written as URDF).
        package_dirs: Folders where ``package://`` mesh paths resolve.
        posture: Reference posture by joint name (example-robot-data's SRDF, an MJCF ``home``
            keyframe), possibly empty.
        armature: Armature by joint name, from an MJCF or an identified robot.
        mjcf_xml: The MJCF text of an MJCF robot, else empty.
        display: A Pinocchio model the viewer draws ``geometry`` by, or ``None``.
        geometry: ``(visual, collision)`` geometry models, or ``None`` (from the URDF).
        joints, locked: The controlled joints and locked positions the source was made for
            (an identified robot), else empty: pidga's defaults.
    """

    label: str
    xml: str
    package_dirs: tuple[str, ...] = ()
    posture: dict[str, float] = field(default_factory=dict)
    armature: dict[str, float] = field(default_factory=dict)
    mjcf_xml: str = ""
    display: Any = None
    geometry: Any = None
    joints: tuple[str, ...] = ()
    locked: dict[str, float] = field(default_factory=dict)


def resolve_source(source: str | os.PathLike[str]) -> Source:
    """Turn a path (URDF, MJCF, an identified robot's folder), URDF or MJCF text or an
    example-robot-data name into a :class:`Source`."""
    if not isinstance(source, (str, os.PathLike)) or not str(source).strip():
        raise RobotError(str(source), "robot must be a URDF or MJCF path or text, or an example-robot-data name")
    text = str(source).strip()
    if text.startswith("<"):
        return _mjcf(str(source), "<mjcf string>", None) if is_mjcf(text) else Source(URDF_LABEL, str(source))
    path = Path(text).expanduser()
    bare = os.sep not in text and not text.startswith(".")
    if bare and path.is_dir() and text in example_robot_names():
        raise RobotError(text, f"is both an example-robot-data robot and a folder here ({path.resolve()}): write "
                         f"./{text} for the folder, or run from another folder for the robot")  # fmt: skip
    if path.is_dir():
        found = read_identified(path)
        return Source(found["label"], found["xml"], found["package_dirs"], found["posture"], found["armature"],
                      joints=found["joints"], locked=found["locked"])  # fmt: skip
    looks_like_path = os.sep in text or text.lower().endswith((".urdf", ".xml")) or text.startswith(".")
    if isinstance(source, os.PathLike) or path.exists() or looks_like_path:
        mjcf = mjcf_file(path) if path.is_file() else None
        if mjcf is not None:
            return _mjcf(mjcf, str(path), str(path))
        xml = read_urdf_file(path)
        shipped = example_robot_at(path)
        if shipped is not None:  # erd's own file by its path: erd's home pose and package folders too
            _, _, dirs, posture = example_robot(shipped)
            return Source(str(path), xml, (str(path.parent.resolve()), *dirs), posture)
        return Source(str(path), xml, (str(path.parent.resolve()),))
    _, xml, dirs, posture = example_robot(text)
    return Source(text, xml, dirs, posture)


def _mjcf(xml: str, label: str, path: str | None) -> Source:
    robot = read_mjcf(xml, label, path)
    display, geometry = None, None
    with tempfile.TemporaryDirectory(prefix="pidga-mjcf-") as tmp:
        if path is None:  # MJCF text: its geometry from a copy (meshes, if any, cannot resolve)
            path = os.path.join(tmp, "robot.xml")
            Path(path).write_text(xml)
        try:
            with captured_stderr():
                visual = pin.buildGeomFromMJCF(robot.model, path, pin.GeometryType.VISUAL)
                collision = pin.buildGeomFromMJCF(robot.model, path, pin.GeometryType.COLLISION)
            display, geometry = robot.model, (visual, collision)
        except Exception as exc:  # the viewer then draws nothing of it, and says so
            warnings.warn(f"{label}: the viewer cannot load this MJCF's geometry ({exc})", PidgaWarning, stacklevel=3)
    return Source(label, robot.urdf_xml, robot.package_dirs, robot.posture, robot.armature, xml, display, geometry)


#: example-robot-data names whose loader gave another robot, and what pidga loaded instead.
SUBSTITUTED: dict[str, str] = {}


def _named_robot(name: str, path: str, xml: str, known: set[str]) -> tuple[str, str]:
    """The URDF of the robot ``name`` asks for. example-robot-data 5.0.0's ``ur3`` loader
    reads ``ur5_robot.urdf``: when the file's ``<robot name>`` is another known robot that
    ``name`` is no variant of, a sibling ``<name>_robot.urdf`` or ``<name>.urdf`` holding the
    named robot is loaded instead (said as a warning); with none, the load is refused."""
    import re

    found = re.search(r"<robot\b[^>]*\bname\s*=\s*[\"']([^\"']+)", xml)
    inside = found.group(1) if found else ""
    if not inside or inside == name or inside not in known or name.startswith(inside):
        return path, xml
    for candidate in (f"{name}_robot.urdf", f"{name}.urdf"):
        sibling = os.path.join(os.path.dirname(path), candidate)
        if os.path.isfile(sibling):
            text = read_urdf_file(sibling)
            again = re.search(r"<robot\b[^>]*\bname\s*=\s*[\"']([^\"']+)", text)
            if again and again.group(1) == name:
                SUBSTITUTED[name] = (
                    f"{name}: example-robot-data's loader reads {os.path.basename(path)}, a '{inside}'; "
                    f"pidga loads {candidate}, the '{name}' itself"
                )
                return sibling, text
    raise RobotError(name, f"example-robot-data's loader gives a '{inside}' ({os.path.basename(path)}), not a '{name}'")


def modelling_notes(xml: str, label: str, controlled: Sequence[str], name: str) -> tuple[str, ...]:
    """Where pidga's model departs from the robot's description, one sentence each: a floating
    base (example-robot-data's free flyer, or a URDF ``floating`` joint) held fixed, and mimic
    joints controlled as independent joints."""
    import xml.etree.ElementTree as ET

    notes = [SUBSTITUTED[name]] if name in SUBSTITUTED else []
    root = ET.fromstring(xml)
    children = {child.get("link") for j in root.findall("joint") if (child := j.find("child")) is not None}
    base = next((link.get("name") for link in root.findall("link") if link.get("name") not in children), "?")
    if is_floating_base(name):
        notes.append(
            f"{label}: has a floating base; pidga welds its root link '{base}' to the world "
            "(the results are those of the robot held in place)"
        )
    for joint in root.findall("joint"):
        if joint.get("type") == "floating":
            notes.append(f"{label}: joint '{joint.get('name')}' is floating; pidga holds it fixed")
        mimic = joint.find("mimic")
        if mimic is not None and joint.get("name") in controlled:
            notes.append(
                f"{label}: joint '{joint.get('name')}' mimics '{mimic.get('joint')}' in the URDF; pidga controls "
                "it as an independent joint (leave it out of --joints to lock it)"
            )
    return tuple(notes)
