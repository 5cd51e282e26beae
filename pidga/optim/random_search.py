"""Random search: uniform or Latin hypercube samples of the gain box, the floor to beat."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pidga.exceptions import ConfigError
from pidga.optim.optimizer import Searcher, fail
from pidga.optim.space import UnitSpace, finite_costs
from pidga.optim.stopping import Stopping

SAMPLINGS = ("uniform", "lhs")


@dataclass(frozen=True)
class RandomConfig(Stopping):
    """Settings of random search; stopping options as in :class:`pidga.GAConfig`.

    Attributes:
        population: Samples per generation (default 20).
        sampling: ``"uniform"`` or ``"lhs"`` (a Latin hypercube per generation).
        log_scale: Sample the gains on a log scale (see :mod:`pidga.optim.space`).
        max_generations, max_evaluations, stall_generations, tolerance, target_cost, max_time:
            Stopping (:class:`pidga.optim.stopping.Stopping`), as for the GA.
    """

    population: int = 20
    sampling: str = "uniform"
    log_scale: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (isinstance(self.population, int) and self.population >= 1):
            raise ConfigError("population", f"must be an integer >= 1, got {self.population}")
        if self.sampling not in SAMPLINGS:
            raise ConfigError("sampling", f"must be one of {', '.join(SAMPLINGS)}, got '{self.sampling}'")

    def make(self, lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator) -> RandomSearch:
        return RandomSearch(lower, upper, self, rng)


class RandomSearch(Searcher):
    """Ask/tell random search over ``[lower, upper]``; reports the best sample so far."""

    name = "random"

    def __init__(self, lower: np.ndarray, upper: np.ndarray, config: RandomConfig, rng: np.random.Generator) -> None:
        super().__init__(lower, upper, config, rng)
        self.config = config
        self.space = UnitSpace(self.lower, self.upper, config.log_scale)
        self._pending: np.ndarray | None = None

    def ask(self) -> np.ndarray:
        if self._pending is None:
            m, d = self.config.population, self.dimension
            if self.config.sampling == "lhs":
                strata = np.argsort(self.rng.random((m, d)), axis=0)
                self._pending = (strata + self.rng.random((m, d))) / m
            else:
                self._pending = self.rng.random((m, d))
        return self.space.to_box(self._pending)

    def tell(self, x: np.ndarray, costs: np.ndarray) -> None:
        if self._pending is None:
            raise ConfigError("tell", "call ask() before tell()")
        costs = finite_costs(costs)
        if costs.shape != (self._pending.shape[0],):
            raise ConfigError("tell", f"need {self._pending.shape[0]} costs, got {costs.size}")
        samples, self._pending = self._pending, None
        self.evaluations += len(samples)
        self._record_best_so_far(costs, self.space.to_box(samples))

    def state(self) -> dict[str, Any]:
        return {**self._record_state(), "rng": self.rng.bit_generator.state}

    def restore(self, state: dict[str, Any]) -> None:
        st = self._restore_record(state)
        if "rng" not in st:
            raise fail("rng", "is missing")
        self._restore_rng(st)
        if not math.isfinite(self.best_cost) and self.generation:
            raise fail("history", "has no finite best cost")
        self._pending = None
