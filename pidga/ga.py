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
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from .exceptions import ConfigError

# --- operators -------------------------------------------------------------------------------


class Selection(Protocol):
    def __call__(self, costs: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
        """Indices ``(count,)`` of the parents chosen from a population with these costs."""
        ...


class Crossover(Protocol):
    def __call__(
        self, a: np.ndarray, b: np.ndarray, lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        """Two children ``(m, d)`` each from parent rows ``a`` and ``b``."""
        ...


class Mutation(Protocol):
    def __call__(self, x: np.ndarray, lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Mutated copies of the rows of ``x``."""
        ...


@dataclass(frozen=True)
class Tournament:
    """Tournament selection: the best of ``size`` individuals drawn at random, with replacement."""

    size: int = 3

    def __post_init__(self) -> None:
        if self.size < 1:
            raise ConfigError("tournament.size", f"must be >= 1, got {self.size}")

    def __call__(self, costs: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
        entrants = rng.integers(0, costs.size, size=(count, self.size))
        return entrants[np.arange(count), np.argmin(costs[entrants], axis=1)]


@dataclass(frozen=True)
class Rank:
    """Linear ranking selection: probability falls linearly with rank; ``pressure`` in [1, 2]."""

    pressure: float = 1.7

    def __post_init__(self) -> None:
        if not 1.0 <= self.pressure <= 2.0:
            raise ConfigError("rank.pressure", f"must be in [1, 2], got {self.pressure}")

    def __call__(self, costs: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
        m = costs.size
        order = np.argsort(costs, kind="stable")
        if m == 1:
            return np.zeros(count, dtype=int)
        ranks = np.arange(m)
        p = (self.pressure - 2 * (self.pressure - 1) * ranks / (m - 1)) / m
        return order[rng.choice(m, size=count, p=p / p.sum())]


@dataclass(frozen=True)
class Roulette:
    """Fitness-proportional selection on ``worst - cost`` (the worst gets a small share)."""

    def __call__(self, costs: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
        finite = np.isfinite(costs)
        if not finite.any():
            return rng.integers(0, costs.size, size=count)
        worst = costs[finite].max()
        best = costs[finite].min()
        span = max(worst - best, 1e-12 * max(1.0, abs(worst)))
        w = np.where(finite, (worst - costs) + 0.05 * span, 0.0)
        return rng.choice(costs.size, size=count, p=w / w.sum())


@dataclass(frozen=True)
class BlendCrossover:
    """BLX-alpha: each child gene uniform on the parents' interval widened by ``alpha`` each side."""

    alpha: float = 0.5

    def __post_init__(self) -> None:
        if not (math.isfinite(self.alpha) and self.alpha >= 0):
            raise ConfigError("blend.alpha", f"must be >= 0, got {self.alpha}")

    def __call__(
        self, a: np.ndarray, b: np.ndarray, lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        span = hi - lo
        lo, hi = lo - self.alpha * span, hi + self.alpha * span
        return rng.uniform(lo, hi), rng.uniform(lo, hi)


@dataclass(frozen=True)
class SBXCrossover:
    """Simulated binary crossover (Deb and Agrawal) with distribution index ``eta``."""

    eta: float = 15.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.eta) and self.eta >= 0):
            raise ConfigError("sbx.eta", f"must be >= 0, got {self.eta}")

    def __call__(
        self, a: np.ndarray, b: np.ndarray, lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        u = rng.random(a.shape)
        beta = np.where(u <= 0.5, (2 * u) ** (1 / (self.eta + 1)), (1 / (2 * (1 - u))) ** (1 / (self.eta + 1)))
        mean, half = 0.5 * (a + b), 0.5 * (b - a)
        return mean - beta * half, mean + beta * half


@dataclass(frozen=True)
class GaussianMutation:
    """Add N(0, (scale * (upper - lower))^2) to each gene of a mutated child with probability
    ``gene_rate`` (default ``1/d``, at least one gene)."""

    scale: float = 0.1
    gene_rate: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.scale) and self.scale > 0):
            raise ConfigError("gaussian.scale", f"must be > 0, got {self.scale}")

    def __call__(self, x: np.ndarray, lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        mask = _gene_mask(x.shape, self.gene_rate, rng)
        return x + mask * rng.normal(0.0, 1.0, x.shape) * (self.scale * (upper - lower))


@dataclass(frozen=True)
class PolynomialMutation:
    """Deb's polynomial mutation with distribution index ``eta``, bounded by construction."""

    eta: float = 20.0
    gene_rate: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.eta) and self.eta >= 0):
            raise ConfigError("polynomial.eta", f"must be >= 0, got {self.eta}")

    def __call__(self, x: np.ndarray, lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        mask = _gene_mask(x.shape, self.gene_rate, rng)
        span = np.where(upper > lower, upper - lower, 1.0)
        d1 = np.clip((x - lower) / span, 0.0, 1.0)
        d2 = np.clip((upper - x) / span, 0.0, 1.0)
        u = rng.random(x.shape)
        p = 1.0 / (self.eta + 1.0)
        low_u = u < 0.5
        # Evaluate each branch only where it applies: the other one's base can be negative.
        base = np.where(
            low_u,
            2 * u + (1 - 2 * u) * (1 - d1) ** (self.eta + 1),
            2 * (1 - u) + 2 * (u - 0.5) * (1 - d2) ** (self.eta + 1),
        )
        root = np.maximum(base, 0.0) ** p
        delta = np.where(low_u, root - 1.0, 1.0 - root)
        return x + mask * delta * span


def _gene_mask(shape: tuple[int, ...], rate: float | None, rng: np.random.Generator) -> np.ndarray:
    m, d = shape
    p = 1.0 / d if rate is None else rate
    mask = rng.random(shape) < p
    # At least one gene of every mutated child changes.
    none = ~mask.any(axis=1)
    mask[np.flatnonzero(none), rng.integers(0, d, size=int(none.sum()))] = True
    return mask


def _into_bounds(x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Reflect at the bounds once, then clip: keeps diversity near a bound, never leaves the box."""
    x = np.where(x < lower, 2 * lower - x, x)
    x = np.where(x > upper, 2 * upper - x, x)
    return np.clip(x, lower, upper)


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

    def __post_init__(self) -> None:
        if not (isinstance(self.population, int) and self.population >= 2):
            raise ConfigError("population", f"must be an integer >= 2, got {self.population}")
        if not (isinstance(self.max_generations, int) and self.max_generations >= 1):
            raise ConfigError("generations", f"must be an integer >= 1, got {self.max_generations}")
        for name in ("crossover_prob", "mutation_prob"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and 0.0 <= value <= 1.0):
                raise ConfigError(name, f"must be a probability in [0, 1], got {value}")
        if not (isinstance(self.elitism, int) and 0 <= self.elitism < self.population):
            raise ConfigError("elitism", f"must be an integer in [0, population), got {self.elitism}")
        if not (isinstance(self.stall_generations, int) and self.stall_generations >= 0):
            raise ConfigError("stall_generations", f"must be an integer >= 0, got {self.stall_generations}")
        if not (math.isfinite(self.tolerance) and self.tolerance >= 0):
            raise ConfigError("tolerance", f"must be >= 0, got {self.tolerance}")
        if self.max_time is not None and not self.max_time > 0:
            raise ConfigError("max_time", f"must be > 0 [s], got {self.max_time}")


@dataclass(frozen=True)
class GAResult:
    """Outcome of a GA run.

    Attributes:
        x: Best candidate ``(d,)``.
        cost: Its cost.
        generations: Generations evaluated (the first, random one counts as 1).
        evaluations: Cost evaluations made.
        converged: Whether it stopped on the stall criterion or the target cost.
        converged_generation: Generation in which the best cost last improved by more than
            the tolerance (the paper's "converged after 82 generations").
        stop_reason: ``"stall"``, ``"target"``, ``"max_generations"`` or ``"max_time"``.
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


class GeneticAlgorithm:
    """Ask/tell real-coded GA over the box ``[lower, upper]`` (minimisation).

    Args:
        lower: Lower bounds ``(d,)``.
        upper: Upper bounds ``(d,)``; ``lower <= upper`` (equal fixes a gene).
        config: Settings.
        rng: Random generator; the same seed gives the same run.
    """

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        config: GAConfig | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.lower = np.asarray(lower, dtype=float).ravel()
        self.upper = np.asarray(upper, dtype=float).ravel()
        if self.lower.shape != self.upper.shape or self.lower.size == 0:
            raise ConfigError(
                "bounds", f"lower and upper need the same non-zero length, got {self.lower.size}, {self.upper.size}"
            )
        if not (np.all(np.isfinite(self.lower)) and np.all(np.isfinite(self.upper))):
            raise ConfigError("bounds", "must be finite numbers")
        bad = np.flatnonzero(self.lower > self.upper)
        if bad.size:
            i = int(bad[0])
            raise ConfigError("bounds", f"gene {i}: low {self.lower[i]:g} > high {self.upper[i]:g}")
        self.config = config or GAConfig()
        self.rng = rng if rng is not None else np.random.default_rng()
        self.population: np.ndarray | None = None  # (N, d) evaluated individuals
        self.costs: np.ndarray | None = None
        self.generation = 0
        self.evaluations = 0
        self._pending: np.ndarray | None = None
        self._history: dict[str, list[Any]] = {"best": [], "mean": [], "worst": [], "best_x": []}
        self._last_improvement = 0
        self._reference_cost = math.inf
        self._start = time.monotonic()
        self._elapsed_before = 0.0

    @property
    def dimension(self) -> int:
        return int(self.lower.size)

    def ask(self) -> np.ndarray:
        """Candidates to evaluate this generation, ``(m, d)``, inside the bounds."""
        if self._pending is not None:
            return self._pending.copy()
        cfg, rng = self.config, self.rng
        if self.population is None:
            x = rng.uniform(self.lower, self.upper, size=(cfg.population, self.dimension))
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
            x = _into_bounds(np.concatenate([c1, c2])[:m], self.lower, self.upper)
            mutate = rng.random(m) < cfg.mutation_prob
            if mutate.any():
                x[mutate] = cfg.mutation(x[mutate], self.lower, self.upper, rng)
            x = _into_bounds(x, self.lower, self.upper)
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
        costs = np.where(np.isnan(costs), np.inf, costs)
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
        self.generation += 1
        best = float(self.costs[0])
        finite = self.costs[np.isfinite(self.costs)]
        self._history["best"].append(best)
        self._history["mean"].append(float(finite.mean()) if finite.size else math.inf)
        self._history["worst"].append(float(finite.max()) if finite.size else math.inf)
        self._history["best_x"].append(self.population[0].copy())
        if best < self._reference_cost - self.config.tolerance * max(abs(self._reference_cost), 1e-300) or (
            not math.isfinite(self._reference_cost) and math.isfinite(best)
        ):
            self._reference_cost = best
            self._last_improvement = self.generation

    def _elapsed(self) -> float:
        return self._elapsed_before + (time.monotonic() - self._start)

    def stop_reason(self) -> str | None:
        """Why the run should stop now, or ``None`` to go on."""
        cfg = self.config
        if self.costs is None:
            return None
        if cfg.target_cost is not None and self.costs[0] <= cfg.target_cost:
            return "target"
        if cfg.stall_generations and self.generation - self._last_improvement >= cfg.stall_generations:
            return "stall"
        if self.generation >= cfg.max_generations:
            return "max_generations"
        if cfg.max_time is not None and self._elapsed() >= cfg.max_time:
            return "max_time"
        return None

    def stop(self) -> bool:
        """Whether any stopping criterion holds."""
        return self.stop_reason() is not None

    @property
    def best_x(self) -> np.ndarray:
        if self.population is None:
            raise ConfigError("result", "no generation has been evaluated yet")
        return self.population[0].copy()

    @property
    def result(self) -> GAResult:
        """The run so far, as a frozen result."""
        if self.population is None or self.costs is None:
            raise ConfigError("result", "no generation has been evaluated yet")
        reason = self.stop_reason() or "running"
        h = self._history
        return GAResult(
            x=self.population[0].copy(),
            cost=float(self.costs[0]),
            generations=self.generation,
            evaluations=self.evaluations,
            converged=reason in ("stall", "target"),
            converged_generation=self._last_improvement,
            stop_reason=reason,
            best=np.array(h["best"]),
            mean=np.array(h["mean"]),
            worst=np.array(h["worst"]),
            best_x=np.array(h["best_x"]),
            elapsed=self._elapsed(),
        )

    # --- checkpoints ---------------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        """Everything needed to continue this run exactly (plain data: lists, numbers, dicts)."""
        return {
            "generation": self.generation,
            "evaluations": self.evaluations,
            "population": None if self.population is None else self.population.tolist(),
            "costs": None if self.costs is None else [c if math.isfinite(c) else None for c in self.costs.tolist()],
            "rng": self.rng.bit_generator.state,
            "history": {k: [np.asarray(v).tolist() for v in vals] for k, vals in self._history.items()},
            "last_improvement": self._last_improvement,
            "reference_cost": self._reference_cost if math.isfinite(self._reference_cost) else None,
            "elapsed": self._elapsed(),
        }

    def restore(self, state: dict[str, Any]) -> None:
        """Continue from :meth:`state` (same bounds and config assumed)."""
        self.generation = int(state["generation"])
        self.evaluations = int(state["evaluations"])
        if state["population"] is not None:
            self.population = np.array(state["population"], dtype=float)
            self.costs = np.array([math.inf if c is None else c for c in state["costs"]], dtype=float)
        self.rng.bit_generator.state = state["rng"]
        self._history = {
            k: [np.asarray(v) if k == "best_x" else v for v in vals] for k, vals in state["history"].items()
        }
        self._last_improvement = int(state["last_improvement"])
        ref = state["reference_cost"]
        self._reference_cost = math.inf if ref is None else float(ref)
        self._elapsed_before = float(state["elapsed"])
        self._start = time.monotonic()
        self._pending = None


def minimize(
    cost: Callable[[np.ndarray], np.ndarray],
    ga: GeneticAlgorithm,
    callback: Callable[[GeneticAlgorithm], object] | None = None,
) -> GAResult:
    """Run ``ga`` on ``cost`` (which maps ``(m, d)`` candidates to ``(m,)`` costs) until it stops.

    ``callback(ga)`` runs after every generation; returning ``True`` stops the run.
    """
    while not ga.stop():
        x = ga.ask()
        ga.tell(x, cost(x))
        if callback is not None and callback(ga) is True:
            break
    return ga.result
