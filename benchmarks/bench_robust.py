"""Time to a robust result: the robust UR5 run of docs/robust.md, and its scenario rows against the floor.

The command of docs/robust.md (``pidga tune --robot ur5 --payload 0:3 --mass-scale 0.9:1.1
--friction-scale 0.5:2 --samples 8 --moves 4 --aggregate cvar:0.2 --max-overshoot 10
--max-velocity auto --holdout 8``: 45 scenarios, 5 tasks on 9 models), built by the CLI's own
parser and run by the library with its default settings (GA, stability screen, scenario
racing, ``--workers auto``).

Keys:
  seconds_to_1pct_robust_ur5, rollouts_to_1pct_robust_ur5, generations_to_1pct_robust_ur5:
      wall time, scenario rollouts simulated and generations until the GA's best cvar cost
      (the full evaluation's: racing keeps the elites exact) is within 1 % of the reference;
      ``None`` if ``--max-seconds`` passed first;
  feasible_tuning_robust_ur5, feasible_holdout_robust_ur5: the gains at that point meet every
      constraint on all 45 tuning and all 45 held-out scenarios;
  floor_ratio_robust_ur5_s45_b20: one generation's rows (20 individuals x the 45 scenarios,
      every one simulated, one thread) against ``pin.abaInParallel`` on the same rows (each
      scenario's model and horizon, one thread): 1.0 is the floor;
  native_floor_ratio_robust_ur5_s45_b20: the same against the native library's ABA alone;
  cores_speedup_robust_ur5_s45_b20: those rows on one thread against two;
  holdout_worst_ratio_robust_vs_nominal_ur5: the worst ISE over 24 held-out perturbed models
      (x the README's tasks, seed 4242) of the robust default's gains at its 1 % point, over that
      of ``pidga tune --robot ur5`` (the nominal default) given the same search time (median);
  cpu_utilisation_robust_ur5: the search's CPU time (every thread of the process, from the end
      of the first generation to the 1 % point) over its wall time times the workers.
The reference (``benchmarks/data/robust_ur5_reference.json``) is a long run of the same
command with another seed, made by ``python benchmarks/bench_robust.py --make-reference``.

Usage: python benchmarks/bench_robust.py [--json] [--runs N] [--max-seconds S] [--skip-floor]
       [--optimizer NAME] [--early-stop]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from bench_rollout import floor_fn, native_floor_fn, paired, population

import pidga

README = ("--robot ur5 --payload 0:3 --mass-scale 0.9:1.1 --friction-scale 0.5:2 --samples 8 --moves 4 "
          "--aggregate cvar:0.2 --max-overshoot 10 --max-velocity auto --holdout 8").split()  # fmt: skip
REFERENCE = Path(__file__).parent / "data" / "robust_ur5_reference.json"
REFERENCE_ARGS = ["--seed", "1", "--generations", "400", "--stall-generations", "0"]


def problem(extra: list[str]) -> tuple[Any, Any, Any]:
    """(problem, config, args) of ``pidga tune`` with the README's options and ``extra``."""
    from pidga.cli import build_parser
    from pidga.cli.options import resolve_problem
    from pidga.cli.search import tune_config_from

    args = build_parser().parse_args(["tune", *README, *extra])
    prob = resolve_problem(args)
    return prob, tune_config_from(args, prob), args


def search(extra: list[str], target: float | None, max_seconds: float, early: bool = False) -> dict[str, Any]:
    """One run; stops once the best is within 1 % of ``target`` (or at the time limit);
    ``early``: racing inside rollouts (``RobustConfig.early_stop``)."""
    from dataclasses import replace

    import pidga.tuning.tune as tune_module
    from pidga.cli.tune import make_executor

    prob, config, args = problem(extra)
    if early and config.robust is not None:
        config = replace(config, robust=replace(config.robust, early_stop=True))
    made: list[Any] = []
    original = tune_module.make_cost

    def keeping(*a: Any, **kw: Any) -> Any:
        made.append(original(*a, **kw))
        return made[-1]

    tune_module.make_cost = keeping  # the bench reads the raced cost's rollout count
    executor, client, chunks = make_executor(args, prob, config.ga.population, config.ga.max_generations)
    workers = int(getattr(executor, "pidga_workers", 0) or getattr(executor, "_max_workers", 0) or 1) if executor else 1
    t0 = time.perf_counter()
    hit: dict[str, Any] = {}
    first: dict[str, float] = {}

    def callback(opt: Any) -> bool:
        elapsed = time.perf_counter() - t0
        if not first:  # the search from here on: the models are loaded and the kernels compiled
            first.update(wall=time.perf_counter(), cpu=time.process_time())
        if target is not None and not hit and opt.best_cost <= 1.01 * target:
            wall, cpu = time.perf_counter() - first["wall"], time.process_time() - first["cpu"]
            hit.update(seconds=elapsed, generations=opt.generation, evaluations=opt.evaluations,
                       gains=np.asarray(opt.result.x).tolist(),
                       rollouts=rollouts(made[-1], opt.evaluations), stopped=stopped(made[-1]),
                       cpu_utilisation=cpu / (wall * workers) if wall > 0 else None, workers=workers)  # fmt: skip
            return True
        return elapsed > max_seconds

    try:
        result = tune_module.tune(prob.preset, config, task=prob.task, executor=executor, chunks=chunks,
                                  callback=callback)  # fmt: skip
    finally:
        tune_module.make_cost = original
        if executor is not None:
            executor.shutdown(wait=True)
    robust = result.robust or {}
    return {
        "hit": hit or None,
        "best_cost": float(result.ga.best[-1]),
        "gains": result.best.gains.to_vector()[0].tolist(),
        "generations": result.ga.generations,
        "search_s": result.ga.elapsed,
        "screening": result.screening,
        "feasible_tuning": bool(robust.get("summary", {}).get("tuned", {}).get("feasible")),
        "feasible_holdout": bool((robust.get("holdout") or {}).get("tuned", {}).get("feasible")),
    }


