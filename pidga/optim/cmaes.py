"""CMA-ES from pycma (the ``cma`` package) behind pidga's ask/tell interface, with IPOP restarts.

pycma searches the unit cube (its own bound handling keeps candidates in ``[0, 1]``), draws
its normal samples from a generator seeded by pidga, never from numpy's global state, and
uses its own population rule (``4 + 3 ln d``) unless told otherwise. When pycma's own
termination criteria fire, or the best has stayed flat over the plateau window while no
generation came near it (:meth:`~pidga.optim.optimizer.Searcher.stuck`), and restarts remain, a
new run starts from a random point with twice the population (IPOP-CMA-ES, Auger and Hansen 2005).

Checkpoints hold no pickled objects: the state is the seed, start point and population of each
run plus every cost told to it. Restoring replays those costs through fresh pycma instances,
which rebuilds the identical internal state (pycma is deterministic given its samples).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

from pidga.exceptions import ConfigError
from pidga.optim.optimizer import Searcher, fail
from pidga.optim.space import UnitSpace, finite_costs
from pidga.optim.stopping import Stopping


@dataclass(frozen=True)
class CMAESConfig(Stopping):
    """Settings of CMA-ES; stopping options as in :class:`pidga.GAConfig`.

    Attributes:
        population: Candidates per generation; ``None``: CMA-ES's rule ``4 + 3 ln d``.
        sigma0: Initial step size in the unit cube (0.3: about a third of each range).
        restarts: IPOP restarts after pycma's own termination, each doubling the population.
        log_scale: Search the gains on a log scale (see :mod:`pidga.optim.space`).
        active: pycma's active covariance update (negative weights on the worst ranks):
            ``True``, ``False``, or ``None`` (the default): on, except when the scenarios are
            raced (:mod:`pidga.tuning.racing`), where only the μ best ranks are exact.
        diagonal: Learn only the covariance's diagonal (separable CMA-ES, pycma's
            ``CMA_diagonal``): ``True``, ``False`` (the full matrix), or ``None`` (the default):
            chosen by :func:`pidga.tune`, diagonal for a nominal tune and full for a robust one
            (measured, docs/optimizers.md); full as a bare optimizer.
        max_generations, max_evaluations, stall_generations, tolerance, target_cost, max_time:
            Stopping (:class:`pidga.optim.stopping.Stopping`), as for the GA.
    """

    population: int | None = None
    sigma0: float = 0.3
    restarts: int = 0
    log_scale: bool = False
    active: bool | None = None
    diagonal: bool | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.population is not None and not (isinstance(self.population, int) and self.population >= 2):
            raise ConfigError("population", f"must be an integer >= 2 or None, got {self.population}")
        if not (math.isfinite(self.sigma0) and 0 < self.sigma0 <= 1):
            raise ConfigError("sigma0", f"must be in (0, 1] (a fraction of each range), got {self.sigma0}")
        if not (isinstance(self.restarts, int) and self.restarts >= 0):
            raise ConfigError("restarts", f"must be an integer >= 0, got {self.restarts}")
        if self.active not in (None, True, False):
            raise ConfigError("active", f"must be True, False or None, got {self.active!r}")
        if self.diagonal not in (None, True, False):
            raise ConfigError("diagonal", f"must be True, False or None, got {self.diagonal!r}")

    def make(self, lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator) -> CMAES:
        return CMAES(lower, upper, self, rng)


def default_population(dimension: int) -> int:
    """CMA-ES's own population rule, ``4 + 3 ln d``."""
    return 4 + int(3 * math.log(dimension))


def _cma() -> Any:
    """pycma, imported without ``scipy.stats`` when nothing has imported it yet: pycma reaches
    for it only for a Kendall tau in its surrogate models, which it computes itself without
    scipy, and scipy.stats alone costs a second of every run's start-up. Once imported,
    ``scipy.stats`` imports as usual for everyone."""
    if "cma" not in sys.modules and "scipy.stats" not in sys.modules:
        sys.modules["scipy.stats"] = None  # type: ignore[assignment]  # ImportError inside pycma
        try:
            return _import_cma()
        finally:
            if sys.modules.get("scipy.stats", 0) is None:
                del sys.modules["scipy.stats"]
    return _import_cma()


