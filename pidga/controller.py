"""Independent per-joint PID control: the gains, the options, and the control law itself.

The control law for joint ``i`` of individual ``b``, with error ``e = q_ref - q``:

    tau = Kp e + Ki integral(e) dt + Kd de/dt  (+ G(q) with gravity feed-forward)

saturated at the joint's effort limit. Gains carry a leading population axis ``(B, n)``; one
controller is a batch of one.

The law is written once, here, as small compiled functions (:func:`pid_law`,
:func:`control_sample`, the derivative filter, the tracking error) that every integrator of
:mod:`pidga.integrators` calls. Their state is a record per individual and joint
(:data:`STATE`) and their options one record (:data:`SETTINGS`), so the names a reader sees
here are the names the compiled loop uses.
"""

from __future__ import annotations

import math
from collections import namedtuple
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from .actuators import ActuatorConfig
from .checks import real
from .exceptions import ConfigError
from .sensors import SensorConfig

DERIVATIVE_SOURCES = ("error", "measurement")


def _numbers(value: object, name: str) -> np.ndarray:
    """``value`` as a float array, or a :class:`ConfigError` naming ``name`` (text, ``None``,
    complex numbers and ragged lists are refused)."""
    if value is None:
        raise ConfigError(name, "must be numbers, got None")
    raw = np.asarray(value)
    if raw.dtype.kind not in "biuf":
        raise ConfigError(name, f"must be real numbers, got {raw.dtype.name} values")
    return np.array(raw, dtype=float)


@dataclass(frozen=True)
class Gains:
    """PID gains for B individuals and n joints.

    Attributes:
        kp: Proportional gains ``(B, n)`` [N*m/rad or N/m].
        ki: Integral gains ``(B, n)`` [N*m/(rad*s) or N/(m*s)].
        kd: Derivative gains ``(B, n)`` [N*m*s/rad or N*s/m].
    """

    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray

    def __post_init__(self) -> None:
        arrays = []
        for name in ("kp", "ki", "kd"):
            value = _numbers(getattr(self, name), name)
            if value.ndim == 1:
                value = value[None, :]
            if value.ndim != 2:
                raise ConfigError(name, f"must have shape (population, joints), got {value.shape}")
            if not np.all(np.isfinite(value)):
                raise ConfigError(name, "gains must be finite numbers (found nan or inf)")
            value.setflags(write=False)
            arrays.append(value)
        if not (arrays[0].shape == arrays[1].shape == arrays[2].shape):
            raise ConfigError("gains", f"kp, ki, kd shapes differ: {[a.shape for a in arrays]}")
        for name, value in zip(("kp", "ki", "kd"), arrays, strict=True):
            object.__setattr__(self, name, value)

    @property
    def batch(self) -> int:
        """Number of individuals B."""
        return int(self.kp.shape[0])

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.kp.shape[1])

    @classmethod
    def from_vector(cls, vector: Sequence[float] | np.ndarray, n: int | None = None) -> Gains:
        """Build gains from the paper's order ``Kp1, Ki1, Kd1, Kp2, Ki2, Kd2, ...``.

        Args:
            vector: ``(3n,)`` for one individual or ``(B, 3n)`` for a population.
            n: Expected number of joints; checked when given.
        """
        arr = _numbers(vector, "gains")
        if arr.ndim == 1:
            arr = arr[None, :]
        if arr.ndim == 2 and arr.shape[0] == 0:
            raise ConfigError("gains", "need at least one gain set (the batch is empty)")
        if arr.ndim != 2 or arr.shape[1] % 3 != 0 or arr.shape[1] == 0:
            raise ConfigError("gains", f"need 3 values per joint (Kp,Ki,Kd,...), got {arr.shape[-1]} values")
        if n is not None and arr.shape[1] != 3 * n:
            raise ConfigError("gains", f"need {3 * n} values (Kp,Ki,Kd for each of {n} joints), got {arr.shape[1]}")
        per = arr.reshape(arr.shape[0], -1, 3)
        return cls(kp=per[:, :, 0], ki=per[:, :, 1], kd=per[:, :, 2])

    def to_vector(self) -> np.ndarray:
        """Gains in the paper's order, ``(B, 3n)``."""
        return np.stack([self.kp, self.ki, self.kd], axis=2).reshape(self.batch, -1)

    def row(self, index: int) -> Gains:
        """The gains of one individual, as a batch of one."""
        return Gains(self.kp[index : index + 1], self.ki[index : index + 1], self.kd[index : index + 1])

    @classmethod
    def stack(cls, items: Sequence[Gains]) -> Gains:
        """Concatenate several gain batches along the population axis."""
        return cls(
            kp=np.concatenate([g.kp for g in items]),
            ki=np.concatenate([g.ki for g in items]),
            kd=np.concatenate([g.kd for g in items]),
        )

    def as_dict(self) -> dict[str, list[list[float]]]:
        """JSON-friendly ``{"kp": [[...]], "ki": ..., "kd": ...}``."""
        return {"kp": self.kp.tolist(), "ki": self.ki.tolist(), "kd": self.kd.tolist()}