def stopped(cost: Any) -> int | None:
    """Of the raced rollouts, those stopped before the horizon (racing inside rollouts)."""
    from pidga.tuning.tune import _raced

    raced = _raced(cost)
    return None if raced is None else int(raced.stopped)


def rollouts(cost: Any, evaluations: int) -> int:
    """Scenario rollouts a robust cost has simulated: the racing count, or every simulated
    individual (the stability screen's survivors) times the scenarios."""
    from pidga.tuning.screening import Screened
    from pidga.tuning.tune import _raced

    raced = _raced(cost)
    if raced is not None:
        return int(raced.rollouts)
    inner = cost.cost if isinstance(cost, Screened) else cost
    simulated = cost.evaluated - cost.screened if isinstance(cost, Screened) else evaluations
    return int(simulated * len(inner.scenarios))


#: The held-out set of the robust-vs-nominal comparison: the README command's ranges and moves,
#: drawn with a seed neither run tunes on, more models than either run sees.
HELDOUT_SEED, HELDOUT_MODELS = 4242, 24


def heldout_worst(gains: dict[str, list[float]]) -> dict[str, float]:
    """Each gain set's worst ISE over a held-out draw of perturbed UR5 models and tasks."""
    from dataclasses import replace

    from pidga.tuning.objective import Objective
    from pidga.tuning.robust import RobustConfig, RobustCost
    from pidga.tuning.scenarios import draw

    prob, config, _ = problem([])
    space = replace(config.robust.space, samples=HELDOUT_MODELS)
    scenarios = draw(prob.preset.robot, prob.task, space, seed=HELDOUT_SEED)
    sim = replace(prob.sim, record=False, integrals=("ise",))
    ise = Objective(metric="ise", velocity_weight=0.0)
    cost = RobustCost(prob.preset.robot, scenarios, RobustConfig(space, "worst"), config.controller, sim, ise)
    costs, _ = cost.rows(np.array(list(gains.values()), dtype=float))
    return {label: float(c.max()) for label, c in zip(gains, costs, strict=True)}


def nominal_run(max_seconds: float, seed: int) -> dict[str, Any]:
    """``pidga tune --robot ur5`` (the nominal default: CMA-ES, its own stopping rule) given
    ``max_seconds`` of search."""
    from pidga.cli import build_parser
    from pidga.cli.options import resolve_problem
    from pidga.cli.search import tune_config_from

    args = build_parser().parse_args(["tune", "--robot", "ur5", "--seed", str(seed), "--max-time", f"{max_seconds:g}"])
    prob = resolve_problem(args)
    result = pidga.tune(prob.preset, tune_config_from(args, prob), task=prob.task)
    return {"gains": result.best.gains.to_vector()[0].tolist(), "search_s": result.ga.elapsed,
            "generations": result.ga.generations, "stop_reason": result.ga.stop_reason}  # fmt: skip


