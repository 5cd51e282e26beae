"""The "must show" of a tuned run: re-simulate its gains over 4x the horizon with the default
integrator, with RK4, and with a sampled controller (1 ms period over a 0.1 ms physics step),
and compare each joint's peak |tau| in the last second with that of the second after the move
ends (a growing oscillation makes the first larger).

    python examples/long_horizon_check.py RUN_DIR
"""

from __future__ import annotations

import json
import sys
from dataclasses import replace

import numpy as np

import pidga
from pidga.analysis.growth import move_end
from pidga.tuning.presets import robot_preset


def main() -> None:
    run = json.load(open(f"{sys.argv[1]}/results.json"))
    robot = pidga.load_robot(run["robot"])
    preset = robot_preset(robot)
    gains = pidga.Gains.from_vector(np.array(run["best"]["vector"], dtype=float), robot.n)
    task = preset.task
    long = replace(task, duration=4 * task.duration)
    end = move_end(task)
    cases = {
        "semi-implicit Euler, 1 ms": (pidga.PIDConfig(), pidga.SimConfig(dt=preset.dt, record=True)),
        "RK4, 1 ms": (pidga.PIDConfig(), pidga.SimConfig(dt=preset.dt, integrator="rk4", record=True)),
        "sampled 1 ms over 0.1 ms steps": (
            pidga.PIDConfig(control_period=1e-3),
            pidga.SimConfig(dt=1e-4, record=True),
        ),
    }
    print(f"{robot.name}: {long.duration:g} s, move ends at {end:g} s")
    for name, (controller, sim) in cases.items():
        result = pidga.simulate(robot, gains, long, controller, sim)
        t, tau = result.t[: len(result.tau[0])], np.abs(result.tau[0])
        after = tau[(t >= end) & (t < end + 1.0)].max(axis=0)
        last = tau[t >= long.duration - 1.0].max(axis=0)
        ok = bool(np.all(last <= after + 1e-9))
        pairs = ", ".join(f"{a:.3g}/{b:.3g}" for a, b in zip(last, after, strict=True))
        print(f"  {name}: last second / second after the move, per joint: {pairs} -> {'ok' if ok else 'GROWS'}")


if __name__ == "__main__":
    main()
