"""The identified robot as a folder: ``identified.json`` and ``robot.urdf`` (read back by
:mod:`pidga.model.identified`), and robust scenarios centred on it.

``identified.json`` holds, per joint and with units, every parameter the fit estimated (value
and standard error), the payload (mass, centre of mass in its link's axes, the link), the fit's
figures (held-out RMS residual per joint, the regressor's condition number, samples, filter)
and where the robot came from. Files are written whole or not at all (a temporary file renamed
into place).
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np

from pidga.exceptions import ConfigError
from pidga.ident.fit import JOINT_KINDS, PAYLOAD_KINDS, Identified
from pidga.ident.inertial import write_links
from pidga.model.identified import FORMAT, IDENTIFIED_JSON, IDENTIFIED_URDF, VERSION, read_json
from pidga.model.robot import Robot
from pidga.model.urdf_edit import PAYLOAD_LINK, add_payload, remove_mass, set_joint_dynamics
from pidga.outputs.results import atomic_write_text

#: Scenario ranges span this many standard errors each side of the identified value.
SPREAD = 2.0


def identified_urdf(robot: Robot, result: Identified) -> str:
    """``robot``'s URDF with the identified damping, friction and payload written in."""
    root = ET.fromstring(robot.urdf_xml)
    if any(link.get("name") == PAYLOAD_LINK for link in root.findall("link")):
        raise ConfigError("--robot", f"{robot.source} already carries a pidga payload: identify from its own URDF")
    names = robot.joint_names
    set_joint_dynamics(
        root, dict(zip(names, result.damping, strict=True)), dict(zip(names, result.friction, strict=True))
    )
    if result.inertial is not None:
        write_links(root, robot, result.inertial)
    mass = 0.0 if result.payload is None else float(result.payload["mass"])  # type: ignore[arg-type]
    if result.payload is not None and mass != 0.0:
        com = [float(c) for c in np.asarray(result.payload["com"], dtype=float)]
        frame = str(result.payload["frame"])
        if mass > 0:
            inertia = np.asarray(result.payload.get("inertia", np.zeros((3, 3))), dtype=float)
            add_payload(root, frame, mass, com, inertia, robot=robot.name)  # type: ignore[arg-type]
        else:  # a tool or hand the URDF has and the arm does not: taken off the link
            remove_mass(root, frame, mass, com, robot=robot.name)
    return ET.tostring(root, encoding="unicode")


def _entry(result: Identified, name: str, value: float, std: float, unit: str) -> dict[str, Any]:
    if name in result.at_zero:  # held at its bound: no estimate, so no error bar
        return {"value": value, "std": None, "unit": unit, "identified": False,
                "why": "held at its bound (its unconstrained estimate was negative): not identified"}  # fmt: skip
    return {"value": value, "std": std, "unit": unit}


def document(robot: Robot, result: Identified, log_source: str, model: dict[str, Any] | None = None) -> dict[str, Any]:
    """The content of ``identified.json`` (``model``: how the model was chosen, when it was)."""
    value = dict(zip(result.names, result.values.tolist(), strict=True))
    std = dict(zip(result.names, result.std.tolist(), strict=True))
    parameters: dict[str, Any] = {}
    for kind, unit in JOINT_KINDS.items():
        if f"{robot.joint_names[0]}.{kind}" not in value:
            continue
        parameters[kind] = {
            j: _entry(result, f"{j}.{kind}", value[f"{j}.{kind}"], std[f"{j}.{kind}"], unit) for j in robot.joint_names
        }
    if result.payload is not None:
        p = result.payload
        parameters["payload"] = {
            "frame": p["frame"],
            "mass": _entry(result, "payload.mass", float(p["mass"]), float(p["mass_std"]), PAYLOAD_KINDS["mass"]),  # type: ignore[arg-type]
            "com": {"value": np.asarray(p["com"]).tolist(), "std": _finite(p["com_std"]), "unit": "m"},
        }
        if "inertia" in p:
            parameters["payload"]["inertia"] = {
                "value": np.asarray(p["inertia"], dtype=float).tolist(),
                "unit": "kg*m^2",
                "about": "its centre of mass, in the frame's axes",
            }
    if result.inertial is not None:
        fit = result.inertial
        parameters["mass_scale"] = {
            j: {"value": float(fit.scale[i]), "std": float(fit.std[i]), "unit": "1", "kept": j in fit.kept}
            for i, j in enumerate(fit.bodies)
        }
    spec = robot.spec()
    return {
        "format": FORMAT,
        "version": VERSION,
        "robot": {
            "source": robot.source,
            "name": robot.name,
            "joints": list(robot.joint_names),
            "locked": dict(spec.locked),
            "home": dict(zip(robot.joint_names, robot.home.tolist(), strict=True)),
            "package_dirs": list(robot.package_dirs),
        },
        "parameters": parameters,
        **({"model": model} if model else {}),
        "fit": {
            "log": log_source,
            "rms_residual_holdout": _per_joint(robot, result.rms_holdout, "N*m"),
            "rms_residual_fit": _per_joint(robot, result.rms_fit, "N*m"),
            "rms_effort_holdout": _per_joint(robot, result.rms_effort, "N*m"),
            "condition_number": result.condition,
            "samples": result.samples,
            "holdout_samples": result.holdout_samples,
            "rate_hz": result.rate,
            "filter": {
                "kind": "zero-phase Butterworth",
                "cutoff_hz": result.config.cutoff,
                "order": result.config.order,
            },
            "held_at_zero": list(result.at_zero),
            "velocity_rms": _per_joint(robot, result.motion, "rad/s"),
        },
    }


