"""Where a small generation's time goes on worker processes (issue: cores_speedup_2link_b20).

The paper's arm, B = 20 split in two chunks of 10: the serial generation, the same chunk in
this process, in one worker alone and the slower of two at once, an empty submit/result round
trip, and the size of the pickled arguments.

Usage: python benchmarks/worker_overhead.py [--json] [--steps N] [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import pickle
import statistics
import sys
import time

from contention import generation, median_time

import pidga
from pidga.tuning.distributed import evaluate_chunk, process_pool
from pidga.tuning.tune import _quiet, make_cost


def timed(*args: object) -> float:
    """Wall time of one chunk inside the process that runs it."""
    t0 = time.perf_counter()
    evaluate_chunk(*args)  # type: ignore[arg-type]
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=15)
    args = ap.parse_args(argv)
    arm = pidga.paper_robot()
    task, x, cfg = generation(arm, 20, args.steps)
    sim = _quiet(cfg.sim, cfg.objective)
    common = (arm.spec(), task, cfg.controller, sim, cfg.objective)
    serial = make_cost(arm, task, cfg)
    pool = process_pool(2)
    try:
        for _ in range(3):  # warm up both workers (numba, the model)
            [f.result() for f in (pool.submit(timed, *common, x[:10]), pool.submit(timed, *common, x[10:]))]
        alone = statistics.median(pool.submit(timed, *common, x[:10]).result() for _ in range(args.repeats))
        both = statistics.median(
            max(f.result() for f in (pool.submit(timed, *common, x[:10]), pool.submit(timed, *common, x[10:])))
            for _ in range(args.repeats)
        )
        trip = median_time(lambda: [f.result() for f in (pool.submit(int, 1), pool.submit(int, 2))], 50)
        workers = make_cost(arm, task, cfg, pool)
        t_workers = median_time(lambda: workers(x), args.repeats)
    finally:
        pool.shutdown()
    out = {
        "serial_ms": 1e3 * median_time(lambda: serial(x), args.repeats),
        "workers_ms": 1e3 * t_workers,
        "chunk_in_process_ms": 1e3 * median_time(lambda: timed(*common, x[:10]), args.repeats),
        "chunk_worker_alone_ms": 1e3 * alone,
        "chunk_two_workers_ms": 1e3 * both,
        "round_trip_ms": 1e3 * trip,
        "pickled_bytes": len(pickle.dumps((*common, x[:10]))),
    }
    out["speedup"] = out["serial_ms"] / out["workers_ms"]
    print(json.dumps(out, indent=2) if args.json else "\n".join(f"{k}: {v:.4g}" for k, v in out.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
