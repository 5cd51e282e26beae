"""Independent per-joint PID control: the gains, the options, and the control law itself.

The control law for joint ``i`` of individual ``b``, with error ``e = q_ref - q``:

    tau = Kp e + Ki integral(e) dt + Kd de/dt  (+ G(q) with gravity feed-forward)

saturated at the joint's effort limit. Gains carry a leading population axis ``(B, n)``; one
controller is a batch of one.

The law is written once, here, as small compiled functions (:func:`pid_law`,
:func:`control_sample`, the derivative filter, the tracking error) that every integrator of
:mod:`pidga.sim.integrators` calls. Their state is a record per individual and joint
(:data:`STATE`) and their options one record (:data:`SETTINGS`), so the names a reader sees
here are the names the compiled loop uses.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from pidga.control.actuators import ActuatorConfig
from pidga.control.gains import Gains
from pidga.control.laws import (
    DEFAULT_DISTRO,
    DISTROS,
    FEEDFORWARD_NOW,
    LAWS,
    LEGACY,
    MJCF_POSITION,
    ROS2,
    law_code,
    ros2_law,
    wraps,
)
from pidga.control.sensors import SensorConfig
from pidga.exceptions import ConfigError, real

DERIVATIVE_SOURCES = ("error", "measurement")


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
            estimate, delay); default the exact state (:class:`pidga.control.sensors.SensorConfig`).
        actuator: The drive between command and joint (torque lag, rate limit); default ideal
            (:class:`pidga.control.actuators.ActuatorConfig`).
        law: The control law simulated (:data:`pidga.control.laws.LAWS`): ``"paper"`` (the default),
            ``"ros2-jtc"`` (ros2_control's joint_trajectory_controller / pid_controller) or
            ``"mjcf-position"`` (a MuJoCo position actuator); see :mod:`pidga.control.laws`.
        distro: ROS 2 distribution whose PID ``"ros2-jtc"`` runs (humble, jazzy, kilted).
        ff_velocity_scale: ``"ros2-jtc"``'s velocity feed-forward ``k_ff`` [N*m*s/rad].
        i_clamp: ``"ros2-jtc"``'s integral clamp, as a fraction of each joint's effort limit
            (joints without one are not clamped).
    """

    saturate: bool = True
    anti_windup: bool = True
    derivative: str = "error"
    derivative_filter: float = 0.0
    gravity_feedforward: bool = False
    control_period: float | None = None
    sensors: SensorConfig = field(default_factory=SensorConfig)
    actuator: ActuatorConfig = field(default_factory=ActuatorConfig)
    law: str = "paper"
    distro: str = DEFAULT_DISTRO
    ff_velocity_scale: float = 0.0
    i_clamp: float = 1.0

    def __post_init__(self) -> None:
        if not isinstance(self.sensors, SensorConfig):
            raise ConfigError("sensors", f"must be a SensorConfig, got {type(self.sensors).__name__}")
        if not isinstance(self.actuator, ActuatorConfig):
            raise ConfigError("actuator", f"must be an ActuatorConfig, got {type(self.actuator).__name__}")
        if self.derivative not in DERIVATIVE_SOURCES:
            raise ConfigError("derivative", f"must be one of {', '.join(DERIVATIVE_SOURCES)}, got '{self.derivative}'")
        real(self, "derivative_filter", low=0.0, unit="s, a time constant")
        real(self, "control_period", low=0.0, open_low=True, allow_none=True, unit="s")
        if self.law not in LAWS:
            raise ConfigError("law", f"must be one of {', '.join(LAWS)}, got '{self.law}'")
        if self.distro not in DISTROS:
            raise ConfigError("distro", f"must be one of {', '.join(DISTROS)}, got '{self.distro}'")
        real(self, "ff_velocity_scale")
        real(self, "i_clamp", low=0.0)
        self._check_law()

    def _check_law(self) -> None:
        """Refuse options the chosen law's controller does not have."""
        if self.law == "paper":
            return
        if self.derivative != "error":
            raise ConfigError("derivative", f"law '{self.law}' fixes what its D term acts on; use derivative='error'")
        unsupported = {"derivative_filter": self.derivative_filter > 0, "gravity_feedforward": self.gravity_feedforward}
        if self.law == "mjcf-position":
            unsupported["control_period"] = self.control_period is not None
            unsupported["sensors"] = not self.sensors.ideal
            unsupported["actuator"] = not self.actuator.ideal
        what = {"ros2-jtc": "ros2_control's joint_trajectory_controller", "mjcf-position": "a MuJoCo position actuator"}
        for name, present in unsupported.items():
            if present:
                raise ConfigError(name, f"{what[self.law]} has no such option (law '{self.law}')")

    @property
    def wraps(self) -> bool:
        """The controller of this law wraps a continuous joint's error the short way round
        (:func:`pidga.control.laws.wraps`); pidga simulates it so, and the long way elsewhere."""
        return wraps(self.law)

    @property
    def sampled_law(self) -> bool:
        """The law is a digital controller's, evaluated once per period (ros2_control's)."""
        return self.law == "ros2-jtc"

    def check_horizon(self, dt: float, duration: float) -> None:
        """Refuse a control period or a sensor delay that reaches past the horizon [s]."""
        period = self.steps_per_update(dt) * dt
        if self.control_period is not None and self.control_period > duration:
            raise ConfigError("control_period", f"{self.control_period:g} s is longer than the horizon {duration:g} s")
        if self.sensors.delay * period >= duration:
            raise ConfigError(
                "delay", f"{self.sensors.delay} control periods ({self.sensors.delay * period:g} s) reach past the "
                f"horizon {duration:g} s",
            )  # fmt: skip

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
        ("law", np.uint8),  # :data:`pidga.control.laws.LAWS` index
        ("legacy", np.uint8),  # ros2-jtc: Humble's integral
        ("feedforward_now", np.uint8),  # ros2-jtc: the velocity feed-forward read now, not a period ahead
        ("wrap", np.uint8),  # the error of a continuous joint wrapped into [-pi, pi) (the target wraps)
        ("conditional", np.uint8),  # ros2-jtc: conditional-integration anti-windup
        ("ff_velocity_scale", np.float64),  # ros2-jtc: k_ff [N*m*s/rad]
    ]
)

