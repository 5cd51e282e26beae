"""Compiled kernels cached per version of their sources.

numba keys a cached kernel by its own source file only. pidga's kernels inline functions of
other files (the native RK4 loop inlines the stage law, which inlines the PID law), so after a
change to one of those files a cache keyed that way would run the old machine code, silently
(seen: the held MuJoCo target of the RK4 stage law had no effect until the cache was cleared).
:func:`configure` points numba's cache at a folder named by a hash of every module of
:mod:`pidga.control` and :mod:`pidga.sim`: a change to any of them compiles afresh. It runs
when :mod:`pidga.control` is first imported, before any kernel is defined; ``NUMBA_CACHE_DIR``
set by the user is left alone.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

#: The subpackages whose modules define or inline compiled kernels.
COMPILED = ("control", "sim")


def cache_dir() -> Path:
    """pidga's cache (built libraries, compiled kernels): ``$PIDGA_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/pidga``, else ``~/.cache/pidga``."""
    if os.environ.get("PIDGA_CACHE_DIR"):
        return Path(os.environ["PIDGA_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "pidga"


def source_key(root: Path | None = None, packages: tuple[str, ...] = COMPILED, files: tuple[str, ...] = ()) -> str:
    """A hash of the sources of every module of ``packages`` (default: the compiled ones) and
    of ``files`` (paths inside the package) under the package folder ``root`` (default:
    pidga's own) (16 hex digits)."""
    root = root or Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    paths = [p for package in packages for p in sorted((root / package).glob("*.py"))]
    for path in paths + [root / f for f in files]:
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:16]


def configure() -> None:
    """Point numba's cache at the folder of this version of the sources (one pidga can write)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    import numba

    numba.config.CACHE_DIR = str(writable_cache(f"numba-{source_key()}"))  # type: ignore[attr-defined]


def writable_cache(name: str) -> Path:
    """``cache_dir() / name`` if pidga can write there, else a folder of this user's under the
    system's temporary folder (a service account, or a home that is not writable: numba's
    ``cache=True`` finds no cache otherwise and every kernel fails to compile)."""
    import tempfile

    uid = os.getuid() if hasattr(os, "getuid") else 0
    for folder in (cache_dir() / name, Path(tempfile.gettempdir()) / f"pidga-{uid}" / name):
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError:
            continue
        if os.access(folder, os.W_OK | os.X_OK):
            return folder
    return Path(tempfile.gettempdir()) / f"pidga-{uid}" / name
