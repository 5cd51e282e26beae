"""Time one 5 s simulation of the paper's arm at B = 1 and B = 200 (median of 5), per integrator.

Usage: python benchmarks/bench_simulate.py
"""

from __future__ import annotations

import statistics
import time

import numpy as np

import pidga
from pidga.tuning.presets import PAPER_PID1


def main() -> None:
    robot, task = pidga.paper_robot(), pidga.paper_task()
    for B in (1, 200):
        gains = pidga.Gains.from_vector(np.tile(PAPER_PID1, (B, 1)))
        for record in (True, False):
            for integrator in ("euler", "rk4"):
                cfg = pidga.SimConfig(record=record, integrator=integrator)
                pidga.simulate(robot, gains, task, config=cfg)  # warm up (compile)
                times = []
                for _ in range(5):
                    t0 = time.perf_counter()
                    pidga.simulate(robot, gains, task, config=cfg)
                    times.append(time.perf_counter() - t0)
                ms = statistics.median(times) * 1e3
                print(f"B={B:<4} record={record!s:<5} integrator={integrator:<5} {ms:8.1f} ms")


if __name__ == "__main__":
    main()