@dataclass(frozen=True)
class PIDConfig:
    """Options of the joint PID controller. Defaults reproduce the paper's plain PID.

    Attributes:
        saturate: Clip the torque at the URDF effort limit (joints without a limit are never
            clipped). Default on: a real drive cannot exceed it.
        anti_windup: Stop integrating while the output is saturated in the direction of the
            error (conditional integration / clamping). Only acts when ``saturate`` is on.
        derivative: ``"error"`` differentiates ``e = q_ref - q`` (the paper's), ``"measurement"``
            differentiates ``-q`` only, so a moving reference causes no derivative kick.
        derivative_filter: Time constant [s] of a first-order low-pass filter on the derivative
            term; 0 disables it (the paper's).
        gravity_feedforward: Add Pinocchio's gravity torque G(q) (RNEA) to the PID output.
            Off by default: the paper has none.
        control_period: Controller update period [s]; ``None`` updates at every physics step.
            Must be a whole multiple of the time step; the torque is held in between.
        sensors: What the controller measures (noise, encoder quantization, velocity
            estimate, delay); default the exact state (:class:`pidga.sensors.SensorConfig`).
        actuator: The drive between command and joint (torque lag, rate limit); default ideal
            (:class:`pidga.actuators.ActuatorConfig`).
    """

    saturate: bool = True
    anti_windup: bool = True
    derivative: str = "error"
    derivative_filter: float = 0.0
    gravity_feedforward: bool = False
    control_period: float | None = None
    sensors: SensorConfig = field(default_factory=SensorConfig)
    actuator: ActuatorConfig = field(default_factory=ActuatorConfig)

    def __post_init__(self) -> None:
        if not isinstance(self.sensors, SensorConfig):
            raise ConfigError("sensors", f"must be a SensorConfig, got {type(self.sensors).__name__}")
        if not isinstance(self.actuator, ActuatorConfig):
            raise ConfigError("actuator", f"must be an ActuatorConfig, got {type(self.actuator).__name__}")
        if self.derivative not in DERIVATIVE_SOURCES:
            raise ConfigError("derivative", f"must be one of {', '.join(DERIVATIVE_SOURCES)}, got '{self.derivative}'")
        real(self, "derivative_filter", low=0.0, unit="s, a time constant")
        real(self, "control_period", low=0.0, open_low=True, allow_none=True, unit="s")

    def steps_per_update(self, dt: float) -> int:
        """Physics steps between two controller updates, for time step ``dt`` [s]."""
        if self.control_period is None:
            return 1
        ratio = self.control_period / dt
        k = round(ratio)
        if k < 1 or abs(ratio - k) > 1e-6 * max(1.0, ratio):
            raise ConfigError(
                "control_period", f"{self.control_period} s is not a whole multiple of the time step {dt} s"
            )
        return int(k)


# --- the law, as the compiled simulator runs it ------------------------------------------------

#: Controller options, as the compiled loop reads them (one record per simulation).
SETTINGS = np.dtype(
    [
        ("period_steps", np.int64),  # physics steps per controller update
        ("period", np.float64),  # controller period [s]
        ("filter", np.uint8),  # derivative low-pass filter on
        ("filter_alpha", np.float64),  # discrete filter gain period / (T + period)
        ("filter_time_constant", np.float64),  # T [s]
        ("saturate", np.uint8),
        ("anti_windup", np.uint8),
        ("gravity_feedforward", np.uint8),
    ]
)

#: Controller state of one individual on one joint.
STATE = np.dtype(
    [
        ("kp", np.float64),
        ("ki", np.float64),
        ("kd", np.float64),
        ("error", np.float64),  # e = q_ref - q at the last sample [rad or m]
        ("integral", np.float64),  # integral of e [rad*s or m*s]
        ("filtered", np.float64),  # low-passed derivative term [rad/s or m/s]
        ("torque", np.float64),  # commanded torque after saturation, held between updates [N*m or N]
    ]
)

