"""Tune a dozen example-robot-data arms with pidga's defaults and print what a robotics engineer
checks first: cost of the default baseline and of the tuned gains, whether each is stable with
margin (verdict, largest pole modulus, smallest phase and gain margins, the long-horizon
check), how many gains sit on a search bound, the worst peak velocity against its URDF limit,
and the wall time.

    python examples/survey_arms.py [GENERATIONS] [ROBOT ...]
"""

from __future__ import annotations

import sys
import time
import warnings

import pidga
from pidga.tuning.config import TuneConfig
from pidga.tuning.diagnostics import on_bounds
from pidga.tuning.tune import tune

ARMS = ["ur3", "ur5", "ur10", "panda", "kinova", "z1", "xarm7", "bravo7_no_ee", "talos_arm", "so100", "so101", "baxter"]


def worst_velocity(metrics: dict) -> float:
    return max((j["velocity_ratio"] or 0.0) for j in metrics["joints"].values())


def verdict(entry: dict | None) -> str:
    if entry is None:
        return "-"
    lin, growth = entry["linear"], entry["growth"]
    pm = [j["phase_margin_deg"] for j in lin["joints"].values() if j["phase_margin_deg"] is not None]
    gm = [j["gain_margin_db"] for j in lin["joints"].values() if j["gain_margin_db"] is not None]
    margins = f"{min(pm):.0f} deg, {min(gm):.1f} dB" if pm and gm else "margins -"
    return f"{entry['verdict'].upper()}, {lin['spectral_radius']:.4f}, {margins}, {growth['verdict']}"


def main() -> None:
    generations = int(sys.argv[1]) if len(sys.argv) > 1 else 30
    names = sys.argv[2:] or ARMS
    print(
        "| robot | joints | dt [s] | baseline cost | tuned cost | baseline: verdict, |z|max, PM, GM, growth "
        "| tuned: verdict, |z|max, PM, GM, growth | gains on a bound | worst peak v / limit (base, tuned) | time [s] |"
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
            optimizer=None,  # the GA: docs/stability.md's survey was measured with it
            sim=pidga.SimConfig(dt=preset.dt),
        )
        start = time.monotonic()
        result = tune(preset, config)
        base, best = result.baselines[0], result.best
        stability = result.stability or {}
        on_bound = len(on_bounds(best.gains.to_vector()[0], config.lower, config.upper))
        print(
            f"| {name} | {robot.n} | {preset.dt:g} | {base.cost:.4g} | {best.cost:.4g} | "
            f"{verdict(stability.get(base.label))} | {verdict(stability.get('tuned'))} | {on_bound} of {3 * robot.n} | "
            f"{worst_velocity(base.metrics):.2f}, {worst_velocity(best.metrics):.2f} | "
            f"{time.monotonic() - start:.0f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