def _import_cma() -> Any:
    try:
        import cma
    except ImportError:
        raise ConfigError("optimizer", "CMA-ES needs pycma: pip install cma") from None
    return cma


class CMAES(Searcher):
    """Ask/tell CMA-ES over ``[lower, upper]``; reports the best candidate of all runs."""

    name = "cmaes"

    def __init__(self, lower: np.ndarray, upper: np.ndarray, config: CMAESConfig, rng: np.random.Generator) -> None:
        super().__init__(lower, upper, config, rng)
        self.config = config
        self.space = UnitSpace(self.lower, self.upper, config.log_scale)
        d = self.dimension
        self.base_population = config.population or default_population(d)
        self.runs: list[dict[str, Any]] = []
        self._pending: np.ndarray | None = None
        self._es = self._new_run()

    def _new_run(self) -> Any:
        run = {
            "seed": int(self.rng.integers(0, 2**62)),
            "x0": self.rng.random(self.dimension).tolist(),
            "population": self.base_population * 2 ** len(self.runs),
            "costs": [],
        }
        self.runs.append(run)
        return self._es_for(run)

    def _es_for(self, run: dict[str, Any]) -> Any:
        cma = _cma()
        normal = np.random.default_rng(run["seed"])
        opts = {
            "bounds": [0.0, 1.0],
            "seed": np.nan,  # leave numpy's global random state alone
            "randn": lambda *shape: normal.standard_normal(shape),
            "popsize": run["population"],
            "verbose": -9,
            "CMA_active": self.config.active is not False,
            "CMA_diagonal": bool(self.config.diagonal),
        }
        return cma.CMAEvolutionStrategy(run["x0"], self.config.sigma0, opts)

    @property
    def selected(self) -> int:
        """μ: how many of the next batch's best candidates the update weighs by rank (the others
        only count with the active update)."""
        return int(self._es.sp.weights.mu)

    def ask(self) -> np.ndarray:
        if self._pending is None:
            self._pending = np.array(self._es.ask(), dtype=float)
        return self.space.to_box(self._pending)

    def tell(self, x: np.ndarray, costs: np.ndarray) -> None:
        if self._pending is None:
            raise ConfigError("tell", "call ask() before tell()")
        costs = finite_costs(costs)
        if costs.shape != (self._pending.shape[0],):
            raise ConfigError("tell", f"need {self._pending.shape[0]} costs, got {costs.size}")
        samples, self._pending = self._pending, None
        self._es.tell(list(samples), costs.tolist())
        self.runs[-1]["costs"].append(costs.tolist())
        self.evaluations += len(samples)
        self._record_best_so_far(costs, self.space.to_box(samples))
        # pycma's own termination, or flat without having gathered at the best (a lucky point
        # amid a population that misses the constraints): a new run, if restarts remain.
        if (self._es.stop() or self.stuck()) and len(self.runs) <= self.config.restarts:
            self._es = self._new_run()
            self._since = self._last_improvement = self.generation  # the new run's own windows

    def _own_stop(self) -> str | None:
        return "converged" if self._es.stop() else None

    def state(self) -> dict[str, Any]:
        return {**self._record_state(), "runs": self.runs, "rng": self.rng.bit_generator.state}

    def restore(self, state: dict[str, Any]) -> None:
        st = self._restore_record(state)
        for key in ("runs", "rng"):
            if key not in st:
                raise fail(key, "is missing")
        runs = st["runs"]
        if not isinstance(runs, list) or not runs or len(runs) > self.config.restarts + 1:
            raise fail("runs", f"must list 1 to {self.config.restarts + 1} CMA-ES runs")
        told = 0
        try:
            for run in runs:
                es = self._es_for(run)
                for costs in run["costs"]:
                    es.tell(es.ask(), [float(c) for c in costs])
                    told += len(costs)
        except (KeyError, TypeError, ValueError) as exc:
            raise fail("runs", f"cannot be replayed ({exc})") from None
        if told != self.evaluations:
            raise fail("runs", f"hold {told} costs but the run made {self.evaluations} evaluations")
        self.runs, self._es = runs, es
        self._since = self.generation - len(runs[-1]["costs"])
        self._restore_rng(st)
        self._pending = None
