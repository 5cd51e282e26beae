"""A log of the arm moving: joint positions and efforts over time, from CSV or a rosbag2.

Two sources, one result (:class:`JointLog`):

- **CSV** with a header ``t,<joint>.position,...,<joint>.effort,...`` and, optionally,
  ``<joint>.velocity`` columns: the columns of a ``sensor_msgs/JointState`` export (``t`` in
  seconds; joints in any order; extra joints ignored);
- **rosbag2** folders (sqlite3 ``.db3`` or MCAP storage) holding ``sensor_msgs/JointState``
  messages, read with the pure-Python ``rosbags`` package (no ROS installation); the message
  header stamp is the time, the first JointState topic is read unless one is named.

Every controlled joint of the robot must have a position and an effort. Samples are put on a
uniform grid at the median sample period (linear interpolation where the stamps jitter; a log
with a gap longer than :data:`MAX_GAP` periods is refused): the filter and the derivatives
need one.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pidga.exceptions import ConfigError

#: A gap longer than this many median periods is refused (the log is not one run).
MAX_GAP = 5.0


@dataclass(frozen=True)
class JointLog:
    """Joint samples on a uniform time grid.

    Attributes:
        t: Times ``(N,)`` [s] from 0, uniform.
        q: Positions ``(N, n)`` [rad or m].
        tau: Efforts ``(N, n)`` [N*m or N].
        v: Measured velocities ``(N, n)``, or ``None`` when the log has none.
        joint_names: The columns' joints (the robot's controlled joints, in its order).
        source: Where the log came from (for messages and the report).
        notes: What was done to the samples as read (e.g. uneven stamps resampled).
    """

    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    v: np.ndarray | None
    joint_names: tuple[str, ...]
    source: str
    notes: tuple[str, ...] = ()

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])


def read_log(path: str | Path, joints: tuple[str, ...], topic: str | None = None) -> JointLog:
    """Read a CSV file or a rosbag2 folder (see the module docstring) for ``joints``."""
    p = Path(path)
    if not p.exists():
        raise ConfigError("--log", f"{p}: no such file or folder")
    if p.is_dir() or p.suffix in (".db3", ".mcap"):
        t, columns, source = _read_bag(p, topic)
    else:
        t, columns, source = _read_csv(p)
    return _assemble(t, columns, joints, source)


#: The largest position [rad or m] and effort [N*m or N] a log may hold: beyond, a column is in
#: other units or broken.
MAX_POSITION = 1e4
MAX_EFFORT = 1e7
#: The largest CSV log read [bytes] (about 17 million rows of a 7-joint log): larger ones are
#: refused rather than read until memory runs out.
MAX_LOG_BYTES = 2**30


def _read_csv(path: Path) -> tuple[np.ndarray, dict[str, np.ndarray], str]:
    if not path.is_file():
        raise ConfigError("--log", f"{path} is not a regular file (a CSV log or a rosbag2 folder)")
    size = path.stat().st_size
    if size > MAX_LOG_BYTES:
        raise ConfigError("--log", f"{path} has {size / 2**20:.0f} MiB, more than the {MAX_LOG_BYTES / 2**20:.0f} MiB "
                          "pidga reads: cut the log to the motion to identify")  # fmt: skip
    try:
        with path.open(newline="", encoding="utf-8-sig") as f:  # -sig: a BOM is no part of the first name
            header_line = ""
            while not header_line.strip():
                header_line = f.readline()
                if not header_line:
                    break
            header = [h.strip() for h in next(csv.reader([header_line]), [])]
            data = np.loadtxt((line for line in f if line.strip()), delimiter=",", ndmin=2, dtype=float)
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError("--log", f"{path}: cannot read ({exc})") from None
    except ValueError as exc:  # numpy names the row: a value that is not a number, a row of another length
        detail = " ".join(str(exc).split()).split("; use `usecols`")[0].rstrip(".")
        # numpy counts rows from 1 where the columns change and from 0 where a value is bad
        shift = 1 if detail.startswith("could not convert") else 0
        detail = re.sub(r"at row (\d+)", lambda m: f"at data row {int(m.group(1)) + shift}", detail)
        raise ConfigError(
            "--log", f"{path}: {detail} (data rows counted after the header, blank lines skipped)"
        ) from None
    if not header or header[0] != "t":
        raise ConfigError("--log", f"{path}: the first column must be 't' [s], got '{header[0] if header else ''}'")
    if data.shape[0] < 2:
        raise ConfigError("--log", f"{path}: needs a header and at least 2 rows")
    if data.shape[1] != len(header):
        raise ConfigError("--log", f"{path}: rows have {data.shape[1]} values, the header {len(header)}")
    return data[:, 0], {h: data[:, i] for i, h in enumerate(header) if i}, str(path)


def _read_bag(path: Path, topic: str | None) -> tuple[np.ndarray, dict[str, np.ndarray], str]:
    try:
        from rosbags.highlevel import AnyReader
    except ImportError:
        raise ConfigError(
            "--log", f"{path}: reading a rosbag2 needs the rosbags package: pip install 'pidga[identify]'"
        ) from None
    folder = path if path.is_dir() else path.parent
    times: list[int] = []
    # The messages grouped by layout (joint names and the lengths of their position, velocity
    # and effort arrays: a driver may leave velocity or effort empty), each group stacked into
    # columns at once: element by element, reading costs a second per 10 000 messages.
    groups: dict[tuple[Any, ...], tuple[list[int], list[Any], list[Any], list[Any]]] = {}
    try:
        with AnyReader([folder]) as reader:
            wanted = [c for c in reader.connections if c.msgtype == "sensor_msgs/msg/JointState"]
            if topic is not None:
                wanted = [c for c in wanted if c.topic == topic]
            if not wanted:
                what = f"topic '{topic}' of type" if topic else "topic of type"
                raise ConfigError("--log", f"{path}: no {what} sensor_msgs/msg/JointState")
            first = [c for c in wanted if c.topic == wanted[0].topic]
            for connection, _, raw in reader.messages(connections=first):
                msg: Any = reader.deserialize(raw, connection.msgtype)
                # Integer nanoseconds: seconds + 1e-9 * nanoseconds in one float64 loses the
                # period on Unix-time stamps (1.7e9 s: 0.00099993 s for 1 ms).
                stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
                fields = (msg.position, msg.velocity, msg.effort)
                index, *stores = groups.setdefault((tuple(msg.name), *map(len, fields)), ([], [], [], []))
                index.append(len(times))
                for store, values in zip(stores, fields, strict=True):
                    store.append(values)
                times.append(stamp)
    except ConfigError:
        raise
    except Exception as exc:  # rosbags raises its own errors for a broken or foreign bag
        said = (str(exc).strip().splitlines() or [""])[0]
        raise ConfigError("--log", f"{path}: cannot read this rosbag2 ({type(exc).__name__}: {said})") from None
    samples: dict[str, np.ndarray] = {}
    for (names, *lengths), (index, *stores) in groups.items():
        for field, length, store in zip(("position", "velocity", "effort"), lengths, stores, strict=True):
            if not length:
                continue
            block = np.asarray(store, dtype=float).reshape(len(index), length)
            for i, name in enumerate(names[:length]):  # values past the names name no joint
                samples.setdefault(f"{name}.{field}", np.full(len(times), math.nan))[index] = block[:, i]
    start = min(times) if times else 0
    seconds = np.array([(t - start) * 1e-9 for t in times])  # exact differences, then seconds
    return seconds, samples, f"{path} ({first[0].topic})"


def _assemble(t: np.ndarray, columns: dict[str, np.ndarray], joints: tuple[str, ...], source: str) -> JointLog:
    need = [f"{j}.{kind}" for j in joints for kind in ("position", "effort")]
    missing = [c for c in need if c not in columns]
    if missing:
        have = sorted({c.rsplit(".", 1)[0] for c in columns})
        raise ConfigError("--log", f"{source}: no column '{missing[0]}' (joints in the log: {', '.join(have)})")
    order = np.argsort(t, kind="stable")
    t = np.asarray(t, dtype=float)[order]
    keep = np.concatenate([[True], np.diff(t) > 0])
    t = t[keep]
    if t.size < 10:
        raise ConfigError("--log", f"{source}: only {t.size} distinct samples")

    def stack(kind: str) -> np.ndarray:
        return np.stack([np.asarray(columns[f"{j}.{kind}"], float)[order][keep] for j in joints], axis=1)

    q, tau = stack("position"), stack("effort")
    has_v = all(f"{j}.velocity" in columns for j in joints)
    v = stack("velocity") if has_v else None
    bad = ~np.isfinite(q).all(axis=1) | ~np.isfinite(tau).all(axis=1)
    if bad.any():
        raise ConfigError("--log", f"{source}: {int(bad.sum())} samples lack a finite position or effort")
    for what, values, limit, unit in (
        ("position", q, MAX_POSITION, "rad or m"),
        ("effort", tau, MAX_EFFORT, "N*m or N"),
    ):
        worst = float(np.abs(values).max())
        if worst > limit:
            joint = joints[int(np.argmax(np.abs(values).max(axis=0)))]
            raise ConfigError("--log", f"{source}: joint {joint}'s {what} reaches {worst:.3g} [{unit}], beyond "
                              f"any arm's ({limit:g}): is the column in other units?")  # fmt: skip
    if v is not None and not np.isfinite(v).all():
        v = None
    periods = np.diff(t)
    dt = float(np.median(periods))
    if periods.max() > MAX_GAP * dt:
        at = float(t[int(np.argmax(periods))] - t[0])
        raise ConfigError(
            "--log", f"{source}: a gap of {periods.max():.3g} s at t = {at:.3g} s (median period {dt:.3g} s)"
        )
    grid = np.arange(0.0, t[-1] - t[0] + 0.5 * dt, dt)
    grid = grid[grid <= t[-1] - t[0] + 1e-12]
    if np.ptp(periods) > 1e-6 * dt:  # jittered stamps: onto the uniform grid

        def on_grid(x: np.ndarray) -> np.ndarray:
            return np.stack([np.interp(grid, t - t[0], x[:, j]) for j in range(x.shape[1])], axis=1)

        q, tau = on_grid(q), on_grid(tau)
        v = None if v is None else on_grid(v)
        span = f"{periods.min():.4g} to {periods.max():.4g} s"
        notes: tuple[str, ...] = (
            f"{source}: uneven stamps (periods {span}): resampled onto a uniform {dt:.4g} s grid (the median "
            f"period) by linear interpolation, {grid.size} samples",
        )
    else:
        grid, notes = t - t[0], ()
    return JointLog(grid, q, tau, v, tuple(joints), source, notes)


def write_csv(log: JointLog, path: str | Path) -> Path:
    """``log`` as the CSV :func:`read_log` reads (``t``, then each joint's position, velocity
    when known, and effort)."""
    from pidga.outputs.results import atomic_write_text

    names = log.joint_names
    header = ["t", *(f"{j}.position" for j in names)]
    blocks = [log.t[:, None], log.q]
    if log.v is not None:
        header += [f"{j}.velocity" for j in names]
        blocks.append(log.v)
    header += [f"{j}.effort" for j in names]
    blocks.append(log.tau)
    data = np.hstack(blocks)
    lines = [",".join(header), *(",".join(repr(float(x)) for x in row) for row in data)]
    return atomic_write_text(path, "\n".join(lines) + "\n")


def write_rosbag(
    log: JointLog, path: str | Path, topic: str = "/joint_states", storage: str = "sqlite3", start_ns: int = 0
) -> Path:
    """``log`` as a rosbag2 folder of ``sensor_msgs/JointState`` (``storage``: sqlite3 or mcap),
    written with ``rosbags`` (as a robot's ``ros2 bag record`` would hold it); its stamps start
    at ``start_ns`` [ns] (a robot's are Unix time)."""
    try:
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise ConfigError(
            "rosbag", "writing a rosbag2 needs the rosbags package: pip install 'pidga[identify]'"
        ) from None
    store = get_typestore(Stores.ROS2_HUMBLE)
    types = store.types
    kind = "sensor_msgs/msg/JointState"
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    empty = np.zeros(0)
    with Writer(Path(path), version=8, storage_plugin=plugin) as writer:
        connection = writer.add_connection(topic, kind, typestore=store)
        for k, t in enumerate(log.t):
            ns = int(start_ns) + int(round(float(t) * 1e9))
            stamp = types["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
            msg = types[kind](
                header=types["std_msgs/msg/Header"](stamp=stamp, frame_id=""),
                name=list(log.joint_names),
                position=np.asarray(log.q[k], dtype=np.float64),
                velocity=empty if log.v is None else np.asarray(log.v[k], dtype=np.float64),
                effort=np.asarray(log.tau[k], dtype=np.float64),
            )
            writer.write(connection, ns, store.serialize_cdr(msg, kind))
    return Path(path)
