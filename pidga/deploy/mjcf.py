"""MuJoCo's side of a robot: its URDF made ready for MuJoCo, and MJCF actuator elements.

Only the dynamics matter to pidga, so the URDF handed to MuJoCo keeps the links' inertias and
the joints and drops everything else: visual and collision geometry (no mesh files needed),
``<mimic>`` tags (pidga controls a mimic joint on its own), and the joints pidga keeps locked,
which become fixed joints at their locked positions (folded into the joint's origin).

The actuators are MuJoCo ``<position>`` elements, ``force = kp (ctrl - q) - kv qdot`` clipped at
``forcerange``; :func:`actuator_xml` writes them as an includable ``<mujoco>`` file and
:func:`read_actuators` reads the gains of such elements back (``<position>`` or the equivalent
``<general>``, with ``<default>`` classes resolved).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin

from pidga.exceptions import ConfigError, PidgaError
from pidga.model.mjcf_robot import mjcf_defaults
from pidga.model.robot import Robot

#: What to install when MuJoCo is missing.
INSTALL_HINT = 'pip install mujoco (in a clone of pidga: pip install -e ".[verify]")'


def import_mujoco() -> Any:
    """The ``mujoco`` module, or a :class:`PidgaError` saying how to install it."""
    try:
        import mujoco
    except ImportError:
        raise PidgaError(f"MuJoCo is not installed: {INSTALL_HINT}") from None
    # A half-uninstalled or foreign package imports but lacks what pidga calls.
    missing = [
        name for name in ("MjSpec", "MjData", "mj_step", "mj_forward", "mjtIntegrator") if not hasattr(mujoco, name)
    ]
    if missing:
        where = getattr(mujoco, "__file__", None) or "an empty package"
        raise PidgaError(
            f"the mujoco package at {where} is incomplete (no {', '.join(missing)}): reinstall it, {INSTALL_HINT}"
        )
    return mujoco


def _floats(text: str | None, count: int, default: float = 0.0) -> np.ndarray:
    values = [float(x) for x in (text or "").split()]
    return np.array(values + [default] * (count - len(values)))[:count]


def _fmt(values: Sequence[float] | np.ndarray) -> str:
    return " ".join(repr(float(v)) for v in values)


def dynamics_urdf(robot: Robot) -> str:
    """``robot``'s URDF reduced to what its dynamics need (see the module's docstring)."""
    root = ET.fromstring(robot.urdf_xml)
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    for joint in root.iter("joint"):
        for mimic in joint.findall("mimic"):
            joint.remove(mimic)
        name = joint.get("name", "")
        if name in robot.locked:
            _fold(joint, float(robot.locked[name]))
    for extra in root.findall("mujoco"):
        root.remove(extra)
    options = ET.SubElement(root, "mujoco")
    ET.SubElement(options, "compiler", fusestatic="false", discardvisual="true", balanceinertia="false")
    return ET.tostring(root, encoding="unicode")


def _fold(joint: ET.Element, position: float) -> None:
    """Make ``joint`` a fixed joint whose origin includes its motion to ``position``."""
    kind = joint.get("type")
    origin = joint.find("origin")
    if origin is None:
        origin = ET.SubElement(joint, "origin")
    xyz = _floats(origin.get("xyz"), 3)
    rotation = pin.rpy.rpyToMatrix(*_floats(origin.get("rpy"), 3))
    axis_el = joint.find("axis")
    axis = _floats(axis_el.get("xyz") if axis_el is not None else "1 0 0", 3)
    axis = axis / np.linalg.norm(axis)
    if kind in ("revolute", "continuous"):
        rotation = rotation @ pin.AngleAxis(position, axis).matrix()
    elif kind == "prismatic":
        xyz = xyz + rotation @ axis * position
    origin.set("xyz", _fmt(xyz))
    origin.set("rpy", _fmt(pin.rpy.matrixToRpy(rotation)))
    joint.set("type", "fixed")


def actuator_xml(
    joint_names: Sequence[str],
    kp: Sequence[float],
    kv: Sequence[float],
    forcerange: Sequence[float] | np.ndarray | None,
    model: str = "pidga",
    comment: str = "",
) -> str:
    """An includable MJCF file with one ``<position>`` actuator per joint.

    Args:
        joint_names: The joints, as named in the URDF (and so in MuJoCo's model).
        kp, kv: Position gain [N*m/rad] and velocity damping [N*m*s/rad] of each.
        forcerange: Symmetric force limit of each [N*m or N] (``inf``: unlimited), or ``None``.
        model: The ``model`` attribute of the ``<mujoco>`` element.
        comment: Text for a comment at the top (what the gains are, what was dropped).
    """
    lines = ['<?xml version="1.0"?>']
    if comment:
        lines.append("<!--")
        lines += ["  " + line.replace("--", "- -") for line in comment.strip().splitlines()]
        lines.append("-->")
    lines += [f"<mujoco model={quoteattr(str(model))}>", "  <actuator>"]
    for j, name in enumerate(joint_names):
        attrs = f"name={quoteattr(f'{name}_position')} joint={quoteattr(str(name))}"
        attrs += f' kp="{float(kp[j])!r}" kv="{float(kv[j])!r}"'
        limit = None if forcerange is None else float(forcerange[j])
        if limit is not None and math.isfinite(limit):
            attrs += f' forcelimited="true" forcerange="{-limit!r} {limit!r}"'
        lines.append(f"    <position {attrs}/>")
    lines += ["  </actuator>", "</mujoco>", ""]
    return "\n".join(lines)


def read_actuators(xml: str, source: str = "MJCF") -> dict[str, tuple[float, float]]:
    """``{joint: (kp, kv)}`` of the position-servo actuators in an MJCF text.

    Reads ``<position kp kv>`` and ``<general>`` elements whose ``gainprm``/``biasprm`` make a
    position servo (``biasprm = 0 -kp -kv``), with attributes inherited from ``<default>``
    classes. Actuators on tendons or sites, and other kinds (motors, velocity servos), are skipped.

    Raises:
        ConfigError: The text is not XML, or has no position actuator on a joint.
    """
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise ConfigError("baseline_from", f"{source} is not valid XML: {exc}") from None
    defaults = mjcf_defaults(root)
    found: dict[str, tuple[float, float]] = {}
    for block in root.iter("actuator"):
        for element in block:
            tag = element.tag
            if tag not in ("position", "general"):
                continue
            attrs = {**defaults.get(element.get("class", "main"), {}).get(tag, {}), **element.attrib}
            joint = attrs.get("joint")
            if not joint:
                continue
            if tag == "position":
                kp, kv = float(attrs.get("kp", 1.0)), float(attrs.get("kv", 0.0))
            else:
                gain = _floats(attrs.get("gainprm", "1"), 3)
                bias = _floats(attrs.get("biasprm"), 3)
                if attrs.get("gaintype", "fixed") != "fixed" or attrs.get("biastype") != "affine":
                    continue
                if not math.isclose(bias[1], -gain[0], rel_tol=1e-9, abs_tol=1e-12):
                    continue
                kp, kv = float(gain[0]), float(-bias[2])
            found[joint] = (kp, kv)
    if not found:
        raise ConfigError(
            "baseline_from", f"{source} has no <position> (or position-servo <general>) actuator on a joint"
        )
    return found
