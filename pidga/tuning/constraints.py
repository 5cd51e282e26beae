"""Hard constraints on a run, checked on every scenario, and feasibility-first selection.

A constraint's *margin* is ``limit - value`` per individual and joint (negative: violated);
its *violation* is ``max(0, -margin) / limit``, relative so that constraints in different units
add up. Selection is Deb's: a feasible individual beats an infeasible one, two feasible ones
compare their cost, two infeasible ones their total violation. :func:`feasibility_key` writes
that order as one number the optimizers sort by: the cost when feasible, else
``FEASIBILITY_OFFSET * (1 + violation)``, above any cost a controller can have (a diverged one
costs at most twice the divergence penalty, 2e6 by default).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pidga.exceptions import ConfigError

#: Where infeasible individuals start in the selection order (see the module docstring).
FEASIBILITY_OFFSET = 1e12
NAMES = ("max_overshoot", "max_torque", "max_velocity", "max_settling", "max_ss_error")
#: The constraints whose values only grow as a run goes on (peaks): their violation on part of
#: a run is a lower bound of the whole run's.
GROWING = ("max_overshoot", "max_torque", "max_velocity")
UNITS = {"max_overshoot": "%", "max_torque": "N*m", "max_velocity": "rad/s", "max_settling": "s", "max_ss_error": "rad"}


@dataclass(frozen=True)
class Constraints:
    """Bounds every scenario must meet (``None``: no bound).

    Attributes:
        max_overshoot: Overshoot of each joint [%].
        max_torque: Peak |tau| of each joint [N*m or N], or ``"auto"``: the URDF effort limits.
        max_velocity: Peak |v| of each joint [rad/s or m/s], or ``"auto"``: the URDF velocity limits.
        max_settling: 2 % settling time of each joint [s] (needs recorded trajectories).
        max_ss_error: |error| of each joint at the end [rad or m].
    """

    max_overshoot: float | str | None = None
    max_torque: float | str | None = None
    max_velocity: float | str | None = None
    max_settling: float | str | None = None
    max_ss_error: float | str | None = None

    def __post_init__(self) -> None:
        for name in NAMES:
            value = getattr(self, name)
            if value is None or (value == "auto" and name in ("max_torque", "max_velocity")):
                continue
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise ConfigError(
                    name,
                    f"must be a number{' or auto' if 'torque' in name or 'velocity' in name else ''}, got {value!r}",
                ) from None
            if not (math.isfinite(number) and number > 0):
                raise ConfigError(name, f"must be > 0 [{UNITS[name]}], got {value!r}")
            object.__setattr__(self, name, number)

    @property
    def active(self) -> bool:
        return any(getattr(self, n) is not None for n in NAMES)

    @property
    def growing(self) -> Constraints:
        """These constraints without those a longer run can meet better (:data:`GROWING`)."""
        return Constraints(**{name: getattr(self, name) for name in GROWING})

    @property
    def needs_trajectories(self) -> bool:
        """Settling times need the recorded motion."""
        return self.max_settling is not None

    def limits(self, robot: Any) -> dict[str, np.ndarray]:
        """Each active constraint's bound per joint ``(n,)`` (``inf``: unbounded on that joint)."""
        out = {}
        for name in NAMES:
            value = getattr(self, name)
            if value is None:
                continue
            if value == "auto":
                value = robot.effort_limit if name == "max_torque" else robot.velocity_limit
            out[name] = np.broadcast_to(np.asarray(value, dtype=float), (robot.n,)).copy()
        return out


def margins(constraints: Constraints, robot: Any, metrics: Any) -> dict[str, np.ndarray]:
    """``limit - value`` per constraint ``(B, n)`` from a run's :class:`~pidga.sim.metrics.Metrics`;
    a diverged individual violates every constraint by a whole limit."""
    values = {
        "max_overshoot": metrics.overshoot,
        "max_torque": metrics.peak_torque,
        "max_velocity": metrics.peak_velocity,
        "max_settling": metrics.settling_time,
        "max_ss_error": metrics.steady_state_error,
    }
    out = {}
    for name, limit in constraints.limits(robot).items():
        value = values[name]
        if value is None:
            raise ConfigError(name, "needs recorded trajectories (simulate with record=True)")
        with np.errstate(invalid="ignore"):
            margin = np.where(np.isfinite(limit), limit - np.asarray(value, dtype=float), np.inf)
        margin = np.where(np.isnan(margin), -limit, margin)  # never settled: inf -> -inf
        margin[metrics.diverged] = -np.where(np.isfinite(limit), limit, 1.0)
        out[name] = margin
    return out


def violation(constraints: Constraints, robot: Any, margin: dict[str, np.ndarray]) -> np.ndarray:
    """Total relative violation ``(B,)``: the sum over constraints and joints of ``max(0, -margin) / limit``."""
    limits = constraints.limits(robot)
    total = None
    for name, m in margin.items():
        scale = np.where(np.isfinite(limits[name]), limits[name], 1.0)
        with np.errstate(invalid="ignore"):
            part = np.nan_to_num(np.maximum(-m, 0.0) / scale, nan=0.0, posinf=1e6).sum(axis=1)
        total = part if total is None else total + part
    return np.zeros(0) if total is None else total


def feasibility_key(cost: np.ndarray, total_violation: np.ndarray) -> np.ndarray:
    """The selection order of Deb's rules as one number (see the module docstring)."""
    cost = np.asarray(cost, dtype=float)
    v = np.asarray(total_violation, dtype=float)
    return np.where(v > 0, FEASIBILITY_OFFSET * (1.0 + v), cost)
