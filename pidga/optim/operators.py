"""Operators of the real-coded GA: selection, crossover, mutation, and the bound repair.

Each is a small frozen dataclass with a ``__call__``; pass an instance to
:class:`pidga.optim.ga.GAConfig` to choose one. All take the random generator explicitly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from pidga.exceptions import ConfigError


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
        mask = gene_mask(x.shape, self.gene_rate, rng)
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
        mask = gene_mask(x.shape, self.gene_rate, rng)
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


def gene_mask(shape: tuple[int, ...], rate: float | None, rng: np.random.Generator) -> np.ndarray:
    m, d = shape
    p = 1.0 / d if rate is None else rate
    mask = rng.random(shape) < p
    # At least one gene of every mutated child changes.
    none = ~mask.any(axis=1)
    mask[np.flatnonzero(none), rng.integers(0, d, size=int(none.sum()))] = True
    return mask


def into_bounds(x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Reflect at the bounds once, then clip: keeps diversity near a bound, never leaves the box."""
    x = np.where(x < lower, 2 * lower - x, x)
    x = np.where(x > upper, 2 * upper - x, x)
    return np.clip(x, lower, upper)
