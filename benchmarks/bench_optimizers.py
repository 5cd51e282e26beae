"""The paper's GA beside CMA-ES, differential evolution and random search, on one simulator.

Three tasks: (a) the paper's arm and task in [0, 100]^6; (b) a UR5 and (c) a Panda, each on
its default task with its default gain bounds and effort limits. Every method gets the same
budget of evaluations and the same seeds (each generation one batched simulation, spread over
two local worker processes).
The reference is the best cost of a long CMA-ES run with IPOP restarts (16000 evaluations,
seed 999) or of any run of the comparison, whichever is lower; the JSON says which.

Keys per method M and task T (paper, ur5, panda): ``evals_to_1pct_median_M_T``,
``evals_to_1pct_worst_M_T``, ``evals_to_0p1pct_median_M_T`` (``None``: not reached by half
the seeds), ``cost_at_1000_median_M_T``, ``cost_at_4000_median_M_T``, ``wall_median_s_M_T``.

Usage: python benchmarks/bench_optimizers.py [--json] [--seeds 10] [--budget 4000] [--workers 2]
       [--tasks paper,ur5,panda] [--methods ga,cmaes,de,random]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import pidga
from pidga.optim.ga import GAConfig
from pidga.optim.methods import CMAESConfig, DEConfig, RandomConfig
from pidga.tuning.compare import compare, run_trace
from pidga.tuning.config import TuneConfig
from pidga.tuning.distributed import process_pool

OPEN = {"stall_generations": 0, "max_generations": 10**6}
METHODS = {
    "ga": None,
    "cmaes": CMAESConfig(restarts=50, **OPEN),  # type: ignore[arg-type]
    "de": DEConfig(**OPEN),  # type: ignore[arg-type]
    "random": RandomConfig(**OPEN),  # type: ignore[arg-type]
}


def tasks(names: list[str]) -> dict[str, tuple[pidga.Preset, TuneConfig]]:
    out = {}
    for name in names:
        preset = pidga.paper_preset() if name == "paper" else pidga.robot_preset(pidga.load_robot(name))
        out[name] = (preset, TuneConfig(preset.lower, preset.upper, ga=GAConfig(**OPEN)))  # type: ignore[arg-type]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--budget", type=int, default=4000)
    ap.add_argument("--reference-budget", type=int, default=16000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--tasks", default="paper,ur5,panda")
    ap.add_argument("--methods", default=",".join(METHODS))
    args = ap.parse_args(argv)
    methods = {m: METHODS[m] for m in args.methods.split(",")}
    out: dict[str, object] = {"seeds": args.seeds, "budget": args.budget}
    pool = process_pool(args.workers) if args.workers > 0 else None
    try:
        for task_name, (preset, config) in tasks(args.tasks.split(",")).items():
            t0 = time.perf_counter()
            long = run_trace(
                preset.robot, preset.task, config, CMAESConfig(restarts=50, **OPEN), 999, args.reference_budget, pool
            )  # type: ignore[arg-type]
            label = f"cmaes IPOP, {args.reference_budget} evaluations, seed 999"
            result = compare(
                preset.robot,
                preset.task,
                config,
                methods,
                list(range(args.seeds)),
                args.budget,
                pool,
                reference=(float(long.best[-1]), label),
                progress=lambda t: print(f"{t.optimizer} seed {t.seed}: {t.best[-1]:.6g}", file=sys.stderr),
            )
            out[f"reference_{task_name}"] = result.reference
            out[f"reference_source_{task_name}"] = result.reference_source
            out[f"wall_s_{task_name}"] = time.perf_counter() - t0
            for method, row in result.summary((1000, args.budget)).items():
                for key, value in row.items():
                    out[f"{key}_{method}_{task_name}"] = value
    finally:
        if pool is not None:
            pool.shutdown(wait=True)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
