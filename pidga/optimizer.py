"""The optimizer interface every tuner method implements: ask, tell, stop, result, state.

    opt = SomeOptimizer(lower, upper, config, rng=np.random.default_rng(seed))
    while not opt.stop():
        x = opt.ask()                # (m, d) candidates, inside the bounds
        opt.tell(x, cost(x))         # (m,) costs; NaN or inf counts as the worst
    opt.result                       # frozen OptimizerResult

:func:`pidga.tune.tune` and :class:`pidga.run.Run` only use this interface, so another method
(CMA-ES, differential evolution, random search) plugs in without touching them. ``state()``
returns plain JSON-ready data and ``restore(state)`` continues from it exactly, which is what
checkpoints and ``--resume`` rely on.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np


@dataclass(frozen=True)
class OptimizerResult:
    """Outcome of an optimizer run.

    Attributes:
        x: Best candidate ``(d,)``.
        cost: Its cost.
        generations: Generations evaluated (the first, random one counts as 1).
        evaluations: Cost evaluations made.
        converged: Whether it stopped on the stall criterion or the target cost.
        converged_generation: Generation in which the best cost last improved by more than
            the tolerance (the paper's "converged after 82 generations").
        stop_reason: ``"stall"``, ``"target"``, ``"max_generations"``, ``"max_time"`` or
            ``"running"``.
        best: Best cost after each generation ``(G,)``.
        mean: Mean finite cost of each generation's population ``(G,)``.
        worst: Worst finite cost of each generation's population ``(G,)``.
        best_x: Best candidate after each generation ``(G, d)``.
        elapsed: Wall time [s].
    """

    x: np.ndarray
    cost: float
    generations: int
    evaluations: int
    converged: bool
    converged_generation: int
    stop_reason: str
    best: np.ndarray
    mean: np.ndarray
    worst: np.ndarray
    best_x: np.ndarray
    elapsed: float


class Optimizer(Protocol):
    """What a tuning method provides (the GA, :class:`pidga.ga.GeneticAlgorithm`, is one).

    Attributes:
        name: Short name stored in checkpoints (``"ga"``).
        generation: Generations told so far.
        evaluations: Costs told so far.
    """

    name: str
    generation: int
    evaluations: int

    def ask(self) -> np.ndarray:
        """Candidates ``(m, d)`` to evaluate next; asking again before telling repeats them."""
        ...

    def tell(self, x: np.ndarray, costs: np.ndarray) -> None:
        """Costs ``(m,)`` of the candidates returned by the last :meth:`ask`."""
        ...

    def stop(self) -> bool:
        """Whether a stopping criterion holds."""
        ...

    @property
    def best_cost(self) -> float:
        """Best cost told so far (``inf`` before the first :meth:`tell`)."""
        ...

    @property
    def result(self) -> OptimizerResult:
        """The run so far, as a frozen result."""
        ...

    def state(self) -> dict[str, Any]:
        """Everything needed to continue exactly, as plain JSON-ready data."""
        ...

    def restore(self, state: dict[str, Any]) -> None:
        """Continue from :meth:`state`; :class:`pidga.ResumeError` for a malformed state."""
        ...


def minimize(
    cost: Callable[[np.ndarray], np.ndarray],
    optimizer: Optimizer,
    callback: Callable[[Optimizer], object] | None = None,
) -> OptimizerResult:
    """Run ``optimizer`` on ``cost`` (``(m, d)`` candidates to ``(m,)`` costs) until it stops.

    ``callback(optimizer)`` runs after every generation; returning ``True`` stops the run.
    """
    while not optimizer.stop():
        x = optimizer.ask()
        optimizer.tell(x, cost(x))
        if callback is not None and callback(optimizer) is True:
            break
    return optimizer.result
