"""A whole population's stability at once, for the search: the poles at the task's start and
target, from one :class:`~pidga.analysis.linear.LoopFamily` per pose.

Linearizing a population is a batch of small eigenvalue problems (about 0.1 ms an individual
for a 7-joint arm), far cheaper than a rollout: the tuner skips the rollouts of unstable
individuals and ranks them after every stable one (:mod:`pidga.tuning.screening`).
"""

from __future__ import annotations

import numpy as np

from pidga.analysis.linear import family
from pidga.analysis.margins import damping_ratios
from pidga.control.controller import PIDConfig
from pidga.model.robot import Robot
from pidga.sim.config import SimConfig
from pidga.sim.task import Task


class Screen:
    """``screen(x)`` -> ``(radius, damping)`` ``(P,)`` of gain vectors ``x`` ``(P, 3n)``: the
    largest pole modulus and the least damping ratio over the start and target poses."""

    def __init__(self, robot: Robot, task: Task, controller: PIDConfig | None = None, sim: SimConfig | None = None):
        self.controller = controller or PIDConfig()
        target = task.reference.sample(np.array([task.duration]))[0][0]
        poses = [task.q0] if np.allclose(task.q0, target) else [task.q0, target]
        self.families = [family(robot, q, self.controller, sim, task) for q in poses]
        self.n = robot.n

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g = np.asarray(x, dtype=float).reshape(len(x), self.n, 3)
        kp, ki, kd = g[..., 0], g[..., 1], g[..., 2]
        if self.controller.law == "mjcf-position":
            ki = np.zeros_like(ki)
        radius = np.zeros(len(x))
        damping = np.ones(len(x))
        for fam in self.families:
            values = np.linalg.eigvals(fam.closed_batch(kp, ki, kd))
            radius = np.maximum(radius, np.max(np.abs(values), axis=1))
            _, zeta = damping_ratios(values, fam.period or fam.dt)
            damping = np.minimum(damping, np.min(zeta, axis=1))
        return radius, damping
