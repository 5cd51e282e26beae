"""The search methods beside the paper's GA, all behind :class:`pidga.optim.optimizer.Optimizer`.

- ``"ga"``: the paper's real-coded GA (:mod:`pidga.optim.ga`), the default;
- ``"cmaes"``: CMA-ES from pycma, with IPOP restarts (:mod:`.cmaes`);
- ``"de"``: differential evolution, rand/1/bin or current-to-best/1/bin (:mod:`.de`);
- ``"random"``: uniform or Latin hypercube sampling, the floor every method must beat
  (:mod:`.random_search`).

CMA-ES, DE and random search work in the unit cube, each gain scaled to its bounds
(:mod:`.space`). Each is seeded by an explicit ``np.random.Generator``, checkpointed as plain
data and resumed to the identical result.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pidga.optim.cmaes import CMAES, CMAESConfig
from pidga.optim.de import DEConfig, DifferentialEvolution
from pidga.optim.ga import GAConfig, GeneticAlgorithm
from pidga.optim.optimizer import Optimizer
from pidga.optim.random_search import RandomConfig, RandomSearch

__all__ = [
    "CMAES",
    "CMAESConfig",
    "DEConfig",
    "DifferentialEvolution",
    "OPTIMIZERS",
    "RandomConfig",
    "RandomSearch",
    "TITLES",
    "make_optimizer",
]

#: Names of the methods and their configuration classes.
OPTIMIZERS: dict[str, type] = {"ga": GAConfig, "cmaes": CMAESConfig, "de": DEConfig, "random": RandomConfig}
#: How the methods are named in titles and sentences.
TITLES = {"ga": "GA", "cmaes": "CMA-ES", "de": "Differential evolution", "random": "Random search"}


def make_optimizer(config: Any, lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator) -> Optimizer:
    """The optimizer a configuration object describes (a :class:`~pidga.GAConfig`,
    :class:`CMAESConfig`, :class:`DEConfig` or :class:`RandomConfig`)."""
    if isinstance(config, GAConfig):
        return GeneticAlgorithm(lower, upper, config, rng)
    return config.make(lower, upper, rng)  # type: ignore[no-any-return]
