"""Checkpoints of a tuning run: plain JSON that lets ``pidga tune --resume`` continue exactly.

A checkpoint holds the GA's whole state (population, costs, random generator state,
generation, history), the options the run was started with, and a hash of the URDF text; no
pickled code. It is rewritten atomically after every generation.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .exceptions import ResumeError
from .results import atomic_write_json

FILENAME = "checkpoint.json"
FORMAT = "pidga-checkpoint"
VERSION = 1
#: Options that say where and how to show a run, not what it computes; they may change on resume.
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
        "geometry",
        "port",
    }
)


def save_checkpoint(directory: str | Path, options: dict[str, Any], urdf_sha256: str, ga_state: dict[str, Any]) -> Path:
    """Write ``DIR/checkpoint.json`` atomically."""
    data = {"format": FORMAT, "version": VERSION, "options": options, "urdf_sha256": urdf_sha256, "ga": ga_state}
    return atomic_write_json(Path(directory) / FILENAME, data)


def load_checkpoint(directory: str | Path) -> dict[str, Any]:
    """Read and check ``DIR/checkpoint.json``; :class:`ResumeError` names what is wrong."""
    path = Path(directory) / FILENAME
    if not path.is_file():
        raise ResumeError(f"{path}: no checkpoint to resume (run 'pidga tune --out {directory}' first)")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ResumeError(f"{path}: corrupt checkpoint ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ResumeError(f"{path}: not a pidga checkpoint")
    if data.get("version") != VERSION:
        raise ResumeError(f"{path}: checkpoint version {data.get('version')} is not supported (expected {VERSION})")
    for key in ("options", "urdf_sha256", "ga"):
        if key not in data:
            raise ResumeError(f"{path}: checkpoint lacks '{key}'")
    return data


def compare_options(stored: dict[str, Any], current: dict[str, Any], path: str | Path) -> None:
    """Refuse to resume when an option that changes the result differs from the checkpoint's."""
    for key in sorted(set(stored) | set(current)):
        if key in RUN_ONLY:
            continue
        if str(stored.get(key)) != str(current.get(key)):
            raise ResumeError(
                f"{Path(path) / FILENAME}: option '{key}' was {stored.get(key)!r} when the run started, "
                f"now {current.get(key)!r}; resuming would not reproduce the run (start a new one instead)"
            )


def check_urdf(stored_hash: str, current_hash: str, robot: str, path: str | Path) -> None:
    """Refuse to resume against a URDF whose text changed since the checkpoint."""
    if stored_hash != current_hash:
        raise ResumeError(
            f"{Path(path) / FILENAME}: the URDF of '{robot}' changed since the checkpoint (hash differs); "
            "resuming would mix two robots"
        )
