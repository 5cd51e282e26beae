"""Reading the folder ``pidga identify`` writes, as a robot source.

The folder holds ``identified.json`` (every identified parameter with its standard error and
unit, the fit's figures, and where the robot came from) and ``robot.urdf`` (the robot's URDF
with the identified damping and friction in each joint's ``<dynamics>`` and the payload as a
link). The armature is in the JSON (URDF cannot hold one). :func:`read_identified` returns
what :func:`pidga.model.sources.resolve_source` needs; the folder then loads as a robot
everywhere (``--robot DIR``, ``load_robot(DIR)``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from pidga.exceptions import RobotError

#: File names inside an identified robot's folder, and the JSON's format tag.
IDENTIFIED_JSON = "identified.json"
IDENTIFIED_URDF = "robot.urdf"
FORMAT = "pidga-identified"
VERSION = 1


def read_json(folder: str | Path) -> dict[str, Any]:
    """``identified.json`` of ``folder``, checked for its format and version."""
    path = Path(folder) / IDENTIFIED_JSON
    if not path.is_file():
        raise RobotError(
            str(folder),
            f"is a directory without {IDENTIFIED_JSON}: give a URDF or MJCF file, or a folder `pidga identify` wrote",
        )
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:  # ValueError: a 5000-digit number
        raise RobotError(str(path), f"cannot be read ({type(exc).__name__}: {str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise RobotError(str(path), f'is not a pidga identification (no "format": "{FORMAT}")')
    if data.get("version") != VERSION:
        raise RobotError(str(path), f"has version {data.get('version')!r}; this pidga reads version {VERSION}")
    problem = document_problem(data)
    if problem:
        raise RobotError(str(path), problem)
    return data


def _number(x: Any) -> bool:
    """A finite JSON number (a 5000-digit integer is none: no float holds it)."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return False
    try:
        return math.isfinite(float(x))
    except OverflowError:
        return False


def document_problem(data: dict[str, Any]) -> str:
    """What is wrong with an ``identified.json`` document's shape, or ``""``."""
    robot = data.get("robot")
    if not isinstance(robot, dict):
        return "'robot' must be a table"
    joints = robot.get("joints")
    if not (isinstance(joints, list) and joints and all(isinstance(j, str) for j in joints)):
        return "'robot.joints' must be a list of joint names"
    dirs = robot.get("package_dirs", [])
    if not (isinstance(dirs, list) and all(isinstance(d, str) for d in dirs)):
        return "'robot.package_dirs' must be a list of folders"
    for key in ("home", "locked"):
        table = robot.get(key, {})
        if not (isinstance(table, dict) and all(_number(v) for v in table.values())):
            return f"'robot.{key}' must map joint names to numbers"
    params = data.get("parameters", {})
    if not isinstance(params, dict):
        return "'parameters' must be a table"
    for kind in ("armature", "damping", "friction", "mass_scale"):
        table = params.get(kind)
        if table is None:
            continue
        if not isinstance(table, dict):
            return f"'parameters.{kind}' must map joint names to entries"
        for joint, entry in table.items():
            if joint not in joints:
                return f"'parameters.{kind}' names {joint}, which is not one of robot.joints"
            if not isinstance(entry, dict) or not _number(entry.get("value")):
                return f"'parameters.{kind}.{joint}.value' must be a finite number"
            std = entry.get("std")
            if std is not None and not (_number(std) and float(std) >= 0):
                return f"'parameters.{kind}.{joint}.std' must be a number >= 0 or null, got {std!r}"
            if kind != "mass_scale" and float(entry["value"]) < 0:
                return f"'parameters.{kind}.{joint}.value' must be >= 0, got {entry['value']!r}"
    payload = params.get("payload")
    if payload is not None:
        mass = payload.get("mass") if isinstance(payload, dict) else None
        com = payload.get("com") if isinstance(payload, dict) else None
        if not (isinstance(mass, dict) and _number(mass.get("value"))):
            return "'parameters.payload.mass.value' must be a finite number"
        if mass.get("std") is not None and not (_number(mass["std"]) and float(mass["std"]) >= 0):
            return "'parameters.payload.mass.std' must be a number >= 0 or null"
        value = com.get("value") if isinstance(com, dict) else None
        if not (isinstance(value, list) and len(value) == 3 and all(_number(c) for c in value)):
            return "'parameters.payload.com.value' must be 3 numbers [m]"
        if not isinstance(payload.get("frame"), str):
            return "'parameters.payload.frame' must be a link name"
    return ""


def read_identified(folder: str | Path) -> dict[str, Any]:
    """``{label, xml, package_dirs, posture, armature, joints, locked}`` of an identified robot."""
    data = read_json(folder)
    urdf = Path(folder) / IDENTIFIED_URDF
    try:
        xml = urdf.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RobotError(str(urdf), f"cannot be read ({exc})") from None
    stored = data.get("robot")
    robot: dict[str, Any] = stored if isinstance(stored, dict) else {}
    armature = {}
    for joint, entry in (data.get("parameters", {}).get("armature") or {}).items():
        value = entry.get("value") if isinstance(entry, dict) else None
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value) or value < 0:
            raise RobotError(
                str(folder), f"{IDENTIFIED_JSON}: armature of {joint} must be a number >= 0, got {value!r}"
            )
        armature[str(joint)] = float(value)

    def floats(key: str) -> dict[str, float]:
        table = robot.get(key) or {}
        if not isinstance(table, dict) or not all(isinstance(v, (int, float)) for v in table.values()):
            raise RobotError(str(folder), f"{IDENTIFIED_JSON}: robot.{key} must map joints to numbers")
        return {str(k): float(v) for k, v in table.items()}

    return {
        "label": str(folder),
        "xml": xml,
        "package_dirs": tuple(str(d) for d in robot.get("package_dirs", ())),
        "posture": floats("home"),
        "armature": armature,
        "joints": tuple(str(j) for j in robot.get("joints", ())),
        "locked": floats("locked"),
    }
