"""Speed on a busy machine: one generation's rollouts idle and beside CPU-bound processes.

For each case (model, batch B) one generation is evaluated as the tuner does it, in five ways:
  default:   serial, in this process, one thread (what ``make_cost`` does without an executor);
  threads:   split over two threads of this process, whole native rollouts each
             (``pidga tune --workers 2`` where the native batch dynamics is built);
  processes: split over two persistent local worker processes (``--workers 2`` without it);
  omp2:      serial with two OpenMP threads in every ABA step (the default before 0.2; a barrier
             per step);
  auto:      what ``pidga tune`` picks by itself at that moment (``--workers auto``: threads on
             the idle cores, serial when fewer than two are idle).
each (a) idle, (b) with one busy-loop process beside it, (c) with three. The busy loops are
started and always stopped by this script and end by themselves after ``--hog-seconds``.

Keys: ``contention_slowdown_<case>[_<way>]_<n>hog`` = time(n hogs) / time(idle) of that way
(no suffix: default), ``cores_speedup_<case>`` = time(default, 1 core) / time(threads, all
cores), idle (the median of that ratio over rounds that time the two back to back), and
``cores_speedup_<case>_processes`` the same with worker processes.

Usage: python benchmarks/contention.py [--json] [--repeats N]
       python benchmarks/contention.py --hogs 3 -- pidga reproduce --quiet   (time a command)
"""

from __future__ import annotations

import argparse
import contextlib
import json
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Iterator

import numpy as np

import pidga
from pidga.sim.threads import thread_pool
from pidga.tuning.config import TuneConfig
from pidga.tuning.distributed import auto_workers, local_pool, process_pool
from pidga.tuning.presets import PAPER_PID1
from pidga.tuning.tune import make_cost

HOG = "import time\nend = time.monotonic() + {seconds}\nwhile time.monotonic() < end:\n    pass\n"


@contextlib.contextmanager
def hogs(count: int, seconds: float = 300.0) -> Iterator[None]:
    """``count`` CPU-bound busy loops for the duration of the block (each ends by itself too)."""
    procs = [subprocess.Popen([sys.executable, "-c", HOG.format(seconds=seconds)]) for _ in range(count)]
    try:
        time.sleep(0.5 if count else 0.0)  # let the scheduler see them
        yield
    finally:
        for p in procs:
            p.kill()
        for p in procs:
            p.wait(timeout=10)


