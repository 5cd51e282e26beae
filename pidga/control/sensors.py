"""What the controller measures: noisy, quantized, delayed joint positions and estimated velocity.

A real joint controller sees encoder counts, estimates velocity by differencing them, and acts
one or more periods after it measured. :class:`SensorConfig` describes that loop; every option
is off by default, which is the ideal loop of the paper (exact position and velocity, no delay).

The measured values feed only the controller: the costs (ISE, ...) and the recorded error are
always those of the true joint positions. Noise is drawn once per run from ``noise_seed``, so
every individual of a generation sees the same sequence (common random numbers: selection
compares gains, not luck) and a run is reproducible and resumable.
"""

from __future__ import annotations

import math
from collections import namedtuple
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from pidga.exceptions import ConfigError

VELOCITY_SOURCES = ("measured", "difference")

PerJoint = float | Sequence[float]


def per_joint(name: str, value: PerJoint, n: int, minimum: float = 0.0) -> np.ndarray:
    """``value`` (one number, or one per joint) as ``(n,)`` finite numbers >= ``minimum``."""
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    except (ValueError, TypeError):
        raise ConfigError(name, f"needs one number or {n} (one per joint), got {value!r}") from None
    if not np.all(np.isfinite(arr)) or np.any(arr < minimum):
        raise ConfigError(name, f"must be finite numbers >= {minimum:g}, got {value!r}")
    return arr


def _check_per_joint(name: str, value: Any) -> None:
    values = np.atleast_1d(np.asarray(value, dtype=float)) if _is_numeric(value) else None
    if values is None or values.ndim != 1 or not np.all(np.isfinite(values)) or np.any(values < 0):
        raise ConfigError(name, f"must be a number >= 0 or one per joint, got {value!r}")


def _is_numeric(value: Any) -> bool:
    try:
        np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return not isinstance(value, (str, bool))


#: The finest encoder pidga models (2^40 counts per turn: far beyond any real one; 0 is exact).
MAX_COUNTS = float(2**40)


@dataclass(frozen=True)
class SensorConfig:
    """How the controller measures the joints. Defaults: the ideal loop.

    Attributes:
        position_noise: Standard deviation of Gaussian noise on the measured position, one
            number or one per joint [rad or m].
        velocity_noise: Standard deviation of Gaussian noise on the measured velocity (with
            ``velocity="measured"``) [rad/s or m/s].
        noise_seed: Seed of the noise sequence (the same for every individual of a run).
        encoder_counts: Encoder counts per revolution (revolute) or per metre (prismatic), one
            number or one per joint; 0 disables quantization. The measured position is a
            whole number of counts.
        velocity: ``"measured"`` (the exact velocity, plus noise) or ``"difference"`` (backward
            difference of the measured position over one control period).
        delay: Control periods between a measurement and the torque computed from it reaching
            the actuator (0: none).
    """

    position_noise: PerJoint = 0.0
    velocity_noise: PerJoint = 0.0
    noise_seed: int = 0
    encoder_counts: PerJoint = 0.0
    velocity: str = "measured"
    delay: int = 0

    def __post_init__(self) -> None:
        for name in ("position_noise", "velocity_noise", "encoder_counts"):
            _check_per_joint(name, getattr(self, name))
        counts = np.atleast_1d(np.asarray(self.encoder_counts, dtype=float))
        if np.any(counts != np.round(counts)) or np.any(counts > MAX_COUNTS):
            raise ConfigError(
                "encoder_counts",
                f"must be whole counts per revolution (or metre) up to {MAX_COUNTS:.0f} (2^40), or 0 for exact; "
                f"got {self.encoder_counts!r}",
            )
        if self.velocity not in VELOCITY_SOURCES:
            raise ConfigError("velocity", f"must be one of {', '.join(VELOCITY_SOURCES)}, got '{self.velocity}'")
        if isinstance(self.delay, bool) or not isinstance(self.delay, (int, np.integer)) or self.delay < 0:
            raise ConfigError("delay", f"must be a whole number of control periods >= 0, got {self.delay!r}")
        if isinstance(self.noise_seed, bool) or not isinstance(self.noise_seed, (int, np.integer)):
            raise ConfigError("noise_seed", f"must be a whole number, got {self.noise_seed!r}")
        object.__setattr__(self, "delay", int(self.delay))
        object.__setattr__(self, "noise_seed", int(self.noise_seed))

    @property
    def ideal(self) -> bool:
        """Whether the controller sees the exact state without delay."""
        zero = all(not np.any(np.asarray(getattr(self, k), dtype=float)) for k in _NUMERIC)
        return zero and self.velocity == "measured" and self.delay == 0


