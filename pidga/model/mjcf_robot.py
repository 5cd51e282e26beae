"""A robot described in MuJoCo's MJCF (as MuJoCo Menagerie ships its arms).

Pinocchio's MJCF parser builds the model: bodies, joints, inertias (explicit ``<inertial>``,
``fullinertia`` included, or computed from the geoms as MuJoCo does), default classes resolved,
each joint's ``armature``, ``damping`` and ``frictionloss``. pidga then holds the robot as it
holds a ``pinocchio.Model`` (:mod:`pidga.model.model_urdf`): the model's tree written out as a
URDF, damping and friction in its ``<dynamics>``, the armature beside it (URDF cannot hold
one). What the parser leaves out is read here from the MJCF text:

- **effort limits**: each controlled joint's actuator ``forcerange`` (times ``|gear|``; for a
  ``<motor>`` without one, its ``ctrlrange`` times ``|gear|``), or the joint's own
  ``actuatorfrcrange``, default classes resolved as MuJoCo resolves them;
- **home**: the keyframe named ``home`` (Menagerie's convention), else zero;
- a hinge without a range is unbounded: a ``continuous`` joint for pidga.

Velocity limits do not exist in MJCF (none, as a URDF without one). The MJCF text is kept
(:attr:`pidga.model.robot.Robot.mjcf_xml`): ``pidga verify`` runs that file in MuJoCo.
"""

from __future__ import annotations

import math
import os
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import pinocchio as pin

from pidga.exceptions import RobotError
from pidga.model.model_urdf import urdf_from_model
from pidga.model.urdf import captured_stderr

#: Actuator elements of MJCF (all share one set of defaults in a ``<default>`` class).
ACTUATOR_TAGS = ("general", "motor", "position", "velocity", "intvelocity", "damper", "cylinder", "muscle", "adhesion")


@dataclass(frozen=True)
class MjcfRobot:
    """What an MJCF file gives pidga: the URDF of its tree and what a URDF cannot hold."""

    label: str
    urdf_xml: str
    package_dirs: tuple[str, ...]
    posture: dict[str, float]
    armature: dict[str, float]
    mjcf_xml: str
    model: pin.Model
    path: str


#: Limits on an MJCF file's shape: joints, ``<default>`` nesting and ``<include>`` depth.
MAX_JOINTS = 200
MAX_DEFAULT_DEPTH = 50
MAX_INCLUDE_DEPTH = 8


def is_mjcf(text: str) -> bool:
    """Whether ``text`` is an MJCF document (its root element is ``<mujoco>``)."""
    head = text.lstrip()
    if head.startswith("<?xml"):
        head = head[head.find("?>") + 2 :].lstrip()
    while head.startswith(("<!--", "<!DOCTYPE", "<!doctype")):
        end = "-->" if head.startswith("<!--") else ">"
        head = head[head.find(end) + len(end) :].lstrip()
    return head.startswith("<mujoco") and (len(head) == 7 or not head[7].isalnum())


def read_mjcf(xml: str, label: str, path: str | None = None) -> MjcfRobot:
    """Build the robot of an MJCF text (``path``: its file, for includes and meshes).

    Raises:
        RobotError: The text is not valid XML, or Pinocchio cannot build a model from it.
    """
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise RobotError(label, f"is not valid MJCF XML ({exc})") from None
    base = Path(path).parent.resolve() if path else None
    included = expand_includes(root, base, label)
    _check_shape(root, label)
    if included:  # Pinocchio's parser skips <include>: it reads the file with them spliced in
        xml_flat = _absolute_assets(root, base)
        with tempfile.TemporaryDirectory(prefix="pidga-mjcf-") as tmp:
            model = _build(xml_flat, label, os.path.join(tmp, "robot.xml"))
    elif path is None:
        with tempfile.TemporaryDirectory(prefix="pidga-mjcf-") as tmp:
            model = _build(xml, label, os.path.join(tmp, "robot.xml"))
    else:
        model = _build(None, label, path)
    names = [model.names[j] for j in range(1, model.njoints)]
    if not names:
        raise RobotError(label, "has no joint pidga can control")
    _check_physics(model, names, label)
    effort = _effort_limits(root, names)
    for j, name in enumerate(names, start=1):
        if name in effort:
            model.effortLimit[model.joints[j].idx_v] = effort[name]
    armature = {n: float(model.armature[model.joints[j].idx_v]) for j, n in enumerate(names, start=1)}
    model.armature[:] = 0.0
    unbounded = {
        n for j, n in enumerate(names, start=1)
        if model.joints[j].nq == 1 and not math.isfinite(model.upperPositionLimit[model.joints[j].idx_q])
        and "R" in model.joints[j].shortname().removeprefix("JointModel")[:1]
    }  # fmt: skip
    name = root.get("model") or Path(label).stem or "robot"
    urdf_xml = urdf_from_model(model, name, label, continuous=unbounded)
    dirs = (str(Path(path).parent.resolve()),) if path else ()
    return MjcfRobot(label, urdf_xml, dirs, _home(root, model), armature, xml, model, path or "")


