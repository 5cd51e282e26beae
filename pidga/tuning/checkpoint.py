"""Checkpoints of a tuning run: plain JSON that lets a run continue exactly where it stopped.

A checkpoint holds the optimizer's whole state (population, costs, random generator state,
generation, history), a description of everything that determines the result (the tuning
configuration and the task, :func:`describe`), a hash of the URDF text, and, for runs started
from the command line, the options they were started with; no pickled code. It is rewritten
atomically after every generation.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from pidga.exceptions import ResumeError
from pidga.outputs.results import atomic_write_json, jsonable

FILENAME = "checkpoint.json"
FORMAT = "pidga-checkpoint"
VERSION = 2
#: Fields that say how a run is executed, not what it computes; they may change on resume.
HOW_NOT_WHAT = frozenset({"threads", "record", "integrals", "max_time"})
#: Command-line options that say where and how to show a run; they may change on resume.
RUN_ONLY = frozenset(
    {
        "out",
        "json",
        "quiet",
        "config",
        "resume",
        "workers",
        "scheduler",
        "view",
        "html",
        "debug",
        "time-scale",
        "overlay",
        "geometry",
        "port",
        "host",
        "threads",
        "export",
        "no-replay",
    }
)


def describe(value: Any) -> Any:
    """JSON-ready description of a configuration: dataclasses as ``{"type": ..., fields}``,
    arrays as lists; fields in :data:`HOW_NOT_WHAT` left out."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        out: dict[str, Any] = {"type": type(value).__name__}
        for f in dataclasses.fields(value):
            if f.name not in HOW_NOT_WHAT:
                out[f.name] = describe(getattr(value, f.name))
        return out
    if isinstance(value, dict):
        return {str(k): describe(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (list, tuple)):
        return [describe(v) for v in value]
    return jsonable(value)


def first_difference(stored: Any, current: Any, path: str = "") -> tuple[str, Any, Any] | None:
    """Where two descriptions differ (numbers compared to 1e-12 relative), or ``None``."""
    if isinstance(stored, dict) and isinstance(current, dict):
        for key in sorted(set(stored) | set(current)):
            found = first_difference(stored.get(key), current.get(key), f"{path}.{key}" if path else key)
            if found:
                return found
        return None
    if isinstance(stored, list) and isinstance(current, list) and len(stored) == len(current):
        for i, (a, b) in enumerate(zip(stored, current, strict=True)):
            found = first_difference(a, b, f"{path}[{i}]")
            if found:
                return found
        return None
    numbers = (int, float)
    if isinstance(stored, numbers) and isinstance(current, numbers) and not isinstance(stored, bool):
        if math.isclose(float(stored), float(current), rel_tol=1e-12, abs_tol=1e-300):
            return None
    elif stored == current:
        return None
    return path or "(root)", stored, current


def save_checkpoint(directory: str | Path, data: dict[str, Any]) -> Path:
    """Write ``DIR/checkpoint.json`` atomically (``data``: identity, options, optimizer state)."""
    return atomic_write_json(Path(directory) / FILENAME, {"format": FORMAT, "version": VERSION, **data})


def load_checkpoint(directory: str | Path) -> dict[str, Any]:
    """Read and check ``DIR/checkpoint.json``; :class:`ResumeError` names what is wrong."""
    path = Path(directory) / FILENAME
    if not path.is_file():
        raise ResumeError(f"{path}: no checkpoint to resume (run 'pidga tune --out {directory}' first)")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError, ValueError) as exc:
        # ValueError: an integer of more digits than Python converts (4300)
        raise ResumeError(f"{path}: corrupt checkpoint ({type(exc).__name__}: {str(exc)[:120]})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ResumeError(f"{path}: not a pidga checkpoint")
    if data.get("version") != VERSION:
        raise ResumeError(f"{path}: checkpoint version {data.get('version')!r} is not supported (expected {VERSION!r})")
    for key in ("identity", "urdf_sha256", "optimizer"):
        if key not in data:
            raise ResumeError(f"{path}: checkpoint lacks '{key}'")
    if not isinstance(data.get("options"), (dict, type(None))):
        raise ResumeError(f"{path}: checkpoint 'options' must be an object")
    opt = data["optimizer"]
    if not isinstance(opt, dict) or not isinstance(opt.get("name"), str) or "state" not in opt:
        raise ResumeError(f"{path}: checkpoint 'optimizer' must hold a name and a state")
    return data


def check_identity(stored: Any, current: Any, path: str | Path) -> None:
    """Refuse to resume when anything that changes the result differs from the checkpoint's."""
    found = first_difference(stored, current)
    if found is not None:
        where, was, now = found
        raise ResumeError(
            f"{Path(path) / FILENAME}: '{where}' was {was!r} when the run started, now {now!r}; "
            "resuming would not reproduce the run (start a new one instead)"
        )


def check_urdf(stored_hash: str, current_hash: str, robot: str, path: str | Path) -> None:
    """Refuse to resume against a URDF whose text changed since the checkpoint."""
    if stored_hash != current_hash:
        raise ResumeError(
            f"{Path(path) / FILENAME}: the URDF of '{robot}' changed since the checkpoint (hash differs); "
            "resuming would mix two robots"
        )
