"""Writing results: JSON-ready dictionaries, package versions, and atomic file writes.

Every file pidga writes goes to a temporary file in the same folder first and is renamed into
place, so a kill never leaves a half-written ``results.json`` or checkpoint.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from pidga.sim.config import SimConfig
    from pidga.sim.task import Task

PACKAGES = ("pidga", "pin", "numpy", "yourdfpy", "example-robot-data", "meshcat", "matplotlib")


def package_versions() -> dict[str, str | None]:
    """Installed versions of pidga and the packages its results depend on."""
    out: dict[str, str | None] = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def urdf_hash(xml: str) -> str:
    """SHA-256 of URDF text, to recognise the robot a result or checkpoint belongs to."""
    return hashlib.sha256(xml.encode("utf-8")).hexdigest()


def jsonable(value: Any) -> Any:
    """Numpy arrays and scalars to lists and floats; non-finite floats to ``None``."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        f = float(value)
        return f if math.isfinite(f) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def atomic_write(path: str | os.PathLike[str], write: Callable[[IO[bytes]], object]) -> Path:
    """Write a file through ``write(handle)`` into a temporary file, then rename it into place."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600 files; results are ordinary files
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Atomically write UTF-8 text."""
    return atomic_write(path, lambda h: h.write(text.encode("utf-8")))


def atomic_write_json(path: str | os.PathLike[str], data: Any) -> Path:
    """Atomically write JSON (numpy values converted, non-finite numbers as null)."""
    return atomic_write_text(path, json.dumps(jsonable(data), indent=2) + "\n")


def task_dict(task: Task, sim: SimConfig) -> dict[str, Any]:
    """The task and numerics of a run as JSON-ready data."""
    reference = task.reference
    return jsonable(
        {
            "q0": task.q0,
            "target": getattr(reference, "target", None),
            "reference": type(reference).__name__,
            "move_time": getattr(reference, "move_time", None),
            "description": task.describe(),
            "duration": task.duration,
            "dt": sim.dt,
            "integrator": sim.integrator,
        }
    )


def read_results(path: str | os.PathLike[str], field: str = "--results") -> tuple[Path, dict[str, Any]]:
    """``(file, data)`` of a run's ``results.json`` (or its folder); a :class:`ConfigError`
    naming ``field`` when it is missing, not JSON, or not a pidga result (no ``best``)."""
    from pidga.exceptions import ConfigError

    p = Path(path)
    if p.is_dir():
        p = p / "results.json"
    if not p.is_file():
        raise ConfigError(field, f"{p}: no such file (give a results.json or the folder of a run)")
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(field, f"{p} is not valid JSON ({exc})") from None
    except (RecursionError, ValueError) as exc:  # nested too deeply; an integer of > 4300 digits
        raise ConfigError(field, f"{p} is not a pidga result ({type(exc).__name__}: {str(exc)[:100]})") from None
    if not isinstance(data, dict) or "best" not in data:
        raise ConfigError(field, f"{p} is not a pidga tuning result (no 'best')")
    problem = _shape(data)
    if problem:
        raise ConfigError(field, f"{p}: {problem}")
    return p, data


def _shape(data: dict[str, Any]) -> str:
    """What is malformed in a result's fields that pidga reads (empty: nothing)."""

    def numbers(x: Any, none: bool = False) -> bool:
        return isinstance(x, list) and all(
            (v is None and none) or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in x
        )

    for key in ("best", "controller", "limits", "task", "config"):
        if key in data and not isinstance(data[key], dict):
            return f"'{key}' must be a table, got {type(data[key]).__name__}"
    if "joint_names" in data and not (
        isinstance(data["joint_names"], list) and all(isinstance(j, str) for j in data["joint_names"])
    ):
        return "'joint_names' must be a list of joint names"
    if "baselines" in data and not (
        isinstance(data["baselines"], list) and all(isinstance(b, dict) for b in data["baselines"])
    ):
        return "'baselines' must be a list of tables"
    limits = data.get("limits") or {}
    for key in ("effort", "velocity", "armature"):
        if key in limits and limits[key] is not None and not numbers(limits[key], none=True):
            return f"'limits.{key}' must be a list of numbers"
    if "joint_types" in limits and not (
        isinstance(limits["joint_types"], list) and all(isinstance(k, str) for k in limits["joint_types"])
    ):
        return "'limits.joint_types' must be a list of joint types"
    task = data.get("task") or {}
    if (
        "dt" in task
        and task["dt"] is not None
        and not (isinstance(task["dt"], (int, float)) and not isinstance(task["dt"], bool) and task["dt"] > 0)
    ):
        return f"'task.dt' must be a step > 0 [s], got {task['dt']!r}"
    controller = data.get("controller") or {}
    period = controller.get("control_period")
    if period is not None and not (isinstance(period, (int, float)) and not isinstance(period, bool) and period > 0):
        return f"'controller.control_period' must be a period > 0 [s], got {period!r}"
    return ""
