"""Stability first, in the search: individuals that cannot be selected need no rollout.

Each generation's gain vectors are screened at once (:class:`pidga.analysis.screen.Screen`:
the loop's poles, and each joint's phase and gain margins, at the poses the final analysis
judges, on every scenario model). :data:`STABILITY` names how:

- ``"margins"`` (the default for every robot, the paper's arm too; ``pidga reproduce`` runs
  the paper's own objective, ``"off"``): the margins of
  :class:`~pidga.analysis.stability.Requirements` are constraints of Deb's feasibility-first
  selection (:mod:`pidga.tuning.constraints`). An individual short of them is infeasible and
  is not simulated: its place among the infeasible is set by its margin shortfall alone
  (:meth:`~pidga.analysis.screen.Screening.shortfall`, at most ``2n + 1``); an unstable one
  ranks after all of them, less far the nearer its poles are to the unit circle. Every
  individual that meets the margins is simulated and ranked by its cost (and by the run's
  other constraints, when it has them).
- ``"poles"``: only unstable individuals are skipped; they cost
  ``divergence_penalty * (2 + tanh(rho - 1))``, more than any simulated one (a diverged rollout
  costs between 1 and 2 penalties), and less the nearer they are to stable.
- ``"off"``: every individual is simulated (the paper's study, and ``pidga reproduce``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pidga.analysis.screen import Screen, Screening
from pidga.analysis.stability import Requirements
from pidga.tuning.constraints import FEASIBILITY_OFFSET
from pidga.tuning.waiting import in_slices

#: Individuals screened at a time in a huge generation, so a Ctrl-C is honoured within a slice.
SCREEN_ROWS = 4096

CostFunction = Callable[[np.ndarray], np.ndarray]
STABILITY = ("margins", "poles", "off")


class Screened:
    """``cost`` with the rollouts of individuals that cannot be selected skipped.

    Attributes:
        screened: Individuals screened out so far (their rollouts saved).
        unstable: Of those, the ones whose linearization is unstable.
        evaluated: Individuals screened in all.
    """

    def __init__(
        self,
        cost: CostFunction,
        screen: Screen,
        penalty: float,
        requirements: Requirements | None = None,
        should_stop: Callable[[], bool] | None = None,
    ) -> None:
        self.cost, self.screen, self.penalty = cost, screen, float(penalty)
        self.requirements = requirements
        self.should_stop = should_stop
        self.screened = 0
        self.unstable = 0
        self.evaluated = 0

    @property
    def margins(self) -> bool:
        """Whether the margins are constraints (``"margins"``) or only the poles count."""
        return self.requirements is not None

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        s = self._screen(x)
        unstable = ~s.stable
        out = np.empty(len(x))
        rho = np.nan_to_num(s.radius[unstable] - 1.0, nan=1e3, posinf=1e3)
        if self.requirements is None:
            run = ~unstable
            out[unstable] = self.penalty * (2.0 + np.tanh(rho))
        else:
            short = s.shortfall(self.requirements)
            run = ~unstable & (short == 0)
            weak = ~unstable & ~run
            cap = 2 * self.screen.n + 1
            out[weak] = FEASIBILITY_OFFSET * (1.0 + short[weak])
            out[unstable] = FEASIBILITY_OFFSET * (2.0 + cap + np.tanh(rho))
        if run.any():
            out[run] = self.cost(x[run])
        self.screened += int((~run).sum())
        self.unstable += int(unstable.sum())
        self.evaluated += len(x)
        return out

    def _screen(self, x: np.ndarray) -> Screening:
        """The screen of ``x``, :data:`SCREEN_ROWS` individuals at a time (each row's own: the
        same result), looking at ``should_stop`` between slices."""
        if len(x) <= SCREEN_ROWS:
            return self.screen(x)
        parts = [self.screen(x[rows]) for rows in in_slices(len(x), SCREEN_ROWS, self.should_stop)]
        fields = ("radius", "damping", "phase_margin", "gain_margin")
        return Screening(*(np.concatenate([getattr(p, f) for p in parts]) for f in fields))
