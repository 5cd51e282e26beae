"""Stability first, in the search: a population's unstable individuals need no rollout.

Each generation's gain vectors are screened at once (:class:`pidga.analysis.screen.Screen`:
the loop's poles at the task's start and target). An unstable individual (a pole outside the
unit circle) is not simulated; it costs ``divergence_penalty * (2 + tanh(rho - 1))``, more than
any simulated one (a diverged rollout costs between 1 and 2 penalties), and less the nearer it
is to stable, so selection still moves the population towards the stable region. With a
damping floor, a stable individual below it is not simulated either and costs between 0.5 and
1 penalty (less the closer to the floor): stable and damped individuals first, always.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pidga.analysis.screen import Screen

CostFunction = Callable[[np.ndarray], np.ndarray]


class Screened:
    """``cost`` with the rollouts of unstable (or under-damped) individuals skipped.

    Attributes:
        screened: Individuals screened out so far (their rollouts saved).
        evaluated: Individuals screened in all.
    """

    def __init__(self, cost: CostFunction, screen: Screen, penalty: float, min_damping: float = 0.0) -> None:
        self.cost, self.screen, self.penalty, self.min_damping = cost, screen, float(penalty), float(min_damping)
        self.screened = 0
        self.evaluated = 0

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        radius, damping = self.screen(x)
        unstable = ~(radius < 1.0)  # nan counts as unstable
        weak = ~unstable & (damping < self.min_damping)
        run = ~(unstable | weak)
        out = np.empty(len(x))
        if run.any():
            out[run] = self.cost(x[run])
        out[unstable] = self.penalty * (2.0 + np.tanh(np.nan_to_num(radius[unstable] - 1.0, nan=1e3)))
        if weak.any():
            short = (self.min_damping - damping[weak]) / self.min_damping
            out[weak] = self.penalty * (0.5 + 0.5 * np.clip(short, 0.0, 1.0))
        self.screened += int((~run).sum())
        self.evaluated += len(x)
        return out
