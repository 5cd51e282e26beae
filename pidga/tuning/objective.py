"""The cost a tuner minimises: :class:`Objective`, from a batched simulation's result."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pidga.exceptions import ConfigError, real
from pidga.sim.result import SimResult

METRICS = ("ise", "iae", "itae", "itse")
#: Default weight of the velocity-limit penalty (see :class:`Objective`).
VELOCITY_WEIGHT = 100.0


@dataclass(frozen=True)
class Objective:
    """The cost a tuner minimises, from a simulation of B individuals.

    ``cost = sum_j metric_j + effort_weight * sum_j int tau_j^2 dt
    + overshoot_weight * sum_j overshoot_j[%]
    + velocity_weight * sum_j max(0, peak|v_j| / vlimit_j - 1)``.

    The last term keeps the joints within their URDF velocity limits (joints without one are
    free): a penalty, not yet a constraint, but heavy enough (100 per 100 % over the limit, by
    default) that any gains within the limits beat gains outside them on every robot whose
    tracking cost is below that.
    A diverged individual costs ``divergence_penalty * (2 - t_div / T)``: finite, worse than
    any sane controller, and lower the longer it survived, so selection still prefers the
    better of two failures.

    Attributes:
        metric: ``"ise"`` (the paper's eq. 5), ``"iae"``, ``"itae"`` or ``"itse"``.
        effort_weight: Weight of the control effort [1/(N^2*m^2*s) in cost units].
        overshoot_weight: Weight per percent of overshoot.
        velocity_weight: Weight of the relative excess over the URDF velocity limits (0: off).
        divergence_penalty: Scale of the cost of a diverged individual.
    """

    metric: str = "ise"
    effort_weight: float = 0.0
    overshoot_weight: float = 0.0
    velocity_weight: float = VELOCITY_WEIGHT
    divergence_penalty: float = 1e6

    def __post_init__(self) -> None:
        if self.metric not in METRICS:
            raise ConfigError("objective", f"must be one of {', '.join(METRICS)}, got '{self.metric}'")
        real(self, "effort_weight", low=0.0)
        real(self, "overshoot_weight", low=0.0)
        real(self, "velocity_weight", low=0.0)
        real(self, "divergence_penalty", low=0.0, open_low=True)

    @property
    def integrals(self) -> tuple[str, ...]:
        """The running integrals the simulator must accumulate for this objective."""
        return (self.metric, "effort") if self.effort_weight > 0 else (self.metric,)

    def __call__(self, result: SimResult) -> np.ndarray:
        """Costs ``(B,)``."""
        cost = result.integrals[self.metric].sum(axis=1)
        if self.effort_weight > 0:
            cost = cost + self.effort_weight * result.integrals["effort"].sum(axis=1)
        if self.overshoot_weight > 0:
            size = np.maximum(np.abs(result.step), 1e-9)
            pct = np.where(np.abs(result.step) > 1e-9, 100.0 * result.peak_excursion / size, 0.0)
            cost = cost + self.overshoot_weight * pct.sum(axis=1)
        if self.velocity_weight > 0 and result.peak_velocity is not None and result.velocity_limit is not None:
            limit = np.asarray(result.velocity_limit, dtype=float)
            with np.errstate(divide="ignore", invalid="ignore"):
                excess = np.where(np.isfinite(limit), np.maximum(result.peak_velocity / limit - 1.0, 0.0), 0.0)
            cost = cost + self.velocity_weight * excess.sum(axis=1)
        survived = result.diverged_time / result.duration
        penalty = self.divergence_penalty * (2.0 - survived)
        cost = np.where(result.diverged | ~np.isfinite(cost), penalty, cost)
        return np.asarray(cost, dtype=float)
