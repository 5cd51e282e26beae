"""A whole population's stability at once, for the search: the poles and every joint's margins
at the poses :func:`pidga.analysis.stability.analyze` judges, on one or more models.

Linearizing a population is a batch of small eigenvalue problems (about 0.05 ms an individual
for a 7-joint arm), and its margins one eigendecomposition more
(:mod:`pidga.analysis.population`): far cheaper than a rollout. The tuner skips the rollouts of
unstable individuals and of those short of the required margins, and ranks them after every
individual that meets them (:mod:`pidga.tuning.screening`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pidga.analysis.linear import family
from pidga.analysis.margins import damping_ratios, without_sinks
from pidga.analysis.population import population_margins
from pidga.analysis.stability import MAX_MARGIN_JOINTS, Requirements, task_poses
from pidga.control.controller import PIDConfig
from pidga.model.robot import Robot
from pidga.sim.config import SimConfig
from pidga.sim.task import Task


@dataclass(frozen=True)
class Screening:
    """One population's stability, the worst over every pose and model.

    Attributes:
        radius: Largest pole modulus ``(P,)`` (``< 1``: stable).
        damping: Least damping ratio ``(P,)``.
        phase_margin: Least phase margin per joint [deg] ``(P, n)`` (``nan``: not computed,
            the individual is unstable or margins were not asked for).
        gain_margin: Least upper gain margin per joint [dB] ``(P, n)``.
    """

    radius: np.ndarray
    damping: np.ndarray
    phase_margin: np.ndarray
    gain_margin: np.ndarray

    @property
    def stable(self) -> np.ndarray:
        return self.radius < 1.0  # nan counts as unstable

    def shortfall(self, requirements: Requirements) -> np.ndarray:
        """How far each stable individual is from ``requirements`` ``(P,)``: per joint, the
        relative shortfall of its phase and gain margins (each capped at 1), plus that of the
        damping ratio; 0 when every requirement is met (unstable individuals: ``nan``)."""
        r = requirements
        total = np.zeros(len(self.radius))
        for value, floor in ((self.phase_margin, r.min_phase_margin), (self.gain_margin, r.min_gain_margin)):
            if floor > 0:
                short = np.clip((floor - np.nan_to_num(value, nan=np.inf)) / floor, 0.0, 1.0)
                total += short.sum(axis=1)
        if r.min_damping > 0:
            total += np.clip((r.min_damping - self.damping) / r.min_damping, 0.0, 1.0)
        return np.where(self.stable, total, np.nan)


class Screen:
    """``screen(x)`` -> :class:`Screening` of gain vectors ``x`` ``(P, 3n)``: the poles (and with
    ``margins``, each joint's margins) over the task's poses on every model of ``robots``
    (the margins on the first ``margin_models`` of them only, when given: a robust run's
    nominal model)."""

    def __init__(
        self,
        robots: Robot | Sequence[Robot],
        task: Task,
        controller: PIDConfig | None = None,
        sim: SimConfig | None = None,
        margins: bool = False,
        margin_models: int | None = None,
    ) -> None:
        models = [robots] if isinstance(robots, Robot) else list(robots)
        self.controller = controller or PIDConfig()
        poses = task_poses(task)
        self.families = [family(r, q, self.controller, sim, task) for r in models for q in poses]
        # The families the margins are judged on: those of the first margin_models models.
        self.margin_families = self.families[: len(poses) * (margin_models or len(models))]
        self.n = models[0].n
        self.margins = bool(margins) and self.n <= MAX_MARGIN_JOINTS

    def __call__(self, x: np.ndarray) -> Screening:
        g = np.asarray(x, dtype=float).reshape(len(x), self.n, 3)
        kp, ki, kd = g[..., 0], g[..., 1], g[..., 2]
        if self.controller.law == "mjcf-position":
            ki = np.zeros_like(ki)
        P = len(x)
        radius = np.zeros(P)
        damping = np.ones(P)
        for fam in self.families:
            values = np.linalg.eigvals(without_sinks(fam.closed_batch(kp, ki, kd)))
            radius = np.maximum(radius, np.nan_to_num(np.max(np.abs(values), axis=1), nan=np.inf))
            _, zeta = damping_ratios(values, fam.period or fam.dt)
            damping = np.minimum(damping, np.min(zeta, axis=1))
        pm = np.full((P, self.n), np.nan)
        gm = np.full((P, self.n), np.nan)
        stable = np.flatnonzero(radius < 1.0)
        if self.margins and stable.size:
            pm[stable] = gm[stable] = np.inf
            for fam in self.margin_families:
                a, b = population_margins(fam, kp[stable], ki[stable], kd[stable])
                pm[stable] = np.minimum(pm[stable], a)
                gm[stable] = np.minimum(gm[stable], b)
        return Screening(radius, damping, pm, gm)
