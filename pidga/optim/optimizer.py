"""The optimizer interface every tuner method implements: ask, tell, stop, result, state.

    opt = SomeOptimizer(lower, upper, config, rng=np.random.default_rng(seed))
    while not opt.stop():
        x = opt.ask()                # (m, d) candidates, inside the bounds
        opt.tell(x, cost(x))         # (m,) costs; NaN or inf counts as the worst
    opt.result                       # frozen OptimizerResult

:func:`pidga.tuning.tune.tune` and :class:`pidga.tuning.run.Run` only use this interface, so another method
(CMA-ES, differential evolution, random search) plugs in without touching them. ``state()``
returns plain JSON-ready data and ``restore(state)`` continues from it exactly, which is what
checkpoints and ``--resume`` rely on.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from pidga.exceptions import ConfigError, ResumeError
from pidga.optim.stopping import GATHERED, PLATEAU, improvement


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
        stop_reason: ``"stall"``, ``"plateau"``, ``"target"``, ``"max_generations"``,
            ``"max_time"`` or ``"running"``.
        best: Best cost after each generation ``(G,)``.
        mean: Mean finite cost of each generation's population ``(G,)``.
        worst: Worst finite cost of each generation's population ``(G,)``.
        best_x: Best candidate after each generation ``(G, d)``.
        elapsed: Wall time [s].
        window: Generations :attr:`improvement` looks back over (the plateau rule's).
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
    window: int = PLATEAU[0]

    @property
    def improvement(self) -> float | None:
        """Relative improvement of the best cost over the last ``window`` generations."""
        return improvement(self.best, self.window)


class Optimizer(Protocol):
    """What a tuning method provides (the GA, :class:`pidga.optim.ga.GeneticAlgorithm`, is one).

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


