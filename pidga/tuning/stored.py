"""Results kept on disk between runs, for computations that are deterministic and slow.

A value is stored as JSON under ``writable_cache(folder)`` (see
:func:`pidga.control.jit_cache.writable_cache`: ``~/.cache/pidga`` or a folder of this user's
under the system's temporary folder) in a file named by its key, which the caller makes from
everything the value depends on, its own sources included. Writes are atomic (a whole file
or none); a file that cannot be read or parsed, or that another version of pidga wrote, is a
miss, never an error: the caller computes the value again and stores it over the bad file.
``PIDGA_CACHE=0`` turns the store off (every lookup a miss, nothing written).
"""

from __future__ import annotations

import json
import logging
import os
import tempfile
from pathlib import Path
from typing import Any

from pidga.control.jit_cache import writable_cache

_log = logging.getLogger(__name__)
#: Files larger than this are never read (a value is a few kilobytes).
MAX_BYTES = 1 << 20


def enabled() -> bool:
    """Whether the store is on (``PIDGA_CACHE`` unset, or anything but 0/false/no/off)."""
    return os.environ.get("PIDGA_CACHE", "1").strip().lower() not in ("0", "false", "no", "off")


def _path(folder: str, key: str) -> Path:
    return writable_cache(folder) / f"{key}.json"


def read(folder: str, key: str) -> dict[str, Any] | None:
    """The value stored under ``key``, or ``None`` (none, unreadable, or the store is off)."""
    if not enabled():
        return None
    path = _path(folder, key)
    try:
        if path.stat().st_size > MAX_BYTES:
            return None
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    if not isinstance(data, dict) or data.get("key") != key:
        return None
    return data


def write(folder: str, key: str, data: dict[str, Any]) -> None:
    """Store ``data`` (JSON-able) under ``key``, atomically; a cache that cannot be written is
    left alone (logged at debug level)."""
    if not enabled():
        return
    path = _path(folder, key)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".json")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as handle:
                json.dump({**data, "key": key}, handle)
            os.replace(tmp, path)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    except (OSError, TypeError, ValueError) as exc:
        _log.debug("not stored %s: %s", path, exc)
