"""How optimizers compare on one cost: the best-cost trace of each run, and the summary over
seeds (evaluations to come within 1 % and 0.1 % of the best known cost).

Plain data that plots and JSON only read; :mod:`pidga.tuning.compare` runs the methods.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Trace:
    """One run: the best cost after each generation.

    Attributes:
        optimizer: Method name.
        seed: Seed of the run.
        evaluations: Cumulative evaluations after each generation ``(G,)``.
        best: Best cost so far after each generation ``(G,)``.
        x: Best gain vector found ``(3n,)``.
        wall: Wall time of the run [s].
    """

    optimizer: str
    seed: int
    evaluations: np.ndarray
    best: np.ndarray
    x: np.ndarray
    wall: float

    def cost_at(self, budget: int) -> float:
        """Best cost after at most ``budget`` evaluations (``inf`` before the first generation)."""
        done = np.flatnonzero(self.evaluations <= budget)
        return float(self.best[done[-1]]) if done.size else math.inf

    def evaluations_to(self, target: float) -> int | None:
        """Evaluations until the best cost is at or below ``target`` (``None``: never)."""
        hit = np.flatnonzero(self.best <= target)
        return int(self.evaluations[hit[0]]) if hit.size else None


@dataclass(frozen=True)
class Comparison:
    """The traces of several methods over several seeds.

    Attributes:
        traces: Every run.
        reference: The best cost known, against which "within 1 %" is measured.
        reference_source: Which run found it (``"cmaes seed 3"`` or a given label).
        budget: Evaluations each run was given.
    """

    traces: tuple[Trace, ...]
    reference: float
    reference_source: str
    budget: int

    @property
    def optimizers(self) -> list[str]:
        return list(dict.fromkeys(t.optimizer for t in self.traces))

    def of(self, name: str) -> list[Trace]:
        return [t for t in self.traces if t.optimizer == name]

    def evaluations_to(self, name: str, relative: float) -> list[int | None]:
        """Per seed, evaluations to come within ``relative`` (0.01 = 1 %) of the reference."""
        target = self.reference * (1.0 + relative) if self.reference >= 0 else self.reference * (1.0 - relative)
        return [t.evaluations_to(target) for t in self.of(name)]

    def summary(self, budgets: Sequence[int] = ()) -> dict[str, dict[str, Any]]:
        """Per method: median and worst evaluations to 1 % and 0.1 %, median cost at each
        budget, median wall time. A seed that never gets there counts as worse than any."""
        out: dict[str, dict[str, Any]] = {}
        for name in self.optimizers:
            row: dict[str, Any] = {"seeds": len(self.of(name))}
            for label, rel in (("1pct", 0.01), ("0p1pct", 0.001)):
                hits = self.evaluations_to(name, rel)
                ranked = sorted(math.inf if h is None else h for h in hits)
                median = statistics.median(ranked)
                row[f"evals_to_{label}_median"] = None if math.isinf(median) else median
                row[f"evals_to_{label}_worst"] = None if math.isinf(ranked[-1]) else ranked[-1]
                row[f"evals_to_{label}_best"] = None if math.isinf(ranked[0]) else ranked[0]
                row[f"reached_{label}"] = sum(h is not None for h in hits)
            for b in budgets:
                row[f"cost_at_{b}_median"] = statistics.median(t.cost_at(b) for t in self.of(name))
            row["final_cost_median"] = statistics.median(float(t.best[-1]) for t in self.of(name))
            row["wall_median_s"] = statistics.median(t.wall for t in self.of(name))
            out[name] = row
        return out
