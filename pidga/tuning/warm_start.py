"""A robust CMA-ES run begins where the nominal tune ends.

A robust generation simulates every kept individual on every scenario (45 on the UR5 of
docs/robust.md), a nominal one on one: the nominal optimum costs a small share of the robust
search and lies near the robust one (on that UR5 its cvar is 6 % above the robust reference,
where CMA-ES's random first point is orders of magnitude off). :func:`nominal_start` tunes on
the nominal task and model alone (the same optimizer, seed and stability screen, no scenarios
or scenario constraints, the plateau rule :data:`~pidga.optim.stopping.PLATEAU`, at most
:data:`GENERATIONS` generations) and :meth:`~pidga.optim.cmaes.CMAES.start_at` begins the robust
run there with the step size :data:`SIGMA0`. IPOP restarts still begin at random points.

Measured (``benchmarks/bench_robust.py``, seeds 0 and 1, idle, 2 cores): 1 % of the robust
reference in 146 s and 178 s against 194 s and 242 s started at random (docs/robust.md).
``RobustConfig(warm_start=False)`` (``--cold-start``) turns it off.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from pidga.optim.stopping import PLATEAU

#: The nominal phase's generation limit (and never more than the robust run's own).
GENERATIONS = 300
#: The robust run's first step size around the nominal optimum, in the unit cube.
SIGMA0 = 0.1
#: The nominal phase's share of a ``max_time`` the robust run was given.
TIME_SHARE = 0.25


@dataclass(frozen=True)
class NominalStart:
    """The nominal phase of a warm-started robust run.

    Attributes:
        gains: The nominal optimum ``(3n,)``, where the robust run begins.
        cost: Its nominal cost.
        generations: Generations of the nominal phase.
        evaluations: Its cost evaluations.
        seconds: Its wall time (part of the robust run's).
    """

    gains: np.ndarray
    cost: float
    generations: int
    evaluations: int
    seconds: float

    def as_dict(self) -> dict[str, Any]:
        return {"gains": self.gains.tolist(), "cost": self.cost, "generations": self.generations,
                "evaluations": self.evaluations, "seconds": self.seconds, "sigma0": SIGMA0}  # fmt: skip


def applies(config: Any, optimizer: Any) -> bool:
    """Whether a run of ``config`` with ``optimizer`` starts warm: robust, CMA-ES, fresh."""
    from pidga.optim.cmaes import CMAES

    robust = config.robust
    return (isinstance(optimizer, CMAES) and optimizer.generation == 0 and robust is not None
            and robust.active and robust.warm_start)  # fmt: skip


def nominal_config(config: Any) -> Any:
    """``config`` for the nominal phase: no scenarios, one CMA-ES run, the plateau rule."""
    opt = config.optimizer
    budget = None if opt.max_time is None else TIME_SHARE * opt.max_time
    generations = min(GENERATIONS, opt.max_generations)
    phase = replace(opt, restarts=0, active=None, plateau_generations=PLATEAU[0], plateau_tolerance=PLATEAU[1],
                    max_time=budget, max_generations=generations, target_cost=None)  # fmt: skip
    return replace(config, robust=None, optimizer=phase)


def nominal_start(cost: Callable[[np.ndarray], np.ndarray], opt: Any,
                  should_stop: Callable[[], bool] | None = None) -> NominalStart:  # fmt: skip
    """Run ``opt`` (made from :func:`nominal_config`) on the nominal ``cost`` to its own stop;
    ``should_stop`` (a Ctrl-C) ends it with a :class:`KeyboardInterrupt` (the robust run has
    not begun)."""
    start = time.monotonic()
    while not opt.stop():
        x = opt.ask()
        opt.tell(x, cost(x))
        if should_stop is not None and should_stop():
            raise KeyboardInterrupt
    result = opt.result
    return NominalStart(np.asarray(result.x, dtype=float).reshape(-1), float(result.best[-1]), opt.generation,
                        opt.evaluations, time.monotonic() - start)  # fmt: skip