#: Controller state of one individual on one joint.
STATE = np.dtype(
    [
        ("kp", np.float64),
        ("ki", np.float64),
        ("kd", np.float64),
        ("error", np.float64),  # e = q_ref - q at the last sample [rad or m]
        ("integral", np.float64),  # integral of e [rad*s or m*s]; ros2-jtc: its i-term [N*m or N]
        ("i_clamp", np.float64),  # ros2-jtc integral clamp [N*m or N]
        ("filtered", np.float64),  # low-passed derivative term [rad/s or m/s]
        ("torque", np.float64),  # commanded torque after saturation, held between updates [N*m or N]
    ]
)

_TWO_PI = 2.0 * math.pi

#: :data:`SETTINGS` read into registers once per compiled call (records in memory are reloaded
#: at every use, since the compiler cannot prove the state arrays do not alias them).
Options = namedtuple(
    "Options",
    "period filter filter_alpha filter_time_constant saturate anti_windup feedforward"
    " ros2 legacy feedforward_now conditional ff_velocity held wrap",
)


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
    rec["law"] = law_code(config.law)
    rec["legacy"] = config.distro in LEGACY
    rec["feedforward_now"] = config.distro in FEEDFORWARD_NOW
    rec["wrap"] = config.wraps
    rec["conditional"] = config.anti_windup and config.saturate
    rec["ff_velocity_scale"] = config.ff_velocity_scale
    return rec


def initial_state(gains: Gains, config: PIDConfig | None = None, effort_limit: np.ndarray | None = None) -> np.ndarray:
    """Controller state ``(B, n)`` at rest with these gains, under ``config``'s law (the
    integral gain is dropped by ``"mjcf-position"``; ``"ros2-jtc"`` clamps its i-term at
    ``config.i_clamp`` times ``effort_limit``)."""
    config = config or PIDConfig()
    state = np.zeros((gains.batch, gains.n), dtype=STATE)
    state["kp"], state["ki"], state["kd"] = gains.kp, gains.ki, gains.kd
    if config.law == "mjcf-position":
        state["ki"] = 0.0
    limit = np.full(gains.n, np.inf) if effort_limit is None else np.asarray(effort_limit, dtype=float)
    with np.errstate(invalid="ignore"):
        state["i_clamp"] = np.where(np.isfinite(limit), config.i_clamp * limit, np.inf)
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
        cfg.law == ROS2,
        cfg.legacy != 0,
        cfg.feedforward_now != 0,
        cfg.conditional != 0,
        cfg.ff_velocity_scale,
        cfg.law == MJCF_POSITION,  # the target held over a step's stages, as MuJoCo holds ctrl
        cfg.wrap != 0,
    )


