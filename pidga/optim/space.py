"""The search space of the population methods: each gain scaled to its bounds.

Robot gains span orders of magnitude across joints (a wrist's Kp is a hundredth of a
shoulder's), so CMA-ES, differential evolution and random search work in the unit cube
``[0, 1]^d``, one coordinate per gain, mapped linearly onto ``[lower, upper]`` or, with
``log_scale``, logarithmically over :data:`LOG_DECADES` decades below the upper bound (which
works with a lower bound of 0, as gain bounds usually have).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Decades a log-scaled coordinate spans: u = 0 is ``lower``, u = 1 ``upper``, and u = 1/3 is
#: one decade closer to ``lower`` than ``upper`` for a bound pair ``[0, upper]``.
LOG_DECADES = 3.0


@dataclass(frozen=True)
class UnitSpace:
    """The map between the unit cube and the gain box.

    Attributes:
        lower: Lower bounds ``(d,)``.
        upper: Upper bounds ``(d,)``.
        log_scale: Map logarithmically (see the module docstring).
    """

    lower: np.ndarray
    upper: np.ndarray
    log_scale: bool = False

    def to_box(self, u: np.ndarray) -> np.ndarray:
        """Unit-cube points ``(..., d)`` to gains, inside the bounds."""
        u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
        if self.log_scale:
            base = 10.0**LOG_DECADES
            u = (base**u - 1.0) / (base - 1.0)
        return np.clip(self.lower + u * (self.upper - self.lower), self.lower, self.upper)

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        """Gains ``(..., d)`` to unit-cube points (the inverse of :meth:`to_box`)."""
        span = np.where(self.upper > self.lower, self.upper - self.lower, 1.0)
        u = np.clip((np.asarray(x, dtype=float) - self.lower) / span, 0.0, 1.0)
        if self.log_scale:
            base = 10.0**LOG_DECADES
            u = np.log1p(u * (base - 1.0)) / np.log(base)
        return u


def finite_costs(costs: np.ndarray) -> np.ndarray:
    """Costs with NaN and +-inf replaced by a value worse than every finite one (the worst)."""
    costs = np.asarray(costs, dtype=float).ravel()
    bad = ~np.isfinite(costs) | (costs == -np.inf)
    if not bad.any():
        return costs
    finite = costs[~bad]
    worst = finite.max() if finite.size else 0.0
    return np.where(bad, worst + 1.0 + abs(worst), costs)
