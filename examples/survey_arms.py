"""Tune a dozen example-robot-data arms with pidga's defaults and print what a robotics engineer
checks first: cost of the default baseline and of the tuned gains, the worst peak velocity
against its URDF limit, how many joints sit at their effort limit most of the run, and the
warnings.

    python examples/survey_arms.py [GENERATIONS] [ROBOT ...]
"""

from __future__ import annotations

import sys
import time
import warnings

import pidga
from pidga.tuning.config import TuneConfig
from pidga.tuning.tune import tune

ARMS = ["ur3", "ur5", "ur10", "panda", "kinova", "z1", "xarm7", "bravo7_no_ee", "talos_arm", "so100", "so101", "baxter"]


def worst_velocity(metrics: dict) -> float:
    return max((j["velocity_ratio"] or 0.0) for j in metrics["joints"].values())


def saturated(metrics: dict) -> int:
    return sum(1 for j in metrics["joints"].values() if (j["saturated"] or 0.0) > 0.5)


def main() -> None:
    generations = int(sys.argv[1]) if len(sys.argv) > 1 else 30
    names = sys.argv[2:] or ARMS
    print(
        "| robot | joints | dt [s] | move [s] | baseline cost | tuned cost | worst peak v / limit (base, tuned) "
        "| joints saturated (base, tuned) | warnings | time [s] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in names:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", pidga.PidgaWarning)
            robot = pidga.load_robot(name)
        preset = pidga.robot_preset(robot)
        config = TuneConfig(
            preset.lower,
            preset.upper,
            ga=pidga.GAConfig(max_generations=generations),
            sim=pidga.SimConfig(dt=preset.dt),
        )
        start = time.monotonic()
        result = tune(preset, config)
        base, best = result.baselines[0], result.best
        notes = "; ".join(result.warnings) or "none"
        print(
            f"| {name} | {robot.n} | {preset.dt:g} | {preset.task.reference.move_time:g} | {base.cost:.4g} | "
            f"{best.cost:.4g} | {worst_velocity(base.metrics):.2f}, {worst_velocity(best.metrics):.2f} | "
            f"{saturated(base.metrics)}, {saturated(best.metrics)} | {notes} | {time.monotonic() - start:.0f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
