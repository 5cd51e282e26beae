"""Signals that arrive while the ``pidga`` command starts.

Importing Pinocchio, numba and the compiled kernels takes about a second, during which a
Ctrl-C would either become a traceback or be swallowed by an import (the run then went on to
the end with exit 0; scipy's lazily imported modules swallow it even after pidga's own
imports). When pidga runs as the command, this module records SIGINT and SIGTERM from the very
first import on, until the command has loaded its robot; then a recorded signal stops it
cleanly (exit 130) and the usual handlers are back. Imported as a library, pidga leaves
signals alone.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from typing import Any

_PENDING: list[int] = []
_GUARDED: dict[int, Any] = {}


def _record(signum: int, _frame: Any) -> None:
    _PENDING.append(signum)


def _is_command() -> bool:
    argv0 = sys.argv[0] if sys.argv else ""
    orig = getattr(sys, "orig_argv", [])
    return os.path.basename(argv0) == "pidga" or "pidga.cli" in orig


def guard() -> None:
    """Record SIGINT/SIGTERM instead of acting on them, when pidga is the running command."""
    if threading.current_thread() is not threading.main_thread() or not _is_command():
        return
    for sig in (signal.SIGINT, signal.SIGTERM):
        current = signal.getsignal(sig)
        if current in (signal.SIG_DFL, signal.default_int_handler):
            _GUARDED[sig] = current
            signal.signal(sig, _record)


def pending() -> int | None:
    """The first signal recorded so far, if any."""
    return _PENDING[0] if _PENDING else None


def release() -> None:
    """Put the usual handlers back; a signal recorded meanwhile is raised now as
    ``KeyboardInterrupt``. The command calls this once its robot is loaded (the lazy imports
    that could swallow a Ctrl-C are done by then)."""
    for sig, handler in _GUARDED.items():
        signal.signal(sig, handler)
    _GUARDED.clear()
    if _PENDING:
        raise KeyboardInterrupt


def release_quietly() -> None:
    """Put the usual handlers back without raising."""
    for sig, handler in _GUARDED.items():
        signal.signal(sig, handler)
    _GUARDED.clear()
