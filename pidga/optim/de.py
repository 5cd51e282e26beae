"""Differential evolution (Storn and Price) with an ask/tell interface, in the unit cube.

Each generation makes one trial vector per member of the population: a mutant of three (or,
for ``current-to-best/1``, two) other members, crossed with the member gene by gene
(binomial crossover, at least one gene from the mutant), and keeps the trial where it costs no
more than the member. Genes that leave the box are reflected back or resampled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pidga.exceptions import ConfigError
from pidga.optim.optimizer import Searcher, fail
from pidga.optim.space import UnitSpace, finite_costs
from pidga.optim.stopping import Stopping

STRATEGIES = ("rand1bin", "current-to-best1bin")
BOUND_HANDLING = ("reflect", "resample")


@dataclass(frozen=True)
class DEConfig(Stopping):
    """Settings of differential evolution; stopping options as in :class:`pidga.GAConfig`.

    Attributes:
        population: Members (default 20, the paper GA's population, so budgets compare).
        strategy: ``"rand1bin"`` or ``"current-to-best1bin"``.
        f: Differential weight F in (0, 2].
        cr: Crossover probability CR in [0, 1].
        bounds: ``"reflect"`` or ``"resample"`` genes that leave the box.
        log_scale: Search the gains on a log scale (see :mod:`pidga.optim.space`).
        max_generations, max_evaluations, stall_generations, tolerance, target_cost, max_time:
            Stopping (:class:`pidga.optim.stopping.Stopping`), as for the GA.
    """

    population: int = 20
    strategy: str = "rand1bin"
    f: float = 0.7
    cr: float = 0.9
    bounds: str = "reflect"
    log_scale: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (isinstance(self.population, int) and self.population >= 4):
            raise ConfigError("population", f"differential evolution needs >= 4 members, got {self.population}")
        if self.strategy not in STRATEGIES:
            raise ConfigError("strategy", f"must be one of {', '.join(STRATEGIES)}, got '{self.strategy}'")
        if self.bounds not in BOUND_HANDLING:
            raise ConfigError("bounds", f"must be one of {', '.join(BOUND_HANDLING)}, got '{self.bounds}'")
        if not (math.isfinite(self.f) and 0 < self.f <= 2):
            raise ConfigError("f", f"must be in (0, 2], got {self.f}")
        if not (math.isfinite(self.cr) and 0 <= self.cr <= 1):
            raise ConfigError("cr", f"must be in [0, 1], got {self.cr}")

    def make(self, lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator) -> DifferentialEvolution:
        return DifferentialEvolution(lower, upper, self, rng)


class DifferentialEvolution(Searcher):
    """Ask/tell differential evolution over ``[lower, upper]`` (minimisation)."""

    name = "de"

    def __init__(self, lower: np.ndarray, upper: np.ndarray, config: DEConfig, rng: np.random.Generator) -> None:
        super().__init__(lower, upper, config, rng)
        self.config = config
        self.space = UnitSpace(self.lower, self.upper, config.log_scale)
        self.members: np.ndarray | None = None  # (P, d) in the unit cube
        self.costs: np.ndarray | None = None
        self._pending: np.ndarray | None = None

    def ask(self) -> np.ndarray:
        if self._pending is None:
            self._pending = self._trials()
        return self.space.to_box(self._pending)

    def _trials(self) -> np.ndarray:
        cfg, rng = self.config, self.rng
        d = self.dimension
        if self.members is None:
            return rng.random((cfg.population, d))
        assert self.costs is not None
        p = cfg.population
        others = np.array([rng.choice(np.delete(np.arange(p), i), 3, replace=False) for i in range(p)])
        a, b, c = (self.members[others[:, k]] for k in range(3))
        if cfg.strategy == "rand1bin":
            mutant = a + cfg.f * (b - c)
        else:
            best = self.members[int(np.argmin(self.costs))]
            mutant = self.members + cfg.f * (best - self.members) + cfg.f * (a - b)
        cross = rng.random((p, d)) < cfg.cr
        cross[np.arange(p), rng.integers(0, d, p)] = True
        trial = np.where(cross, mutant, self.members)
        if cfg.bounds == "reflect":
            trial = np.where(trial < 0, -trial, trial)
            trial = np.where(trial > 1, 2 - trial, trial)
            return np.clip(trial, 0.0, 1.0)
        out = (trial < 0) | (trial > 1)
        return np.where(out, rng.random((p, d)), trial)

    def tell(self, x: np.ndarray, costs: np.ndarray) -> None:
        if self._pending is None:
            raise ConfigError("tell", "call ask() before tell()")
        costs = finite_costs(costs)
        if costs.shape != (self._pending.shape[0],):
            raise ConfigError("tell", f"need {self._pending.shape[0]} costs, got {costs.size}")
        trials, self._pending = self._pending, None
        self.evaluations += len(trials)
        if self.members is None:
            self.members, self.costs = trials, costs
        else:
            assert self.costs is not None
            better = costs <= self.costs
            self.members = np.where(better[:, None], trials, self.members)
            self.costs = np.where(better, costs, self.costs)
        i = int(np.argmin(self.costs))
        self._record(self.costs, float(self.costs[i]), self.space.to_box(self.members[i]))

    def state(self) -> dict[str, Any]:
        return {
            **self._record_state(),
            "members": None if self.members is None else self.members.tolist(),
            "costs": None if self.costs is None else self.costs.tolist(),
            "rng": self.rng.bit_generator.state,
        }

    def restore(self, state: dict[str, Any]) -> None:
        st = self._restore_record(state)
        for key in ("members", "costs", "rng"):
            if key not in st:
                raise fail(key, "is missing")
        if st["members"] is None:
            self.members = self.costs = None
        else:
            try:
                members, costs = np.array(st["members"], dtype=float), np.array(st["costs"], dtype=float)
            except (TypeError, ValueError):
                raise fail("members", "must be a table of numbers") from None
            if members.shape != (self.config.population, self.dimension) or costs.shape != (len(members),):
                raise fail("members", f"must be {self.config.population} rows of {self.dimension} with a cost each")
            if not (np.all((members >= 0) & (members <= 1)) and np.all(np.isfinite(costs))):
                raise fail("members", "must lie in the unit cube with finite costs")
            self.members, self.costs = members, costs
        self._restore_rng(st)
        self._pending = None
