"""A real-coded genetic algorithm with an ask/tell interface (minimisation).

    ga = GeneticAlgorithm(lower, upper, GAConfig(), rng=np.random.default_rng(0))
    while not ga.stop():
        x = ga.ask()                 # (m, d) candidates to evaluate
        ga.tell(x, cost_of(x))       # (m,) costs; NaN or inf counts as the worst
    ga.result                        # frozen GAResult

Generational with elitism: each generation keeps the ``elitism`` best individuals unchanged
(they are not evaluated again: the costs are deterministic) and breeds the rest by selection,
crossover (probability ``crossover_prob`` per pair) and mutation (probability
``mutation_prob`` per child). Every candidate lies inside the bounds. Operators are small
callables; pass an instance to :class:`GAConfig` to choose one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pidga.exceptions import ConfigError, real, whole
from pidga.optim.operators import (
    BlendCrossover,
    Crossover,
    GaussianMutation,
    Mutation,
    PolynomialMutation,
    Rank,
    Roulette,
    SBXCrossover,
    Selection,
    Tournament,
    into_bounds,
)
from pidga.optim.optimizer import OptimizerResult, Searcher, fail, minimize
from pidga.optim.stopping import check_plateau

__all__ = [
    "BlendCrossover",
    "Crossover",
    "GAConfig",
    "GAResult",
    "GaussianMutation",
    "GeneticAlgorithm",
    "Mutation",
    "PolynomialMutation",
    "Rank",
    "Roulette",
    "SBXCrossover",
    "Selection",
    "Tournament",
    "minimize",
]

# --- configuration and result --------------------------------------------------------------


@dataclass(frozen=True)
class GAConfig:
    """Settings of the GA. Defaults are the paper's (section 4.2) where it gives them.

    Attributes:
        population: Individuals per generation (paper: 20).
        max_generations: Generation limit (paper: 1000).
        crossover_prob: Probability that a pair of parents is crossed (paper: 0.6).
        mutation_prob: Probability that a child is mutated (paper: 0.4).
        elitism: Best individuals carried unchanged into the next generation.
        selection: Parent selection operator.
        crossover: Crossover operator.
        mutation: Mutation operator.
        stall_generations: Stop as converged when the best cost has not improved by more than
            ``tolerance`` (relative) for this many generations; 0 disables it.
        tolerance: Relative improvement that counts as progress.
        target_cost: Stop when the best cost is at or below this.
        max_time: Wall-time limit [s].
        max_evaluations: Stop once this many costs have been evaluated.
        plateau_generations, plateau_tolerance: Stop once the last ``plateau_generations``
            generations improved the best cost by less than ``plateau_tolerance`` (relative);
            ``None`` (the default): off for the GA the paper's arm runs and for a robust run,
            :data:`pidga.optim.stopping.PLATEAU` for ``optimizer="auto"`` on a nominal tune of
            any other robot; 0: off.
    """

    population: int = 20
    max_generations: int = 1000
    crossover_prob: float = 0.6
    mutation_prob: float = 0.4
    elitism: int = 2
    selection: Selection = field(default_factory=Tournament)
    crossover: Crossover = field(default_factory=BlendCrossover)
    mutation: Mutation = field(default_factory=PolynomialMutation)
    stall_generations: int = 100
    tolerance: float = 1e-6
    target_cost: float | None = None
    max_time: float | None = None
    max_evaluations: int | None = None
    plateau_generations: int | None = None
    plateau_tolerance: float = 0.005

    def __post_init__(self) -> None:
        whole(self, "population", low=2)
        whole(self, "max_generations", low=1)
        real(self, "crossover_prob", low=0.0, high=1.0)
        real(self, "mutation_prob", low=0.0, high=1.0)
        whole(self, "elitism", low=0, high=self.population - 1)
        whole(self, "stall_generations", low=0)
        real(self, "tolerance", low=0.0)
        real(self, "target_cost", allow_none=True)
        real(self, "max_time", low=0.0, open_low=True, allow_none=True, unit="s")
        whole(self, "max_evaluations", low=1, allow_none=True)
        check_plateau(self)


#: The GA's result is the common optimizer result (see :class:`pidga.optim.optimizer.OptimizerResult`).
GAResult = OptimizerResult


class GeneticAlgorithm(Searcher):
    """Ask/tell real-coded GA over the box ``[lower, upper]`` (minimisation); an
    :class:`~pidga.optim.optimizer.Optimizer`.

    Args:
        lower: Lower bounds ``(d,)``.
        upper: Upper bounds ``(d,)``; ``lower <= upper`` (equal fixes a gene).
        config: Settings.
        rng: Random generator; the same seed gives the same run.
        initial: Individuals ``(k, d)`` placed in the first generation (a warm start from
            known gains, e.g. the user's own); the rest of it is drawn at random as usual.
    """

    name = "ga"

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        config: GAConfig | None = None,
        rng: np.random.Generator | None = None,
        initial: np.ndarray | None = None,
    ) -> None:
        self.config = config or GAConfig()
        super().__init__(lower, upper, self.config, rng)
        self.initial = (
            None if initial is None else _checked_initial(initial, self.config.population, self.lower, self.upper)
        )
        self.population: np.ndarray | None = None  # (N, d) evaluated individuals, best first
        self.costs: np.ndarray | None = None
        self._pending: np.ndarray | None = None

    def ask(self) -> np.ndarray:
        """Candidates to evaluate this generation, ``(m, d)``, inside the bounds."""
        if self._pending is not None:
            return self._pending.copy()
        cfg, rng = self.config, self.rng
        if self.population is None:
            x = rng.uniform(self.lower, self.upper, size=(cfg.population, self.dimension))
            if self.initial is not None:
                x[: len(self.initial)] = self.initial
        else:
            assert self.costs is not None
            m = cfg.population - cfg.elitism
            pairs = (m + 1) // 2
            parents = cfg.selection(self.costs, 2 * pairs, rng)
            a, b = self.population[parents[:pairs]], self.population[parents[pairs:]]
            c1, c2 = cfg.crossover(a, b, self.lower, self.upper, rng)
            cross = rng.random(pairs) < cfg.crossover_prob
            c1 = np.where(cross[:, None], c1, a)
            c2 = np.where(cross[:, None], c2, b)
            x = into_bounds(np.concatenate([c1, c2])[:m], self.lower, self.upper)
            mutate = rng.random(m) < cfg.mutation_prob
            if mutate.any():
                x[mutate] = cfg.mutation(x[mutate], self.lower, self.upper, rng)
            x = into_bounds(x, self.lower, self.upper)
        self._pending = x
        return x.copy()

    def tell(self, x: np.ndarray, costs: np.ndarray) -> None:
        """Give the costs ``(m,)`` of the candidates ``x`` returned by :meth:`ask`."""
        if self._pending is None:
            raise ConfigError("tell", "call ask() before tell()")
        x = np.asarray(x, dtype=float)
        costs = np.asarray(costs, dtype=float).ravel()
        if x.shape != self._pending.shape or not np.array_equal(x, self._pending):
            raise ConfigError("tell", "x must be the array returned by the last ask()")
        if costs.shape != (x.shape[0],):
            raise ConfigError("tell", f"need {x.shape[0]} costs, got {costs.size}")
        costs = np.where(np.isnan(costs) | (costs == -np.inf), np.inf, costs)  # non-finite: the worst
        self._pending = None
        self.evaluations += x.shape[0]
        if self.population is None:
            pop, pc = x, costs
        else:
            assert self.costs is not None
            elite = np.argsort(self.costs, kind="stable")[: self.config.elitism]
            pop = np.concatenate([self.population[elite], x])
            pc = np.concatenate([self.costs[elite], costs])
        order = np.argsort(pc, kind="stable")
        self.population, self.costs = pop[order], pc[order]
        self._record(self.costs, float(self.costs[0]), self.population[0])

    @property
    def best_x(self) -> np.ndarray:
        if self.population is None:
            raise ConfigError("result", "no generation has been evaluated yet")
        return self.population[0].copy()

    # --- checkpoints ---------------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        """Everything needed to continue this run exactly (plain data: lists, numbers, dicts)."""
        return {
            **self._record_state(),
            "population": None if self.population is None else self.population.tolist(),
            "costs": None if self.costs is None else [c if math.isfinite(c) else None for c in self.costs.tolist()],
            "rng": self.rng.bit_generator.state,
        }

    def restore(self, state: dict[str, Any]) -> None:
        """Continue from :meth:`state` (same bounds and config); :class:`ResumeError` names what
        is malformed: a checkpoint is user input."""
        st = self._restore_record(state)
        for key in ("population", "costs", "rng"):
            if key not in st:
                raise fail(key, "is missing")
        self.population, self.costs = _checked_population(
            st["population"], st["costs"], self.config.population, self.config.elitism, self.lower, self.upper
        )
        if (self.population is None) != (self.generation == 0):
            raise fail("population", "does not match the generation count")
        self._restore_rng(st)
        self._pending = None


def _checked_initial(initial: Any, population: int, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Seed individuals ``(k, d)``: finite, inside the bounds, no more than the population."""
    try:
        x = np.atleast_2d(np.array(initial, dtype=float))
    except (TypeError, ValueError):
        raise ConfigError("seed_population", "must be rows of numbers") from None
    if x.ndim != 2 or x.shape[1] != lower.size:
        raise ConfigError("seed_population", f"needs rows of {lower.size} genes, got shape {x.shape}")
    if len(x) > population:
        raise ConfigError("seed_population", f"{len(x)} individuals do not fit a population of {population}")
    if not np.all(np.isfinite(x)):
        raise ConfigError("seed_population", "holds non-finite genes")
    outside = np.argwhere((x < lower) | (x > upper))
    if outside.size:
        i, k = outside[0]
        raise ConfigError(
            "seed_population",
            f"gene {k} of individual {i} is {x[i, k]:g}, outside the bounds [{lower[k]:g}, {upper[k]:g}];"
            " widen --bounds",
        )
    return x


def _checked_population(
    pop: Any, costs: Any, population: int, elitism: int, lower: np.ndarray, upper: np.ndarray
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """A GA state's population and costs, converted and checked (shape, finite, in bounds)."""
    if pop is None:
        return None, None
    d = lower.size
    try:
        x = np.array(pop, dtype=float)
        c = np.array([math.inf if v is None else v for v in costs], dtype=float)
    except (TypeError, ValueError):
        raise fail("population", "must be a table of numbers with a cost per row") from None
    if x.ndim != 2 or x.shape[1] != d or x.shape[0] not in (population, population + elitism) or len(c) != len(x):
        raise fail("population", f"must be {population} rows of {d} genes with a cost each, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise fail("population", "holds non-finite genes")
    if np.any(x < lower - 1e-12 * np.abs(lower)) or np.any(x > upper + 1e-12 * np.abs(upper)):
        raise fail("population", "holds genes outside the gain bounds of this run")
    if np.any(np.isnan(c)):
        raise fail("costs", "holds NaN")
    return x, c