def tracking_errors(q_ref: np.ndarray, q: np.ndarray, continuous: np.ndarray, config: PIDConfig) -> np.ndarray:
    """``q_ref - q`` as ``config``'s controller sees it, for a loop pidga does not run (another
    engine): wrapped into [-pi, pi) on the ``continuous`` joints where the law wraps
    (:attr:`PIDConfig.wraps`), the plain difference elsewhere."""
    e = np.asarray(q_ref, dtype=float) - np.asarray(q, dtype=float)
    if not config.wraps:  # at every step of another engine's loop: the plain difference, at once
        return e
    return np.where(np.asarray(continuous, dtype=bool), (e + math.pi) % _TWO_PI - math.pi, e)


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


@njit(cache=True, nogil=True, error_model="numpy")
def pid_laws(kp, ki, kd, e, z, de, saturate, limit, anti_windup, torque, dz) -> None:  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """:func:`pid_law` for each joint of one gain set (arrays ``(n,)``; no feed-forward), into
    ``torque`` and ``dz``: another engine's per-stage callback in one call."""
    for j in range(e.shape[0]):
        torque[j], dz[j] = pid_law(kp[j], ki[j], kd[j], e[j], z[j], de[j], 0.0, True, saturate, limit[j], anti_windup)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def filter_rate(filtered: float, de: float, time_constant: float) -> float:  # pragma: no cover - compiled
    """Rate of the first-order derivative filter, ``(de - f) / T``, for continuous-time integrators."""
    return (de - filtered) / time_constant


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def control_sample(
    c, opt, e: float, v_ref: float, v: float, feedforward: float, alive: bool, limit: float, update: bool,
    v_next: float,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """The controller at one sample: error ``e`` in, ``c.torque`` out.

    ``c`` is a :data:`STATE` record, ``opt`` the :data:`Options`. With ``update`` (a
    control instant of the sampled controller) the derivative filter and the integral advance
    by one period; without it (a continuous-time integrator, which integrates them itself) the
    law is only evaluated. ``v_next`` is the reference velocity one controller period ahead:
    Jazzy's and Kilted's joint_trajectory_controller take the velocity feed-forward from the
    trajectory sampled at ``t + period`` (``command_next_``), Humble's from ``t``.
    """
    c.error = e
    de = v_ref - v
    if opt.filter:
        if update:
            c.filtered = c.filtered + (de - c.filtered) * opt.filter_alpha
        de = c.filtered
    if opt.ros2:
        v_ff = v_ref if opt.feedforward_now else v_next
        torque, i_term = ros2_law(
            c.kp, c.ki, c.kd, e, c.integral, de, opt.ff_velocity * v_ff, feedforward, alive, opt.legacy,
            opt.conditional, opt.saturate, limit, c.i_clamp, opt.period,
        )  # fmt: skip
        c.torque = torque
        c.integral = i_term
        return
    torque, dz = pid_law(c.kp, c.ki, c.kd, e, c.integral, de, feedforward, alive, opt.saturate, limit, opt.anti_windup)
    c.torque = torque
    if update:
        c.integral += dz * opt.period


@njit(cache=True, nogil=True, error_model="numpy")
def control_step(state, settings_record, e, v_ref, v, feedforward, limit, torque, v_next):  # pragma: no cover
    """One control instant of the whole batch, for a loop pidga does not run (another engine,
    a real robot): ``state`` from :func:`initial_state`, ``settings_record`` from
    :func:`settings`; errors ``e`` and velocities ``v`` ``(B, n)``, reference velocities
    ``v_ref`` now and ``v_next`` one period ahead and effort limits ``limit`` ``(n,)``; the
    torques are written to ``torque``."""
    opt = options(settings_record[0])
    for b in range(state.shape[0]):
        for j in range(state.shape[1]):
            c = state[b, j]
            control_sample(c, opt, e[b, j], v_ref[j], v[b, j], feedforward[b, j], True, limit[j], True, v_next[j])
            torque[b, j] = c.torque
