"""Tune the paper's two-link arm with the paper's GA settings and compare with PID1.

Run: python examples/tune_paper_arm.py [generations]
"""

from __future__ import annotations

import sys

import pidga
from pidga.optim.ga import GAConfig
from pidga.tuning.config import TuneConfig
from pidga.tuning.presets import PAPER_GA
from pidga.tuning.tune import tune

generations = int(sys.argv[1]) if len(sys.argv) > 1 else 200
preset = pidga.paper_preset()
config = TuneConfig(lower=preset.lower, upper=preset.upper, ga=GAConfig(max_generations=generations), seed=0)
result = tune(
    preset, config, callback=lambda ga: print(f"\rgeneration {ga.generation}: best ISE {ga.costs[0]:.4f}", end="")
)
print()
paper = pidga.simulate(preset.robot, pidga.Gains.from_vector(PAPER_GA), preset.task).ise[0]
print(f"PID1 ISE      {result.baselines[0].cost:.4f}")
print(f"paper GA ISE  {paper:.4f}")
print(f"pidga ISE     {result.best.cost:.4f}  gains {result.gains.to_vector()[0].round(3).tolist()}")