class Searcher:
    """The bookkeeping every optimizer shares: bounds, counts, history, progress, stopping.

    A subclass calls :meth:`_record` once per generation with its population's costs and the
    best candidate it reports, and adds its own state to :meth:`_record_state`. Stopping
    criteria (``stopping`` has the fields of :class:`pidga.optim.ga.GAConfig`'s stopping options):
    the target cost, a stall of ``stall_generations`` without a relative improvement of
    ``tolerance``, ``max_generations``, ``max_evaluations`` and ``max_time``.
    """

    name = "searcher"

    def __init__(self, lower: np.ndarray, upper: np.ndarray, stopping: Any, rng: np.random.Generator | None) -> None:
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
        self.stopping = stopping
        self.rng = rng if rng is not None else np.random.default_rng()
        self.generation = 0
        self.evaluations = 0
        self._history: dict[str, list[Any]] = {"best": [], "mean": [], "worst": [], "best_x": []}
        self._last_improvement = 0
        self._reference_cost = math.inf
        self._best_cost = math.inf
        self._best_x: np.ndarray | None = None
        self._start = time.monotonic()
        self._elapsed_before = 0.0
        #: Each generation's lowest cost, and the generation the method's current run began at
        #: (an IPOP restart moves it): the plateau rule judges the current run by its own best.
        self._lows: list[float] = []
        self._since = 0

    @property
    def dimension(self) -> int:
        return int(self.lower.size)

    @property
    def best_cost(self) -> float:
        """Best cost reported so far (``inf`` before the first generation)."""
        return self._best_cost

    def _record(self, costs: np.ndarray, best_cost: float, best_x: np.ndarray) -> None:
        """A generation is done: its population's ``costs`` and the best candidate to report."""
        self.generation += 1
        self._best_cost, self._best_x = float(best_cost), np.array(best_x, dtype=float)
        finite = costs[np.isfinite(costs)]
        self._lows.append(float(finite.min()) if finite.size else math.inf)
        self._history["best"].append(self._best_cost)
        self._history["mean"].append(float(finite.mean()) if finite.size else math.inf)
        self._history["worst"].append(float(finite.max()) if finite.size else math.inf)
        self._history["best_x"].append(self._best_x.copy())
        ref, tol = self._reference_cost, self.stopping.tolerance
        if self._best_cost < ref - tol * max(abs(ref), 1e-300) or (not math.isfinite(ref) and math.isfinite(best_cost)):
            self._reference_cost = self._best_cost
            self._last_improvement = self.generation

    @property
    def window(self) -> int:
        """The generations the progress line and ``results.json`` report the improvement over:
        the plateau rule's, else :data:`PLATEAU`'s."""
        return int(getattr(self.stopping, "plateau_generations", None) or PLATEAU[0])

    def improvement(self) -> float | None:
        """Relative improvement of the best cost over the last :attr:`window` generations
        (:func:`improvement`)."""
        return improvement(self._history["best"], self.window)

    def _record_best_so_far(self, costs: np.ndarray, candidates: np.ndarray) -> None:
        """:meth:`_record` a generation that reports the best candidate of the whole run so far
        (for methods that keep no elite in their population)."""
        i = int(np.argmin(costs))
        if costs[i] < self._best_cost or self._best_x is None:
            self._record(costs, float(costs[i]), candidates[i])
        else:
            self._record(costs, self._best_cost, self._best_x)

    def _elapsed(self) -> float:
        return self._elapsed_before + (time.monotonic() - self._start)

    def _run_best(self) -> np.ndarray:
        """The best cost of the method's current run after each of its generations."""
        return np.minimum.accumulate(np.asarray(self._lows[self._since :], dtype=float))

    def _flat(self) -> bool:
        """The current run has lasted the plateau rule's window and its best improved by less
        than ``plateau_tolerance`` over it."""
        cfg = self.stopping
        window = getattr(cfg, "plateau_generations", None) or 0
        if not window or self.generation - self._since <= window:
            return False
        gained = improvement(self._run_best(), window)
        return gained is not None and gained < cfg.plateau_tolerance

    def gathered(self) -> bool:
        """Whether the last generation sampled at its run's best (its lowest cost within
        :data:`~pidga.optim.stopping.GATHERED` of it): a best no generation comes near is a
        lucky point the search has not converged on, not a plateau."""
        if self.generation <= self._since:
            return False
        best = float(self._run_best()[-1])
        return math.isfinite(best) and self._lows[-1] <= best + GATHERED * abs(best)

    def stuck(self) -> bool:
        """Flat but not gathered: a method with restarts left starts a new run (CMA-ES)."""
        return self._flat() and not self.gathered()

    def _own_stop(self) -> str | None:
        """A method's own reason to stop (e.g. CMA-ES's termination without restarts left)."""
        return None

    def stop_reason(self) -> str | None:
        """Why the run should stop now, or ``None`` to go on."""
        cfg = self.stopping
        if self.generation == 0:
            return None
        if cfg.target_cost is not None and self._best_cost <= cfg.target_cost:
            return "target"
        if cfg.stall_generations and self.generation - self._last_improvement >= cfg.stall_generations:
            return "stall"
        if self._flat() and self.gathered():
            return "plateau"
        if self.generation >= cfg.max_generations:
            return "max_generations"
        max_evaluations = getattr(cfg, "max_evaluations", None)
        if max_evaluations is not None and self.evaluations >= max_evaluations:
            return "max_evaluations"
        if cfg.max_time is not None and self._elapsed() >= cfg.max_time:
            return "max_time"
        return self._own_stop()

    def stop(self) -> bool:
        """Whether any stopping criterion holds."""
        return self.stop_reason() is not None

    @property
    def result(self) -> OptimizerResult:
        """The run so far, as a frozen result."""
        if self._best_x is None:
            raise ConfigError("result", "no generation has been evaluated yet")
        reason = self.stop_reason() or "running"
        h = self._history
        return OptimizerResult(
            x=self._best_x.copy(),
            cost=self._best_cost,
            generations=self.generation,
            evaluations=self.evaluations,
            converged=reason in ("stall", "target", "converged", "plateau"),
            converged_generation=self._last_improvement,
            stop_reason=reason,
            best=np.array(h["best"]),
            mean=np.array(h["mean"]),
            worst=np.array(h["worst"]),
            best_x=np.array(h["best_x"]),
            elapsed=self._elapsed(),
            window=self.window,
        )

    def _record_state(self) -> dict[str, Any]:
        """The shared part of :meth:`state` (plain data)."""
        return {
            "generation": self.generation,
            "evaluations": self.evaluations,
            "history": {k: [np.asarray(v).tolist() for v in vals] for k, vals in self._history.items()},
            "last_improvement": self._last_improvement,
            "reference_cost": self._reference_cost if math.isfinite(self._reference_cost) else None,
            "elapsed": self._elapsed(),
            "lows": [v if math.isfinite(v) else None for v in self._lows],
        }

    def _restore_rng(self, state: dict[str, Any]) -> None:
        """Set the random generator from a state's ``rng`` (a :class:`ResumeError` if malformed)."""
        if "rng" not in state:
            raise fail("rng", "is missing")
        try:
            self.rng.bit_generator.state = state["rng"]
        except (TypeError, ValueError, KeyError) as exc:
            raise ResumeError(f"checkpoint: 'rng' is not a random generator state ({exc})") from None

    def _restore_record(self, state: Any) -> dict[str, Any]:
        """Check and restore the shared part of a state; returns the state for the rest."""
        st = checked_record(state, self.dimension)
        self.generation, self.evaluations = st["generation"], st["evaluations"]
        self._history = st["history"]
        self._last_improvement, self._reference_cost = st["last_improvement"], st["reference_cost"]
        self._elapsed_before, self._start = st["elapsed"], time.monotonic()
        if self.generation:
            self._best_cost = float(self._history["best"][-1])
            self._best_x = np.asarray(self._history["best_x"][-1], dtype=float)
        # A checkpoint of an older pidga has no lows: its bests stand in for them.
        self._lows = st["lows"] if st["lows"] is not None else list(self._history["best"])
        return dict(state)


