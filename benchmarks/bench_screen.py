"""The stability screen's cost against the rollouts it saves, idle and beside a busy process.

For the UR5 and the Panda with their defaults (task, bounds, 1 ms step), a GA-sized population
(18 individuals drawn in the default box) is (a) screened: poles and every joint's margins at
the task's poses (:class:`pidga.analysis.screen.Screen`), (b) simulated: one batched rollout of
the whole task (the cost function with ``stability="off"``). A 60-generation default tune
(``stability="margins"``) then counts how many individuals the screen kept from a rollout.

Keys: ``screen_over_rollout_<robot>`` = time(screen) / time(rollouts) of one generation (the
median over repeats), ``screened_share_<robot>`` = the share of a default tune's individuals
not simulated, ``search_speedup_<robot>`` = wall time of 60 generations with
``stability="off"`` / with ``"margins"`` (the same evaluations; the margins run skips the
rollouts it can). Each idle and with one busy-loop process beside it (``_1hog``).

Usage: python benchmarks/bench_screen.py [--json] [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from dataclasses import replace

import numpy as np

import pidga
from pidga.analysis.screen import Screen
from pidga.tuning.config import TuneConfig
from pidga.tuning.tune import make_cost, new_ga

ROBOTS = ("ur5", "panda")
GENERATIONS = 60


def _search(robot, preset, config: TuneConfig) -> tuple[float, object]:  # type: ignore[no-untyped-def]
    cost = make_cost(robot, preset.task, config)
    opt = new_ga(config)
    start = time.perf_counter()
    while not opt.stop():
        x = opt.ask()
        opt.tell(x, cost(x))
    return time.perf_counter() - start, cost


def measure(repeats: int) -> dict[str, float]:
    out: dict[str, float] = {}
    for name in ROBOTS:
        robot = pidga.load_robot(name)
        preset = pidga.robot_preset(robot)
        sim = pidga.SimConfig(dt=preset.dt)
        base = TuneConfig(preset.lower, preset.upper, sim=sim, ga=pidga.GAConfig(max_generations=GENERATIONS))
        x = np.random.default_rng(0).uniform(preset.lower.ravel(), preset.upper.ravel(), size=(18, 3 * robot.n))
        screen = Screen(robot, preset.task, pidga.PIDConfig(), sim, margins=True)
        rollouts = make_cost(robot, preset.task, replace(base, stability="off"))
        ratios = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            screen(x)
            t1 = time.perf_counter()
            rollouts(x)
            t2 = time.perf_counter()
            ratios.append((t1 - t0) / (t2 - t1))
        out[f"screen_over_rollout_{name}"] = statistics.median(ratios)
        off, _ = _search(robot, preset, replace(base, stability="off"))
        on, screened = _search(robot, preset, replace(base, stability="margins"))
        out[f"screened_share_{name}"] = screened.screened / screened.evaluated  # type: ignore[attr-defined]
        out[f"search_speedup_{name}"] = off / on
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true")
    p.add_argument("--repeats", type=int, default=5)
    args = p.parse_args()
    results = {k: v for k, v in measure(args.repeats).items()}
    hog = subprocess.Popen([sys.executable, "-c", "import time\nt=time.time()\nwhile time.time()-t<600: pass"])
    try:
        results.update({f"{k}_1hog": v for k, v in measure(args.repeats).items()})
    finally:
        hog.kill()
        hog.wait()
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        for key, value in results.items():
            print(f"{key:40s} {value:.3g}")


if __name__ == "__main__":
    main()
