"""When a search stops: the stopping options every method shares, and the plateau rule.

:class:`Stopping` holds the limits (generations, evaluations, wall time, a target cost), the
stall rule (no relative improvement of ``tolerance`` for ``stall_generations``) and the plateau
rule (the last ``plateau_generations`` improved the best cost by less than
``plateau_tolerance``: :func:`improvement`, while the last generation came within
:data:`GATHERED` of the best of the method's current run). :class:`pidga.optim.optimizer.Searcher` applies them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Stopping:
    """The stopping options every method shares (the GA's are the same fields of
    :class:`pidga.GAConfig`); a method's configuration extends this.

    Attributes:
        max_generations: Generation limit.
        max_evaluations: Stop once this many costs have been evaluated (``None``: no limit).
        stall_generations: Stop as converged after this many generations without a relative
            improvement of ``tolerance``; 0 disables it.
        tolerance: Relative improvement that counts as progress.
        target_cost: Stop when the best cost is at or below this.
        max_time: Wall-time limit [s].
        plateau_generations: Stop (``"plateau"``, converged) once the best cost improved by less
            than ``plateau_tolerance`` (relative) over the last this many generations; 0 or
            ``None`` disables it (``None`` in a :class:`~pidga.tuning.config.TuneConfig` lets
            ``optimizer="auto"`` choose: :data:`PLATEAU` for a nominal tune of any robot but the
            paper's, off for a robust run).
        plateau_tolerance: The relative improvement over ``plateau_generations`` below which
            the search has reached its plateau.
    """

    max_generations: int = 1000
    max_evaluations: int | None = None
    stall_generations: int = 100
    tolerance: float = 1e-6
    target_cost: float | None = None
    max_time: float | None = None
    plateau_generations: int | None = None
    plateau_tolerance: float = 0.005

    def __post_init__(self) -> None:
        from pidga.exceptions import real, whole

        whole(self, "max_generations", low=1)
        whole(self, "max_evaluations", low=1, allow_none=True)
        whole(self, "stall_generations", low=0)
        real(self, "tolerance", low=0.0)
        real(self, "target_cost", allow_none=True)
        real(self, "max_time", low=0.0, open_low=True, allow_none=True, unit="s")
        check_plateau(self)


#: The stopping fields every method's configuration has (the GA's included).
STOPPING_FIELDS = ("max_generations", "max_evaluations", "stall_generations", "tolerance", "target_cost", "max_time",
                   "plateau_generations", "plateau_tolerance")  # fmt: skip

#: The plateau rule ``optimizer="auto"`` gives a nominal tune of every robot but the paper's
#: (whose GA runs the paper's stall rule): stop once the last 50 generations improved the best
#: cost by less than 0.5 %. Measured on the default UR5 and Panda tunes (docs/optimizers.md).
#: A robust run keeps the stall rule: its best improves in rare jumps while the search finds
#: gains feasible on every scenario (a Panda with payloads 0-2 kg went 50 generations without
#: one, and CMA-ES had not converged).
PLATEAU = (50, 0.005)

#: The plateau counts only once the search has gathered at its best: the last generation's
#: lowest cost within this share of the best of the method's current run (a CMA-ES restart
#: starts a new one). A CMA-ES run that found one feasible point
#: while most of its population still missed the margins (a Panda, seed 1: the best 4x the
#: reference, each generation's lowest 1.4-7.7x it, its step size a third of the first) had
#: not converged; one that had was within 1 % at every generation of its last 100.
GATHERED = 0.05


def check_plateau(config: Any) -> None:
    """The plateau fields of a stopping configuration (the GA's or another method's)."""
    from pidga.exceptions import real, whole

    whole(config, "plateau_generations", low=0, allow_none=True)
    real(config, "plateau_tolerance", low=0.0)


def improvement(best: Sequence[float] | np.ndarray, window: int) -> float | None:
    """Relative improvement of the best cost over the last ``window`` generations (``best`` is
    the best cost after each generation): the share of the cost ``window`` generations ago that
    they removed, 0.01 is 1 %; ``None`` before ``window + 1`` generations or while either end
    is not finite."""
    if window < 1 or len(best) <= window:
        return None
    then, now = float(best[-1 - window]), float(best[-1])
    if not (math.isfinite(then) and math.isfinite(now)):
        return None
    return (then - now) / max(abs(then), 1e-300)
