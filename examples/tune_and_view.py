"""Tune the paper's arm, then watch tuned beside PID1 in Meshcat (or write an HTML replay).

Run: python examples/tune_and_view.py            # serves Meshcat, prints its URL, Ctrl-C stops
     python examples/tune_and_view.py out.html   # writes a self-contained replay instead
"""

from __future__ import annotations

import sys

import pidga
from pidga.optim.ga import GAConfig
from pidga.outputs.viewer import Rollout, export_html, serve
from pidga.tuning.config import TuneConfig
from pidga.tuning.tune import tune

preset = pidga.paper_preset()
result = tune(preset, TuneConfig(preset.lower, preset.upper, ga=GAConfig(max_generations=60), optimizer=None, seed=0))
print(f"tuned ISE {result.best.cost:.4f} (PID1 {result.baselines[0].cost:.4f})")
gains = pidga.Gains.stack([result.gains, preset.baseline])
sim = pidga.simulate(preset.robot, gains, preset.task)
rollouts = [Rollout("tuned", sim, 0), Rollout("PID1", sim, 1)]
target = preset.task.reference.target
if len(sys.argv) > 1:
    print("wrote", export_html(sys.argv[1], preset.robot, rollouts, target))
else:
    serve(preset.robot, rollouts, target, on_ready=lambda url: print("open", url, "(Ctrl-C to stop)", flush=True))