def median_time(fn: Callable[[], object], repeats: int) -> float:
    """Median wall time of ``repeats`` calls of ``fn`` after one warm-up call (numba, caches)."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def generation(robot: pidga.Robot, B: int, steps: int) -> tuple[pidga.Task, np.ndarray, TuneConfig]:
    preset = pidga.paper_preset() if robot.name == "two_link_arm" else pidga.robot_preset(robot)
    task = pidga.Task.step(preset.task.q0, preset.task.reference.target, steps * 1e-3)
    base = np.array(PAPER_PID1) if robot.name == "two_link_arm" else pidga.default_gains(robot).to_vector()[0]
    x = base * np.random.default_rng(1).uniform(0.5, 1.5, (B, base.size))
    return task, x, TuneConfig(preset.lower, preset.upper)


def measure(repeats: int, steps: int, hog_seconds: float) -> dict[str, float]:
    arm, ur5 = pidga.paper_robot(), pidga.load_robot("ur5")
    out: dict[str, float] = {}
    processes, threads = process_pool(2), thread_pool(2)
    try:
        for label, robot, B in (("2link", arm, 20), ("2link", arm, 200), ("ur5", ur5, 200)):
            task, x, cfg = generation(robot, B, steps)
            ways: dict[str, Callable[[], Callable[[np.ndarray], np.ndarray]]] = {
                "default": lambda robot=robot, task=task, cfg=cfg: make_cost(robot, task, cfg),
                "threads": lambda robot=robot, task=task, cfg=cfg: make_cost(robot, task, cfg, threads),
                "processes": lambda robot=robot, task=task, cfg=cfg: make_cost(robot, task, cfg, processes),
                "omp2": lambda robot=robot, task=task, cfg=cfg: make_cost(
                    robot, task, TuneConfig(cfg.lower, cfg.upper, sim=pidga.SimConfig(threads=2))
                ),
                "auto": lambda robot=robot, task=task, cfg=cfg, B=B: auto_cost(robot, task, cfg, B),
            }
            reference = ways["default"]()(x)
            key = f"{label}_b{B}"
            times: dict[tuple[str, int], float] = {}
            for n in (0, 1, 3):
                with hogs(n, hog_seconds):
                    for way, make in ways.items():
                        cost = make()
                        assert np.array_equal(cost(x), reference), f"{way} changed the costs"
                        times[(way, n)] = median_time(lambda cost=cost, x=x: cost(x), repeats)
                        if way == "auto":
                            out[f"auto_workers_{key}_{n}hog"] = float(getattr(cost, "workers", 1))
                            close = getattr(getattr(cost, "executor", None), "shutdown", None)
                            if close is not None:
                                close()
            for way in ways:
                suffix = "" if way == "default" else f"_{way}"
                out[f"generation_s_{key}{suffix}_idle"] = times[(way, 0)]
                for n in (1, 3):
                    out[f"contention_slowdown_{key}{suffix}_{n}hog"] = times[(way, n)] / times[(way, 0)]
            # Scaling, idle: serial and parallel timed in alternation and the per-round ratio's
            # median, so that the shared machine's slow and fast spells hit both alike.
            serial = ways["default"]()
            for way, suffix in (("threads", ""), ("processes", "_processes")):
                out[f"cores_speedup_{key}{suffix}"] = paired_ratio(serial, ways[way](), x, 3 * repeats)
    finally:
        processes.shutdown(wait=True)
        threads.shutdown(wait=True)
    return out


def paired_ratio(slow: Callable[[np.ndarray], object], fast: Callable[[np.ndarray], object], x: np.ndarray,
                 rounds: int) -> float:  # fmt: skip
    """Median over ``rounds`` of time(slow) / time(fast), timed back to back in each round.

    Each way runs twice in a row and the second call is timed: in a tuning run a generation
    follows the previous one of the same way about a millisecond later (threads still spinning,
    caches warm), not after the other way's 20 ms.
    """
    ratios = []
    for _ in range(rounds):
        slow(x)
        t0 = time.perf_counter()
        slow(x)
        t1 = time.perf_counter()
        fast(x)
        t2 = time.perf_counter()
        fast(x)
        ratios.append((t1 - t0) / (time.perf_counter() - t2))
    return statistics.median(ratios)


def auto_cost(robot: pidga.Robot, task: pidga.Task, cfg: TuneConfig, B: int) -> Callable[[np.ndarray], np.ndarray]:
    """The cost function ``pidga tune --workers auto`` would use now (idle cores measured now)."""
    from pidga.sim.dynamics import _IDLE_CACHE

    _IDLE_CACHE.clear()
    workers = auto_workers(robot, task, cfg.sim, B)
    return make_cost(robot, task, cfg, local_pool(robot, cfg.sim, workers) if workers else None)


def time_command(command: list[str], count: int, hog_seconds: float) -> dict[str, float]:
    with hogs(count, hog_seconds):
        t0 = time.perf_counter()
        subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
        return {"command_wall_s": time.perf_counter() - t0, "hogs": count}


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    command = argv[argv.index("--") + 1 :] if "--" in argv else []
    argv = argv[: argv.index("--")] if "--" in argv else argv
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--hogs", type=int, default=3, help="with a command: busy loops beside it")
    ap.add_argument("--hog-seconds", type=float, default=600.0, help="each busy loop ends by itself after this")
    args = ap.parse_args(argv)
    out = time_command(command, args.hogs, args.hog_seconds) if command else measure(args.repeats, args.steps, 120.0)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k}: {v:.4g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
