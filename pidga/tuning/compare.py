"""Optimizers side by side on one robot and task: the same objective, budget and seeds.

Every method evaluates its candidates as one batched simulation per generation (the same
:func:`pidga.tuning.tune.make_cost`), so the comparison counts evaluations fairly. A
:class:`~pidga.optim.comparison.Trace` is one run's best cost after each generation; a
:class:`~pidga.optim.comparison.Comparison` holds the traces of every method and seed and
answers the questions a user asks: how many evaluations to come within 1 % (or 0.1 %) of the
best cost known, and what cost each method reaches on a given budget.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import replace
from typing import Any

import numpy as np

from pidga.exceptions import ConfigError
from pidga.model.robot import Robot
from pidga.optim.comparison import Comparison, Trace
from pidga.sim.task import Task
from pidga.tuning.config import TuneConfig
from pidga.tuning.tune import make_cost, new_optimizer

__all__ = ["Comparison", "Trace", "compare", "run_trace"]


def run_trace(
    robot: Robot,
    task: Task,
    config: TuneConfig,
    optimizer: Any,
    seed: int,
    budget: int,
    executor: Executor | None = None,
) -> Trace:
    """Run one method (``optimizer``: its settings, ``None`` for the GA of ``config``) for
    ``budget`` evaluations with ``seed``."""
    cfg = replace(config, optimizer=optimizer, seed=seed)
    opt = new_optimizer(cfg)
    cost = make_cost(robot, task, cfg, executor)
    evals, best = [], []
    start = time.perf_counter()
    while opt.evaluations < budget and not opt.stop():
        x = opt.ask()
        opt.tell(x, cost(x))
        evals.append(opt.evaluations)
        best.append(opt.best_cost)
    wall = time.perf_counter() - start
    return Trace(opt.name, seed, np.array(evals), np.minimum.accumulate(np.array(best)), opt.result.x, wall)


def compare(
    robot: Robot,
    task: Task,
    config: TuneConfig,
    optimizers: Mapping[str, Any],
    seeds: Sequence[int],
    budget: int,
    executor: Executor | None = None,
    reference: tuple[float, str] | None = None,
    progress: Callable[[Trace], object] | None = None,
) -> Comparison:
    """Run every method of ``optimizers`` (name -> settings) with every seed for ``budget``
    evaluations. The reference cost is the best any run found, or ``reference`` if better."""
    if budget < 1 or not seeds or not optimizers:
        raise ConfigError("compare", "needs at least one optimizer, one seed and a budget >= 1")
    traces = []
    for name, settings in optimizers.items():
        for seed in seeds:
            trace = run_trace(robot, task, config, settings, seed, budget, executor)
            traces.append(replace(trace, optimizer=name))
            if progress is not None:
                progress(traces[-1])
    best = min(traces, key=lambda t: float(t.best[-1]))
    ref, source = float(best.best[-1]), f"{best.optimizer} seed {best.seed}"
    if reference is not None and reference[0] < ref:
        ref, source = reference
    return Comparison(tuple(traces), ref, source, budget)
