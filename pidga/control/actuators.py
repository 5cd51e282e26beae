"""The drive between the controller and the joint: a first-order torque lag and a rate limit.

A motor and its current loop do not produce the commanded torque at once. :class:`ActuatorConfig`
models the commanded torque (after the controller's saturation) reaching the joint through a
first-order lag with time constant ``lag`` and a slew-rate limit ``torque_rate``. Both are off
by default (the paper's ideal actuator).

The lag is integrated exactly over each physics step of length dt, so a step command ``u``
gives ``u (1 - exp(-t / lag))`` at the end of every step whatever dt is.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass

import numpy as np
from numba import njit

from pidga.exceptions import ConfigError


@dataclass(frozen=True)
class ActuatorConfig:
    """The actuator between the controller and the joint. Defaults: ideal.

    Attributes:
        lag: Time constant of the first-order torque lag [s]; 0: none.
        torque_rate: Largest rate of change of the applied torque [N*m/s or N/s]; ``None``: no
            limit.
    """

    lag: float = 0.0
    torque_rate: float | None = None

    def __post_init__(self) -> None:
        if not (_number(self.lag) and math.isfinite(self.lag) and self.lag >= 0):
            raise ConfigError("lag", f"must be a time constant >= 0 [s], got {self.lag!r}")
        if self.torque_rate is not None and not (_number(self.torque_rate) and self.torque_rate > 0):
            raise ConfigError("torque_rate", f"must be > 0 [N*m/s], got {self.torque_rate!r}")
        object.__setattr__(self, "lag", float(self.lag))

    @property
    def ideal(self) -> bool:
        """Whether the commanded torque reaches the joint at once."""
        return self.lag == 0 and self.torque_rate is None


def _number(value: object) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


#: Actuator options, as the compiled loop reads them.
SETTINGS = np.dtype([("on", np.uint8), ("lag_gain", np.float64), ("max_step", np.float64)])
Options = namedtuple("Options", "on lag_gain max_step")


def settings(config: ActuatorConfig, dt: float) -> np.ndarray:
    """The :data:`SETTINGS` record at physics step ``dt`` [s]."""
    rec = np.zeros(1, dtype=SETTINGS)
    rec["on"] = not config.ideal
    rec["lag_gain"] = 1.0 - math.exp(-dt / config.lag) if config.lag > 0 else 1.0
    rec["max_step"] = np.inf if config.torque_rate is None else config.torque_rate * dt
    return rec


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def options(cfg) -> Options:  # pragma: no cover - compiled
    """The :data:`SETTINGS` record as :data:`Options` locals."""
    return Options(cfg.on != 0, cfg.lag_gain, cfg.max_step)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def actuate(applied: float, command: float, opt) -> float:  # pragma: no cover - compiled
    """The torque applied over the next physics step, from the one applied over the last and
    the command: the exact first-order lag, then the rate limit."""
    target = applied + (command - applied) * opt.lag_gain
    step = target - applied
    if step > opt.max_step:
        step = opt.max_step
    elif step < -opt.max_step:
        step = -opt.max_step
    return applied + step