def _build(xml: str | None, label: str, path: str) -> pin.Model:
    if xml is not None:
        Path(path).write_text(xml)
    try:
        with captured_stderr() as said:
            return pin.buildModelFromMJCF(path)
    except Exception as exc:  # Pinocchio raises RuntimeError/ValueError with C++ text
        detail = " ".join(said.getvalue().split())[:300]
        raise RobotError(
            label, f"Pinocchio cannot build a model from this MJCF ({exc}{'; ' + detail if detail else ''})"
        ) from None


def mjcf_defaults(root: ET.Element) -> dict[str, dict[str, dict[str, str]]]:
    """``{class: {tag: attributes}}`` of the ``<default>`` tree with inheritance applied
    (``"main"`` is the top class); every actuator tag is also filed under ``"actuator"`` (they
    share one set of defaults in MuJoCo)."""
    out: dict[str, dict[str, dict[str, str]]] = {}
    stack: list[tuple[ET.Element, dict[str, dict[str, str]]]] = [(top, {}) for top in root.findall("default")]
    while stack:  # iteratively: a file nested thousands deep is read, not a RecursionError
        node, inherited = stack.pop()
        mine = {tag: dict(attrs) for tag, attrs in inherited.items()}
        for child in node:
            if child.tag == "default":
                continue
            mine.setdefault(child.tag, {}).update(child.attrib)
            if child.tag in ACTUATOR_TAGS:
                mine.setdefault("actuator", {}).update(child.attrib)
        out[node.get("class", "main")] = mine
        stack.extend((child, mine) for child in node if child.tag == "default")
    return out


def _numbers(text: str | None) -> list[float]:
    try:
        return [float(x) for x in (text or "").split()]
    except ValueError:
        return []


def _effort_limits(root: ET.Element, joints: list[str]) -> dict[str, float]:
    """Largest torque each joint's actuators can apply [N*m or N] (see the module docstring)."""
    defaults = mjcf_defaults(root)
    out: dict[str, float] = {}
    classes = _joint_classes(root)
    for joint in root.iter("joint"):
        name = joint.get("name")
        attrs = {**defaults.get(classes.get(name or "", "main"), {}).get("joint", {}), **joint.attrib}
        frc = _numbers(attrs.get("actuatorfrcrange"))
        if name in joints and len(frc) == 2 and attrs.get("actuatorfrclimited", "auto") != "false":
            out[name] = max(abs(frc[0]), abs(frc[1]))
    found: dict[str, float] = {}
    for block in root.findall("actuator"):
        for act in block:
            if act.tag not in ACTUATOR_TAGS or act.get("joint") not in joints:
                continue
            attrs = {**defaults.get(act.get("class", "main"), {}).get("actuator", {}), **act.attrib}
            gear = abs((_numbers(attrs.get("gear")) or [1.0])[0])
            limit = _range(attrs, "force")
            if limit is None and act.tag == "motor":
                limit = _range(attrs, "ctrl")
            if limit is not None:
                target = str(act.get("joint"))
                found[target] = found.get(target, 0.0) + limit * gear
    for target, value in found.items():
        out[target] = min(out.get(target, math.inf), value)
    return out


def _range(attrs: dict[str, str], kind: str) -> float | None:
    span = _numbers(attrs.get(f"{kind}range"))
    if len(span) != 2 or attrs.get(f"{kind}limited", "auto") == "false" or span[0] >= span[1]:
        return None
    return max(abs(span[0]), abs(span[1]))


def _joint_classes(root: ET.Element) -> dict[str, str]:
    """The default class of each named joint: its ``class``, else the nearest body ``childclass``."""
    out: dict[str, str] = {}

    def walk(node: ET.Element, childclass: str) -> None:
        for child in node:
            if child.tag == "joint" and child.get("name"):
                out[str(child.get("name"))] = child.get("class", childclass)
            elif child.tag in ("body", "worldbody", "frame"):
                walk(child, child.get("childclass", childclass))

    for world in root.findall("worldbody"):
        walk(world, "main")
    return out


def _home(root: ET.Element, model: pin.Model) -> dict[str, float]:
    """Joint positions of the keyframe named ``home``, if the file has one."""
    for key in root.iter("key"):
        if key.get("name") == "home":
            qpos = _numbers(key.get("qpos"))
            out: dict[str, float] = {}
            for j in range(1, model.njoints):
                joint = model.joints[j]
                if joint.nq == 1 and joint.idx_q < len(qpos):
                    out[model.names[j]] = float(qpos[joint.idx_q])
            return out
    return {}


def mjcf_file(path: str | os.PathLike[str]) -> str | None:
    """The text of ``path`` if it is an MJCF file, else ``None``."""
    try:
        text = Path(path).read_text(errors="replace")
    except OSError:
        return None
    return text if is_mjcf(text) else None