RECORD_KEYS = ("generation", "evaluations", "history", "last_improvement", "reference_cost", "elapsed")


def fail(field: str, problem: str) -> ResumeError:
    """A :class:`ResumeError` naming a malformed field of a checkpoint's optimizer state."""
    return ResumeError(f"checkpoint: '{field}' {problem}")


def whole(state: dict[str, Any], field: str) -> int:
    value = state[field]
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise fail(field, f"must be a whole number >= 0, got {value!r}")
    return value


def number(state: dict[str, Any], field: str, allow_none: bool = False) -> float:
    value = state[field]
    if value is None and allow_none:
        return math.inf
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise fail(field, f"must be a finite number, got {value!r}")
    return float(value)


def _lows(value: Any, generations: int) -> list[float] | None:
    """A state's ``lows`` (each generation's lowest cost, ``None`` for infinite), or ``None``
    for a checkpoint without them."""
    if value is None:
        return None
    ok = isinstance(value, list) and len(value) == generations
    if not ok or not all(v is None or (type(v) in (int, float) and math.isfinite(v)) for v in value):
        raise fail("lows", f"must list one finite cost or null per generation ({generations})")
    return [math.inf if v is None else float(v) for v in value]


def checked_record(state: Any, dimension: int) -> dict[str, Any]:
    """The shared fields of an optimizer state, converted and checked."""
    if not isinstance(state, dict):
        raise fail("optimizer state", f"must be an object, got {type(state).__name__}")
    missing = [k for k in RECORD_KEYS if k not in state]
    if missing:
        raise fail(missing[0], "is missing")
    out: dict[str, Any] = {
        "generation": whole(state, "generation"),
        "evaluations": whole(state, "evaluations"),
        "last_improvement": whole(state, "last_improvement"),
        "reference_cost": number(state, "reference_cost", allow_none=True),
        "elapsed": number(state, "elapsed"),
        "lows": _lows(state.get("lows"), whole(state, "generation")),
    }
    hist = state["history"]
    if not isinstance(hist, dict) or set(hist) != {"best", "mean", "worst", "best_x"}:
        raise fail("history", "must hold best, mean, worst and best_x")
    lengths = {len(v) if isinstance(v, list) else -1 for v in hist.values()}
    if lengths != {out["generation"]}:
        raise fail("history", f"must have one entry per generation ({out['generation']})")
    try:
        best_x = [np.asarray(v, dtype=float) for v in hist["best_x"]]
        columns = {k: [math.inf if v is None else float(v) for v in hist[k]] for k in ("best", "mean", "worst")}
    except (TypeError, ValueError):
        raise fail("history", "must hold numbers") from None
    if any(x.shape != (dimension,) for x in best_x):
        raise fail("history", f"best_x must hold {dimension} genes per generation")
    out["history"] = {**columns, "best_x": best_x}
    if out["last_improvement"] > out["generation"]:
        raise fail("last_improvement", "is after the last generation")
    return out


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