_TWO_PI = 2.0 * math.pi

#: :data:`SETTINGS` read into registers once per compiled call (records in memory are reloaded
#: at every use, since the compiler cannot prove the state arrays do not alias them).
Options = namedtuple("Options", "period filter filter_alpha filter_time_constant saturate anti_windup feedforward")


def settings(config: PIDConfig, dt: float) -> np.ndarray:
    """The :data:`SETTINGS` record of ``config`` at physics step ``dt`` [s]."""
    rec = np.zeros(1, dtype=SETTINGS)
    per = config.steps_per_update(dt)
    period = per * dt
    rec["period_steps"] = per
    rec["period"] = period
    rec["filter"] = config.derivative_filter > 0
    rec["filter_alpha"] = period / (config.derivative_filter + period) if config.derivative_filter > 0 else 1.0
    rec["filter_time_constant"] = config.derivative_filter
    rec["saturate"] = config.saturate
    rec["anti_windup"] = config.saturate and config.anti_windup
    rec["gravity_feedforward"] = config.gravity_feedforward
    return rec


def initial_state(gains: Gains) -> np.ndarray:
    """Controller state ``(B, n)`` at rest with these gains."""
    state = np.zeros((gains.batch, gains.n), dtype=STATE)
    state["kp"], state["ki"], state["kd"] = gains.kp, gains.ki, gains.kd
    return state


@njit(cache=True, nogil=True, error_model="numpy")
def options(cfg) -> Options:  # pragma: no cover - compiled
    """The :data:`SETTINGS` record ``cfg`` as an :data:`Options` tuple of locals."""
    return Options(
        cfg.period,
        cfg.filter != 0,
        cfg.filter_alpha,
        cfg.filter_time_constant,
        cfg.saturate != 0,
        cfg.anti_windup != 0,
        cfg.gravity_feedforward != 0,
    )


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def tracking_error(q_ref: float, q: float, continuous: bool) -> float:  # pragma: no cover - compiled
    """``q_ref - q``, wrapped into [-pi, pi) on a continuous joint."""
    e = q_ref - q
    if continuous:
        e = ((e + math.pi) % _TWO_PI) - math.pi
    return e


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def pid_law(
    kp: float,
    ki: float,
    kd: float,
    e: float,
    z: float,
    de: float,
    feedforward: float,
    alive: bool,
    saturate: bool,
    limit: float,
    anti_windup: bool,
) -> tuple[float, float]:  # pragma: no cover - compiled
    """PID torque after saturation and the rate of the integral state.

    Args:
        kp, ki, kd: Gains.
        e: Error [rad or m]; ``z`` its integral; ``de`` the derivative term [rad/s or m/s].
        feedforward: Torque added to the PID output (gravity) [N*m or N].
        alive: False for a diverged individual, whose torque is 0.
        saturate, limit: Clip at +-``limit`` [N*m or N].
        anti_windup: Clamping: no integration while saturated and pushing further the same way.

    Returns:
        ``(torque, dz)``: the torque applied and ``dz/dt`` of the integral state.
    """
    u = kp * e + ki * z + kd * de
    u += feedforward
    if not alive:
        u = 0.0
    torque = u
    dz = e
    if saturate:
        torque = min(max(u, -limit), limit)
        if anti_windup and torque != u and e * u > 0:
            dz = 0.0
    return torque, dz


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def filter_rate(filtered: float, de: float, time_constant: float) -> float:  # pragma: no cover - compiled
    """Rate of the first-order derivative filter, ``(de - f) / T``, for continuous-time integrators."""
    return (de - filtered) / time_constant


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def control_sample(
    c, opt, e: float, v_ref: float, v: float, feedforward: float, alive: bool, limit: float, update: bool
) -> None:  # pragma: no cover - compiled
    """The controller at one sample: error ``e`` in, ``c.torque`` out.

    ``c`` is a :data:`STATE` record, ``opt`` the :data:`Options`. With ``update`` (a
    control instant of the sampled controller) the derivative filter and the integral advance
    by one period; without it (a continuous-time integrator, which integrates them itself) the
    law is only evaluated.
    """
    c.error = e
    de = v_ref - v
    if opt.filter:
        if update:
            c.filtered = c.filtered + (de - c.filtered) * opt.filter_alpha
        de = c.filtered
    torque, dz = pid_law(c.kp, c.ki, c.kd, e, c.integral, de, feedforward, alive, opt.saturate, limit, opt.anti_windup)
    c.torque = torque
    if update:
        c.integral += dz * opt.period