def expand_includes(root: ET.Element, base: Path | None, label: str, depth: int = 0) -> list[str]:
    """Splice every ``<include file=...>`` of ``root`` in place (the included ``<mujoco>``'s
    children), as MuJoCo does; the files included. A file outside the model's folder (``../``,
    an absolute path), one that is missing or not MJCF, or includes nested deeper than
    :data:`MAX_INCLUDE_DEPTH` are refused, naming the include."""
    found: list[str] = []
    for parent in list(root.iter()):
        for child in list(parent):
            if child.tag != "include":
                continue
            name = child.get("file", "")
            if base is None:
                raise RobotError(label, f"includes '{name}': give the MJCF as a file, so that its includes resolve")
            target = (base / name).resolve()
            if Path(name).is_absolute() or base not in target.parents:
                raise RobotError(label, f"includes '{name}', outside the model's folder {base}: pidga reads only "
                                 "includes inside it (copy the file beside the model)")  # fmt: skip
            if depth >= MAX_INCLUDE_DEPTH:
                raise RobotError(label, f"includes nest deeper than {MAX_INCLUDE_DEPTH} files (at '{name}')")
            try:
                sub = ET.fromstring(target.read_text(encoding="utf-8"))
            except (OSError, UnicodeDecodeError, ET.ParseError) as exc:
                raise RobotError(label, f"cannot read its include '{name}' ({exc})") from None
            if sub.tag != "mujoco":
                raise RobotError(label, f"its include '{name}' is not MJCF (its root is <{sub.tag}>)")
            found += [name, *expand_includes(sub, base, label, depth + 1)]
            at = list(parent).index(child)
            parent.remove(child)
            for k, element in enumerate(list(sub)):
                parent.insert(at + k, element)
    return found


def _absolute_assets(root: ET.Element, base: Path | None) -> str:
    """The flattened text with the compiler's asset folders made absolute (it is parsed from
    another folder)."""
    if base is not None:
        compiler = root.find("compiler")
        if compiler is None:
            compiler = ET.SubElement(root, "compiler")
        for key in ("meshdir", "texturedir", "assetdir"):
            compiler.set(key, str((base / compiler.get(key, "")).resolve()))
    return ET.tostring(root, encoding="unicode")


def _check_shape(root: ET.Element, label: str) -> None:
    """Refuse what no arm is before Pinocchio sees it: no ``<worldbody>``, too many joints, an
    unnamed joint, ``<default>`` classes nested without end."""
    if root.find("worldbody") is None:
        raise RobotError(label, "has no <worldbody>: there is no robot in it")
    joints = list(root.iter("joint"))
    if len(joints) > MAX_JOINTS:
        raise RobotError(label, f"has {len(joints)} joints, more than the {MAX_JOINTS} pidga tunes")
    for body in root.iter("body"):
        for joint in body.findall("joint"):
            if joint.get("name") is not None and not joint.get("name", "").strip():
                raise RobotError(label, "has a joint with an empty name: name every joint pidga is to control")

    def depth(element: ET.Element, level: int) -> int:
        if level > MAX_DEFAULT_DEPTH:
            return level
        inner = [depth(d, level + 1) for d in element.findall("default")]
        return max(inner, default=level)

    for top in root.findall("default"):
        if depth(top, 1) > MAX_DEFAULT_DEPTH:
            raise RobotError(label, f"nests <default> classes deeper than {MAX_DEFAULT_DEPTH}")
    # The values as written (defaults included): a parser may drop what it finds odd, MuJoCo may take it.
    checks = {"inertial": (("mass", True),), "geom": (("mass", False),),
              "joint": (("armature", False), ("damping", False), ("frictionloss", False))}  # fmt: skip
    for tag, fields in checks.items():
        for element in root.iter(tag):
            for field, positive in fields:
                text = element.get(field)
                if text is None:
                    continue
                try:
                    value = float(text)
                except ValueError:
                    value = math.nan
                if not math.isfinite(value) or value < 0 or (positive and value == 0):
                    owner = element.get("name") or element.get("class") or tag
                    need = "> 0" if positive else ">= 0"
                    raise RobotError(label, f"<{tag}> '{owner}': {field}=\"{text}\" (must be finite and {need})")


def _check_physics(model: pin.Model, names: list[str], label: str) -> None:
    """Refuse the joint and body values no physical arm has: non-finite or negative armature,
    damping or dry friction, and a body of non-finite or negative mass (MuJoCo takes some)."""
    import numpy as np

    for j, name in enumerate(names, start=1):
        iv = model.joints[j].idx_v
        for field, values in (
            ("armature", model.armature),
            ("damping", model.damping),
            ("frictionloss", model.friction),
        ):
            value = float(values[iv])
            if not math.isfinite(value) or value < 0:
                raise RobotError(label, f"joint '{name}': {field}={value:g} (must be finite and >= 0)")
        body = model.inertias[j]
        if not (math.isfinite(body.mass) and body.mass >= 0 and np.isfinite(np.asarray(body.inertia)).all()):
            raise RobotError(label, f"the body moved by joint '{name}' has mass {body.mass:g}: must be finite and >= 0")
