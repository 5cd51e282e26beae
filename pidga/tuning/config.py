"""Everything a tuning run needs besides the robot and task: :class:`TuneConfig`."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pidga.analysis.stability import Requirements
from pidga.control.controller import PIDConfig
from pidga.exceptions import ConfigError, whole
from pidga.optim.ga import GAConfig
from pidga.sim.config import SimConfig
from pidga.tuning.objective import Objective
from pidga.tuning.screening import STABILITY


@dataclass(frozen=True)
class TuneConfig:
    """Everything a tuning run needs besides the robot and task.

    Attributes:
        ga: GA settings (paper defaults).
        optimizer: Another search method's settings (:class:`pidga.optim.methods.CMAESConfig`,
            ``DEConfig``, ``RandomConfig``); ``None`` uses the GA of ``ga``; ``"auto"`` (the
            default): the preset's choice, filled in by :func:`pidga.tune`
            (:func:`pidga.tuning.presets.default_optimizer`: the GA for the paper's study and for
            robust runs, CMA-ES for a nominal tune of any other robot).
        objective: What to minimise.
        sim: Simulation settings; recording is turned off while tuning.
        controller: PID options, shared by tuned and baseline gains.
        lower: Lower gain bounds ``(n, 3)`` for (Kp, Ki, Kd) per joint; ``None`` (with ``upper``):
            the preset's, filled in by :func:`pidga.tune`.
        upper: Upper gain bounds ``(n, 3)``. Under the ``"mjcf-position"`` law the Ki bounds
            are set to 0 (a position actuator has no integral term).
        seed: Seed of the random generator (``None``: fresh entropy).
        seed_population: Gain vectors ``(k, 3n)`` put into the GA's first generation (a warm
            start from known gains, reported as such); ``None``: a random first generation.
        robust: Tune over scenarios with constraints (:class:`pidga.tuning.robust.RobustConfig`);
            ``None``: the one task on the nominal model.
        requirements: The stability margins the tuned gains are judged by, and with
            ``stability="margins"`` the constraints of the search
            (:class:`pidga.analysis.stability.Requirements`).
        stability: How the search treats stability (:mod:`pidga.tuning.screening`):
            ``"margins"`` (the requirements are constraints; individuals short of them, or
            unstable, are not simulated), ``"poles"`` (only unstable individuals are skipped and
            ranked last) or ``"off"`` (every individual simulated; the paper's study).
            ``None``: the preset's choice (``"off"`` for the paper's arm, ``"margins"`` for
            every other robot).
    """

    # None until tune() fills in the preset's bounds: every run sees arrays.
    lower: np.ndarray = None  # type: ignore[assignment]
    upper: np.ndarray = None  # type: ignore[assignment]
    ga: GAConfig = field(default_factory=GAConfig)
    optimizer: Any = "auto"
    objective: Objective = field(default_factory=Objective)
    sim: SimConfig = field(default_factory=SimConfig)
    controller: PIDConfig = field(default_factory=PIDConfig)
    seed: int | None = 0
    seed_population: np.ndarray | None = None
    robust: Any = None
    requirements: Requirements = field(default_factory=Requirements)
    stability: str | None = None

    @property
    def uses_ga(self) -> bool:
        """Whether the search is the GA of ``ga`` (``optimizer`` ``None``, or ``"auto"`` not yet
        resolved: outside :func:`pidga.tune`, ``"auto"`` is the GA)."""
        return self.optimizer is None or self.optimizer == "auto"

    def __post_init__(self) -> None:
        whole(self, "seed", low=0, allow_none=True)
        if self.stability is not None and self.stability not in STABILITY:
            raise ConfigError("stability", f"must be one of {', '.join(STABILITY)}, got {self.stability!r}")
        if not isinstance(self.requirements, Requirements):
            raise ConfigError("requirements", f"must be a Requirements, got {type(self.requirements).__name__}")
        if isinstance(self.optimizer, str) and self.optimizer != "auto":
            raise ConfigError("optimizer", f"must be settings (CMAESConfig, ...), None or 'auto': {self.optimizer!r}")
        if self.seed_population is not None and not self.uses_ga:
            raise ConfigError("seed_population", "only the GA takes a seed population (optimizer is not None)")
        if (self.lower is None) != (self.upper is None):
            raise ConfigError("bounds", "give both lower and upper, or neither (the preset's)")
        if self.lower is None:
            return  # the preset's bounds, filled in by tune()
        try:
            lower = np.asarray(self.lower, dtype=float)
            upper = np.asarray(self.upper, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError("bounds", "must be arrays of numbers") from None
        if lower.ndim != 2 or lower.shape[1] != 3 or lower.shape != upper.shape:
            raise ConfigError("bounds", f"need (joints, 3) arrays for Kp, Ki, Kd; got {lower.shape} and {upper.shape}")
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
            raise ConfigError("bounds", "must be finite numbers")
        bad = np.argwhere(lower > upper)
        if bad.size:
            j, t = bad[0]
            raise ConfigError(
                "bounds", f"joint {j} {('kp', 'ki', 'kd')[t]}: low {lower[j, t]:g} > high {upper[j, t]:g}"
            )
        if self.controller.law == "mjcf-position":  # (also applied when tune() fills the preset's)
            # A MuJoCo position actuator has no integral term: Ki is not searched, and is 0.
            lower, upper = lower.copy(), upper.copy()
            lower[:, 1] = upper[:, 1] = 0.0
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