_NUMERIC = ("position_noise", "velocity_noise", "encoder_counts")

#: Sensor options, as the compiled loop reads them.
SETTINGS = np.dtype(
    [("on", np.uint8), ("difference", np.uint8), ("delay", np.int64)],
)
#: Per-joint sensor parameters.
JOINT = np.dtype([("resolution", np.float64)])  # one encoder count [rad or m]; 0: exact
#: Per individual and joint: the last measured position (for the difference velocity).
STATE = np.dtype([("previous", np.float64), ("started", np.uint8)])

Options = namedtuple("Options", "on difference delay")


def settings(config: SensorConfig) -> np.ndarray:
    """The :data:`SETTINGS` record of ``config``."""
    rec = np.zeros(1, dtype=SETTINGS)
    rec["on"] = not config.ideal
    rec["difference"] = config.velocity == "difference"
    rec["delay"] = config.delay
    return rec


def joints(config: SensorConfig, joint_types: Sequence[str]) -> np.ndarray:
    """The :data:`JOINT` records: one count of each joint's encoder [rad or m]."""
    n = len(joint_types)
    counts = per_joint("encoder_counts", config.encoder_counts, n)
    per_unit = np.array([1.0 if t == "prismatic" else 2.0 * math.pi for t in joint_types])
    rec = np.zeros(n, dtype=JOINT)
    rec["resolution"] = np.where(counts > 0, per_unit / np.where(counts > 0, counts, 1.0), 0.0)
    return rec


def noise(config: SensorConfig, samples: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity noise ``(samples, n)`` of a run: the same for every individual."""
    sp = per_joint("position_noise", config.position_noise, n)
    sv = per_joint("velocity_noise", config.velocity_noise, n)
    if not (np.any(sp) or np.any(sv)):
        return np.zeros((samples, n)), np.zeros((samples, n))
    rng = np.random.default_rng(config.noise_seed)
    return rng.standard_normal((samples, n)) * sp, rng.standard_normal((samples, n)) * sv


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def options(cfg) -> Options:  # pragma: no cover - compiled
    """The :data:`SETTINGS` record as :data:`Options` locals."""
    return Options(cfg.on != 0, cfg.difference != 0, cfg.delay)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def measure(
    sn, q: float, v: float, position_noise: float, velocity_noise: float, resolution: float, opt, period: float
) -> tuple[float, float]:  # pragma: no cover - compiled
    """The position and velocity the controller sees at a control instant.

    ``sn`` is the joint's :data:`STATE` record (updated), ``q``/``v`` the true state.
    """
    qm = q + position_noise
    if resolution > 0.0:
        qm = math.floor(qm / resolution + 0.5) * resolution
    if opt.difference:
        vm = (qm - sn.previous) / period if sn.started else 0.0
    else:
        vm = v + velocity_noise
    sn.previous = qm
    sn.started = 1
    return qm, vm


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def delayed(history, b: int, j: int, instant: int, command: float) -> float:  # pragma: no cover - compiled
    """The command computed ``history.shape[2]`` control instants ago (0 before that); stores
    this instant's ``command`` in its place (a ring buffer per individual and joint)."""
    slot = instant % history.shape[2]
    out = history[b, j, slot]
    history[b, j, slot] = command
    return out
