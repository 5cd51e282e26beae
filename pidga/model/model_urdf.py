"""A robot held as a Pinocchio model: written out as the URDF it is, so every part of pidga works.

pidga keeps a robot as URDF text (its identity in checkpoints, what workers rebuild it from,
what MuJoCo loads). A user holding a ``pinocchio.Model`` (or a ``RobotWrapper``) has no URDF,
so :func:`urdf_from_model` writes the model's own tree as one: a link per joint carrying that
joint's body inertia (Pinocchio has already merged the fixed bodies into it), the joint
placements as origins, the axes, position/velocity/effort limits, damping and friction.
Building a model from that text gives the same dynamics to round-off (``tests/test_robot.py``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from pidga.exceptions import RobotError

_AXES = {"X": "1 0 0", "Y": "0 1 0", "Z": "0 0 1"}
#: Written for a limit Pinocchio holds as unbounded (a URDF revolute joint needs one).
_UNBOUNDED = 1e10


def _num(x: float) -> str:
    return repr(float(x))


def _vec(v: Any) -> str:
    return " ".join(_num(x) for x in np.asarray(v, dtype=float).ravel())


def _kind(joint: Any, name: str, label: str) -> tuple[str, str]:
    """URDF type and axis of a Pinocchio joint model."""
    short = joint.shortname()
    tail = short.removeprefix("JointModel")
    if tail in ("RX", "RY", "RZ"):
        return "revolute", _AXES[tail[1]]
    if tail in ("RUBX", "RUBY", "RUBZ"):
        return "continuous", _AXES[tail[3]]
    if tail in ("PX", "PY", "PZ"):
        return "prismatic", _AXES[tail[1]]
    if tail in ("RevoluteUnaligned", "RevoluteUnboundedUnaligned", "PrismaticUnaligned"):
        kind = {"RevoluteUnaligned": "revolute", "RevoluteUnboundedUnaligned": "continuous"}.get(tail, "prismatic")
        return kind, _vec(joint.extract().axis)
    raise RobotError(label, f"joint '{name}' is a {short}: pidga needs revolute, continuous or prismatic joints")


def _limit(value: float) -> float:
    return value if math.isfinite(value) and abs(value) < 1e300 else math.copysign(_UNBOUNDED, value)


def urdf_from_model(
    model: pin.Model, name: str = "robot", label: str = "<pinocchio model>", continuous: set[str] | None = None
) -> str:
    """URDF text of ``model``'s kinematic tree and dynamics (see the module docstring).

    A free-flyer root joint is welded to the world (as pidga does for example-robot-data's
    floating bases); the joints named in ``continuous`` (revolute without limits) are written
    as ``continuous``. The armature is not written (URDF cannot hold it: see
    :func:`model_armature`). Raises :class:`RobotError` for joints pidga cannot control
    (spherical, planar, ...).
    """
    continuous = continuous or set()
    link = ["world"] + [f"{model.names[j]}_body" for j in range(1, model.njoints)]
    lines = [f'<robot name="{name}">', '  <link name="world"/>']
    for j in range(1, model.njoints):
        joint, jname = model.joints[j], model.names[j]
        inertia = model.inertias[j]
        com, rot = inertia.lever, inertia.inertia
        lines += [
            f'  <link name="{link[j]}">',
            "    <inertial>",
            f'      <origin xyz="{_vec(com)}" rpy="0 0 0"/>',
            f'      <mass value="{_num(inertia.mass)}"/>',
            f'      <inertia ixx="{_num(rot[0, 0])}" ixy="{_num(rot[0, 1])}" ixz="{_num(rot[0, 2])}" '
            f'iyy="{_num(rot[1, 1])}" iyz="{_num(rot[1, 2])}" izz="{_num(rot[2, 2])}"/>',
            "    </inertial>",
            "  </link>",
        ]
        placement = model.jointPlacements[j]
        origin = f'<origin xyz="{_vec(placement.translation)}" rpy="{_vec(pin.rpy.matrixToRpy(placement.rotation))}"/>'
        parent = link[model.parents[j]]
        if joint.shortname() == "JointModelFreeFlyer" and model.parents[j] == 0:
            lines += [f'  <joint name="{jname}" type="fixed">', f'    <parent link="{parent}"/>']
            lines += [f'    <child link="{link[j]}"/>', f"    {origin}", "  </joint>"]
            continue
        kind, axis = _kind(joint, jname, label)
        if jname in continuous and kind == "revolute":
            kind = "continuous"
        iq, iv = joint.idx_q, joint.idx_v
        lines += [
            f'  <joint name="{jname}" type="{kind}">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{link[j]}"/>',
            f"    {origin}",
            f'    <axis xyz="{axis}"/>',
        ]
        # 0 is how a URDF says "no limit" (pidga reads it as inf).
        effort, velocity = (
            x if math.isfinite(x) and x < 1e300 else 0.0 for x in (model.effortLimit[iv], model.velocityLimit[iv])
        )
        bounds = ""
        if kind != "continuous":
            lo, hi = _limit(model.lowerPositionLimit[iq]), _limit(model.upperPositionLimit[iq])
            bounds = f'lower="{_num(lo)}" upper="{_num(hi)}" '
        lines.append(f'    <limit {bounds}effort="{_num(abs(effort))}" velocity="{_num(abs(velocity))}"/>')
        lines.append(f'    <dynamics damping="{_num(model.damping[iv])}" friction="{_num(model.friction[iv])}"/>')
        lines.append("  </joint>")
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def model_armature(model: pin.Model) -> dict[str, float]:
    """The armature of each 1-DoF joint of ``model`` by name (zeros included)."""
    return {
        model.names[j]: float(model.armature[model.joints[j].idx_v])
        for j in range(1, model.njoints)
        if model.joints[j].nv == 1
    }


def from_pinocchio(source: Any, visual: Any = None, collision: Any = None) -> tuple[str, str, Any, Any]:
    """``(label, urdf_xml, display_model, geometry)`` of a ``pinocchio.Model`` or a
    ``RobotWrapper`` (whose geometry models are used unless others are given). The model's
    armature is read by :func:`model_armature`.

    ``display_model`` is the user's own model when geometry comes with it (the viewer draws
    that model's geometry by its frames), else ``None``; ``geometry`` is ``(visual, collision)``
    or ``None``.

    Raises:
        RobotError: ``source`` is neither (naming what it is).
    """
    model = source
    if not isinstance(source, pin.Model):
        model = getattr(source, "model", None)
        if not isinstance(model, pin.Model):
            raise RobotError(
                type(source).__name__,
                "is not a robot pidga can load: give a URDF path or text, an example-robot-data name, "
                "a pinocchio.Model or a pinocchio.RobotWrapper",
            )
        visual = visual if visual is not None else getattr(source, "visual_model", None)
        collision = collision if collision is not None else getattr(source, "collision_model", None)
    name = model.name or "robot"
    label = f"<pinocchio model '{name}'>"
    geometry = None if visual is None and collision is None else (visual, collision)
    return label, urdf_from_model(model, name, label), (model if geometry else None), geometry
