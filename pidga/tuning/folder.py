"""A run's folder: checked before any work is done, and locked while a run writes it."""

from __future__ import annotations

from pathlib import Path

from pidga.exceptions import ConfigError


def check_out_dir(path: str | Path, field: str = "--out") -> Path:
    """``path`` as an output folder that can be written, checked before any work is done."""
    p = Path(path)
    if str(path) == "":
        raise ConfigError(field, "must name a folder")
    resolved = p.expanduser().resolve()
    virtual = [v for v in VIRTUAL if resolved == Path(v) or Path(v) in resolved.parents]
    if virtual:
        raise ConfigError(field, f"{p} is in {virtual[0]}, a virtual file system: give a folder on disk")
    if p.exists() and not p.is_dir():
        raise ConfigError(field, f"{p} exists and is not a folder")
    parent = p
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ConfigError(field, f"{p}: {parent} is not a folder")
    import os

    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(field, f"{p}: {parent} is not writable")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(field, f"{p}: cannot create the folder ({exc.strerror or exc})") from None
    return p


#: Virtual file systems: nothing pidga writes belongs there.
VIRTUAL = ("/proc", "/sys", "/dev")
#: The file that marks a run's folder as being written (holds the writer's process id).
LOCK = ".pidga-run.lock"


def lock_folder(out: Path) -> Path | None:
    """Mark ``out`` as written by this process; refuse a folder another live pidga run is
    writing (two runs would interleave their files). A lock left by a process that is gone (a
    ``kill -9``) is taken over. Returns the lock file, or ``None`` when this process already
    holds it (a nested run into the same folder)."""
    import os

    path = out / LOCK
    for _ in range(3):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            try:
                pid = int(path.read_text().split()[0])
            except (OSError, ValueError, IndexError):
                pid = 0
            if pid == os.getpid():
                return None
            if pid > 0 and _alive(pid):
                raise ConfigError(
                    "--out",
                    f"{out} is being written by another pidga run (process {pid}): wait for it, or give another --out",
                ) from None
            path.unlink(missing_ok=True)  # stale: its writer is gone
            continue
        except OSError as exc:
            raise ConfigError("--out", f"{out}: cannot write ({exc.strerror or exc})") from None
        with os.fdopen(fd, "w") as f:
            f.write(f"{os.getpid()}\n")
        # Temporary files of an earlier run killed mid-write (atomic writes rename them into place).
        for stale in out.glob(".*.tmp"):
            stale.unlink(missing_ok=True)
        return path
    raise ConfigError("--out", f"{out}: cannot take its lock file {LOCK}")


def _alive(pid: int) -> bool:
    import os

    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