def floor_keys(repeats: int) -> dict[str, float]:
    """One generation's rows against the bare ABA of the same rows, and on one thread against two."""
    from pidga.tuning.distributed import thread_pool
    from pidga.tuning.objective import Objective
    from pidga.tuning.robust import RobustCost
    from pidga.tuning.scenarios import draw, variant_robot

    prob, config, _ = problem([])
    robot, robust, B = prob.preset.robot, config.robust, 20
    scenarios = draw(robot, prob.task, robust.space)
    sim = pidga.SimConfig(record=False, integrals=("ise",), threads=1)
    serial = RobustCost(robot, scenarios, robust, config.controller, sim, Objective())
    pool = thread_pool(2)
    spread = RobustCost(robot, scenarios, robust, config.controller, sim, Objective(), pool)
    x = population(robot, B).to_vector()
    np.testing.assert_array_equal(serial.rows(x)[0], spread.rows(x)[0])  # the same costs either way
    steps = [round(s.task.duration / sim.dt) for s in scenarios]
    models = [variant_robot(robot, s.variant) for s in scenarios]
    pin_floors = [floor_fn(m, B, k, threads=1) for m, k in zip(models, steps, strict=True)]
    native_floors = [native_floor_fn(m, B, k) for m, k in zip(models, steps, strict=True)]
    _, _, ratio = paired(lambda: [f() for f in pin_floors], lambda: serial.rows(x), repeats)
    _, _, native_ratio = paired(lambda: [f() for f in native_floors], lambda: serial.rows(x), repeats)
    one, two, _ = paired(lambda: serial.rows(x), lambda: spread.rows(x), repeats)
    pool.shutdown(wait=True)
    key = f"ur5_s{len(scenarios)}_b{B}"
    return {
        f"floor_ratio_robust_{key}": ratio,
        f"native_floor_ratio_robust_{key}": native_ratio,
        f"cores_speedup_robust_{key}": one / two,
        f"generation_rows_s_robust_{key}": one,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--runs", type=int, default=2, help="runs to 1 %% (seeds 0, 1, ...; default 2)")
    ap.add_argument("--max-seconds", type=float, default=900.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip-floor", action="store_true")
    ap.add_argument("--make-reference", action="store_true", help="run the long reference run and store it")
    ap.add_argument("--optimizer", help="the runs to 1 %% with this --optimizer (keys get its name)")
    ap.add_argument("--early-stop", action="store_true",
                    help="racing inside rollouts, RobustConfig.early_stop (keys get _early_stop)")  # fmt: skip
    args = ap.parse_args(argv)
    extra = ["--optimizer", args.optimizer] if args.optimizer else []
    tag = (f"_{args.optimizer}" if args.optimizer else "") + ("_early_stop" if args.early_stop else "")
    if args.make_reference:
        run = search(REFERENCE_ARGS, None, float("inf"))
        data = {"best_cost": run["best_cost"], "gains": run["gains"], "generations": run["generations"],
                "search_s": run["search_s"], "feasible_tuning": run["feasible_tuning"],
                "feasible_holdout": run["feasible_holdout"],
                "command": "pidga tune " + " ".join(README + REFERENCE_ARGS),
                "made_by": "python benchmarks/bench_robust.py --make-reference"}  # fmt: skip
        REFERENCE.parent.mkdir(exist_ok=True)
        REFERENCE.write_text(json.dumps(data, indent=2) + "\n")
        print(json.dumps(data, indent=2))
        return 0
    reference = json.loads(REFERENCE.read_text())["best_cost"]
    out: dict[str, Any] = {"reference_cost_robust_ur5": reference}
    if not args.skip_floor:
        out.update(floor_keys(args.repeats))
    early = bool(args.early_stop)
    runs = [search(["--seed", str(seed), *extra], reference, args.max_seconds, early) for seed in range(args.runs)]
    out[f"runs_robust_ur5{tag}"] = runs
    hits = [r["hit"] for r in runs]
    for name in ("seconds", "rollouts", "generations", "evaluations") if runs else ():
        values = [h[name] for h in hits if h is not None and h[name] is not None]
        out[f"{name}_to_1pct_robust_ur5{tag}"] = float(np.median(values)) if len(values) == len(hits) else None
    if runs and all(h is not None for h in hits) and not tag:
        # What robustness bought: the robust default's gains at its 1 % point against the nominal
        # default's given the same search time, on models neither saw.
        ratios = []
        for seed, run in enumerate(runs):
            nominal = nominal_run(run["hit"]["seconds"], seed)
            worst = heldout_worst({"robust": run["hit"]["gains"], "nominal": nominal["gains"]})
            run["holdout_worst"], run["nominal"] = worst, nominal
            ratios.append(worst["robust"] / worst["nominal"])
        out["holdout_worst_ratio_robust_vs_nominal_ur5"] = float(np.median(ratios))
    if runs:
        shares = [h.get("cpu_utilisation") for h in hits if h is not None]
        out[f"cpu_utilisation_robust_ur5{tag}"] = float(np.median(shares)) if shares and None not in shares else None
        out[f"feasible_tuning_robust_ur5{tag}"] = all(r["feasible_tuning"] for r in runs)
        out[f"feasible_holdout_robust_ur5{tag}"] = all(r["feasible_holdout"] for r in runs)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
