"""Tune a UR5 (from example-robot-data) on a smooth point-to-point move with torque limits.

The reference is a 1.5 s quintic move of all six joints; the torques saturate at the URDF's
effort limits (150 N m shoulder/elbow, 28 N m wrists) with anti-windup, and the derivative acts
on the measurement so the moving reference gives no derivative kick.

Run: python examples/tune_ur5_point_to_point.py [generations]
"""

from __future__ import annotations

import sys

import numpy as np

import pidga
from pidga.optim.ga import GAConfig
from pidga.tuning.config import TuneConfig
from pidga.tuning.objective import Objective
from pidga.tuning.tune import tune

generations = int(sys.argv[1]) if len(sys.argv) > 1 else 60
robot = pidga.load_robot("ur5")
start = robot.home
goal = start + np.array([0.8, -0.6, 0.9, -0.5, 0.7, 1.0])
task = pidga.Task(q0=start, reference=pidga.QuinticMove(start, goal, move_time=1.5), duration=2.5)
preset = pidga.robot_preset(robot, task)
config = TuneConfig(
    lower=preset.lower,
    upper=preset.upper,
    ga=GAConfig(max_generations=generations, population=24),
    optimizer=None,  # the GA (the default for the UR5 is CMA-ES): the figures in docs/ were measured with it
    objective=Objective(metric="iae", effort_weight=1e-6),
    controller=pidga.PIDConfig(derivative="measurement", anti_windup=True),
    seed=1,
)
result = tune(
    preset, config, callback=lambda opt: print(f"\rgeneration {opt.generation}: best {opt.best_cost:.4f}", end="")
)
print()
for ev in (result.best, *result.baselines):
    peaks = [ev.metrics["joints"][j]["peak_torque"] for j in robot.joint_names]
    print(f"{ev.label:>8}: cost {ev.cost:.4f}  IAE {ev.metrics['iae']:.4f}  peak torques {np.round(peaks, 1).tolist()}")
print("effort limits:", robot.effort_limit.tolist())
