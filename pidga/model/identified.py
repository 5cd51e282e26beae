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
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise RobotError(str(path), f"cannot be read ({type(exc).__name__}: {exc})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise RobotError(str(path), f'is not a pidga identification (no "format": "{FORMAT}")')
    if data.get("version") != VERSION:
        raise RobotError(str(path), f"has version {data.get('version')!r}; this pidga reads version {VERSION}")
    return data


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