def _finite(values: Any) -> list[float | None]:
    return [float(x) if math.isfinite(float(x)) else None for x in np.asarray(values, dtype=float)]


def _per_joint(robot: Robot, values: np.ndarray, unit: str) -> dict[str, Any]:
    return {"unit": unit, **dict(zip(robot.joint_names, np.asarray(values, dtype=float).tolist(), strict=True))}


def write_folder(
    folder: str | Path, robot: Robot, result: Identified, log_source: str, model: dict[str, Any] | None = None
) -> Path:
    """Write ``identified.json`` and ``robot.urdf`` into ``folder`` (created if needed)."""
    out = Path(folder)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError("--out", f"{out}: cannot create the folder ({exc.strerror or exc})") from None
    atomic_write_text(out / IDENTIFIED_URDF, identified_urdf(robot, result))
    atomic_write_text(out / IDENTIFIED_JSON, json.dumps(document(robot, result, log_source, model), indent=2) + "\n")
    return out


def scenario_ranges(folder: str | Path, robot: Robot) -> dict[str, tuple[float, float]]:
    """Model ranges for robust tuning centred on an identification: the armature, damping and
    friction factors spanning :data:`SPREAD` standard errors of the least certain joint (its
    relative error capped at 1: a factor never below 0), the payload ``+-`` as much about the
    identified mass (added to, or taken from, the payload ``robot`` carries when ``robot`` is
    the identified folder; otherwise the identified payload is the range's centre) and its
    centre of mass."""
    data = read_json(folder)
    theirs = tuple(data["robot"]["joints"])
    if set(theirs) != set(robot.joint_names):
        raise ConfigError("--scenarios-from", f"{folder} was identified for the joints {', '.join(theirs)}, not "
                          f"{robot.name}'s {', '.join(robot.joint_names)}: identify this robot")  # fmt: skip
    params = data.get("parameters") or {}
    out: dict[str, Any] = {}
    for kind, key in (("armature", "armature_scale"), ("damping", "damping_scale"), ("friction", "friction_scale")):
        table = params.get(kind)
        if not table:
            continue
        rel = [
            min(SPREAD * float(e["std"]) / abs(float(e["value"])), 1.0)
            if float(e["value"]) and e.get("std") is not None
            else 1.0
            for e in table.values()
        ]
        spread = max(rel)
        out[key] = (max(0.0, 1.0 - spread), 1.0 + spread)
    payload = params.get("payload")
    if payload:
        mass = float(payload["mass"]["value"])
        std = float(payload["mass"]["std"]) if payload["mass"].get("std") is not None else abs(mass)
        carried = any(link.get("name") == PAYLOAD_LINK for link in ET.fromstring(robot.urdf_xml).findall("link"))
        centre = 0.0 if carried else mass
        out["payload"] = (max(centre - SPREAD * std, -mass if carried else 0.0), centre + SPREAD * std)
        out["payload_com"] = tuple(float(x) for x in payload["com"]["value"])
        out["payload_frame"] = str(payload["frame"])
    return out
