"""Reference motions q_ref(t): held setpoints, point-to-point moves, sinusoids, sampled arrays.

Every reference samples positions and velocities on a time grid in one call:
``sample(t) -> (q_ref (T, n), v_ref (T, n))``. The same reference drives every individual.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from pidga.exceptions import ConfigError


def _vector(name: str, value: Sequence[float] | np.ndarray | float, n: int | None = None) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=float)).copy()
    if arr.ndim != 1:
        raise ConfigError(name, f"must be a list of numbers, one per joint; got shape {arr.shape}")
    if n is not None and arr.size != n:
        if arr.size == 1:
            arr = np.full(n, arr[0])
        else:
            raise ConfigError(name, f"needs {n} values (one per joint), got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(name, "values must be finite numbers")
    arr.setflags(write=False)
    return arr


@runtime_checkable
class Reference(Protocol):
    """What the simulator needs of a reference motion."""

    @property
    def n(self) -> int:
        """Number of joints."""
        ...

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities at times ``t`` (T,) [s], each ``(T, n)``."""
        ...


@dataclass(frozen=True)
class Setpoint:
    """A constant target held from t = 0 (the paper's task).

    Attributes:
        target: Joint positions ``(n,)`` [rad or m].
    """

    target: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "target", _vector("target", self.target))

    @property
    def n(self) -> int:
        return int(self.target.size)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q = np.repeat(self.target[None, :], np.size(t), axis=0)
        return q, np.zeros_like(q)


@dataclass(frozen=True)
class QuinticMove:
    """A smooth point-to-point move: quintic with zero start/end velocity and acceleration.

    Attributes:
        start: Start positions ``(n,)`` [rad or m].
        target: End positions ``(n,)`` [rad or m].
        move_time: Duration of the move [s]; the target is held afterwards.
        start_time: When the move begins [s]; ``start`` is held before.
    """

    start: np.ndarray
    target: np.ndarray
    move_time: float
    start_time: float = 0.0

    def __post_init__(self) -> None:
        start = _vector("start", self.start)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "target", _vector("target", self.target, start.size))
        if not (np.isfinite(self.move_time) and self.move_time > 0):
            raise ConfigError("move_time", f"must be > 0 [s], got {self.move_time}")
        if not (np.isfinite(self.start_time) and self.start_time >= 0):
            raise ConfigError("start_time", f"must be >= 0 [s], got {self.start_time}")

    @property
    def n(self) -> int:
        return int(self.start.size)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = np.clip((np.asarray(t, dtype=float) - self.start_time) / self.move_time, 0.0, 1.0)[:, None]
        shape = s**3 * (10.0 - 15.0 * s + 6.0 * s**2)
        dshape = 30.0 * s**2 * (1.0 - s) ** 2 / self.move_time
        delta = self.target - self.start
        return self.start + shape * delta, dshape * delta


@dataclass(frozen=True)
class Sinusoid:
    """q_ref(t) = center + amplitude * sin(2 pi frequency t + phase), per joint.

    Attributes:
        center: Mean positions ``(n,)`` [rad or m].
        amplitude: Amplitudes ``(n,)`` [rad or m].
        frequency: Frequencies ``(n,)`` [Hz].
        phase: Phases ``(n,)`` [rad].
    """

    center: np.ndarray
    amplitude: np.ndarray
    frequency: np.ndarray
    phase: np.ndarray | float = 0.0

    def __post_init__(self) -> None:
        center = _vector("center", self.center)
        n = center.size
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "amplitude", _vector("amplitude", self.amplitude, n))
        freq = _vector("frequency", self.frequency, n)
        if np.any(freq < 0):
            raise ConfigError("frequency", "must be >= 0 [Hz]")
        object.__setattr__(self, "frequency", freq)
        object.__setattr__(self, "phase", _vector("phase", self.phase, n))

    @property
    def n(self) -> int:
        return int(self.center.size)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w = 2.0 * np.pi * self.frequency
        arg = np.asarray(t, dtype=float)[:, None] * w + self.phase
        return self.center + self.amplitude * np.sin(arg), self.amplitude * w * np.cos(arg)


@dataclass(frozen=True)
class Sampled:
    """A user-supplied reference, linearly interpolated between samples.

    Attributes:
        times: Strictly increasing sample times ``(K,)`` [s].
        positions: Positions ``(K, n)`` [rad or m]; held constant outside ``times``.
        velocities: Optional velocities ``(K, n)``; by default the slope of the interpolant.
    """

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray | None = None

    def __post_init__(self) -> None:
        times = np.asarray(self.times, dtype=float)
        pos = np.asarray(self.positions, dtype=float)
        if times.ndim != 1 or times.size < 2:
            raise ConfigError("times", "need at least two sample times")
        if np.any(np.diff(times) <= 0) or not np.all(np.isfinite(times)):
            raise ConfigError("times", "must be finite and strictly increasing")
        if pos.ndim == 1:
            pos = pos[:, None]
        if pos.shape[0] != times.size:
            raise ConfigError("positions", f"need one row per time ({times.size}), got {pos.shape[0]}")
        if not np.all(np.isfinite(pos)):
            raise ConfigError("positions", "must be finite numbers")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "positions", pos)
        if self.velocities is not None:
            vel = np.asarray(self.velocities, dtype=float).reshape(pos.shape)
            if not np.all(np.isfinite(vel)):
                raise ConfigError("velocities", "must be finite numbers")
            object.__setattr__(self, "velocities", vel)

    @property
    def n(self) -> int:
        return int(self.positions.shape[1])

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        q = np.stack([np.interp(t, self.times, self.positions[:, j]) for j in range(self.n)], axis=1)
        if self.velocities is not None:
            v = np.stack([np.interp(t, self.times, self.velocities[:, j]) for j in range(self.n)], axis=1)
        else:
            slope = np.diff(self.positions, axis=0) / np.diff(self.times)[:, None]
            idx = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, self.times.size - 2)
            inside = (t >= self.times[0]) & (t < self.times[-1])
            v = np.where(inside[:, None], slope[idx], 0.0)
        return q, v
