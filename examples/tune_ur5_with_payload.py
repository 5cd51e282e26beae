"""Tune a UR5 for 0-3 kg payloads and +-10 % link masses under its effort limits, and compare on
a held-out draw of models with the gains tuned on the nominal model (same budget, same seed).

    python examples/tune_ur5_with_payload.py [GENERATIONS]
"""

from __future__ import annotations

import sys

import pidga
from pidga.tuning.config import TuneConfig
from pidga.tuning.constraints import Constraints
from pidga.tuning.robust import RobustConfig
from pidga.tuning.scenarios import ScenarioSpace
from pidga.tuning.tune import tune


def main() -> None:
    generations = int(sys.argv[1]) if len(sys.argv) > 1 else 40
    preset = pidga.robot_preset(pidga.load_robot("ur5"))
    ga = pidga.GAConfig(max_generations=generations, stall_generations=0)
    base = TuneConfig(preset.lower, preset.upper, ga=ga, seed=0)
    nominal = tune(preset, base)
    robust = RobustConfig(
        ScenarioSpace(payload=(0.0, 3.0), mass_scale=(0.9, 1.1), samples=6, seed=0),
        aggregate="worst",
        constraints=Constraints(max_torque="auto"),
        holdout=8,
    )
    result = tune(
        preset,
        TuneConfig(preset.lower, preset.upper, ga=ga, seed=0, robust=robust),
        baselines={"default": preset.baseline, "tuned on nominal": nominal.best.gains},
    )
    held = result.robust["holdout"]
    print(f"UR5, payload 0-3 kg, masses x0.9-1.1, {generations} generations each; "
          f"held-out: {len(held['scenarios'])} scenarios (seed {held['seed']})")  # fmt: skip
    print(f"{'gains':<18} {'nominal ISE':>12} {'mean':>12} {'worst':>12}  torque limit met everywhere")
    for label in ("tuned", "tuned on nominal", "default"):
        row = held[label]
        name = "robust-tuned" if label == "tuned" else label
        print(f"{name:<18} {row['nominal']:>12.4g} {row['mean']:>12.4g} {row['worst']:>12.4g}  {row['feasible']}")
    better = held["tuned"]["worst"] < held["tuned on nominal"]["worst"]
    print(f"robust-tuned gains {'beat' if better else 'do not beat'} the nominal-tuned ones on the held-out worst case")


if __name__ == "__main__":
    main()
