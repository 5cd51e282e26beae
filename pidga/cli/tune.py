"""``pidga tune``: tune the gains and compare them with a baseline; its GA and output options.

The run itself (checkpoints, resume, interrupts, output files) is the library's
:class:`pidga.run.Run`; this module only turns options into a configuration and prints.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ..checkpoint import RUN_ONLY, load_checkpoint
from ..exceptions import ConfigError
from ..ga import (
    BlendCrossover,
    Crossover,
    GAConfig,
    GaussianMutation,
    Mutation,
    PolynomialMutation,
    Rank,
    Roulette,
    SBXCrossover,
    Selection,
    Tournament,
)
from ..run import Run
from ..tune import METRICS, Objective, TuneConfig
from .options import (
    PROBLEM_DEFAULTS,
    Problem,
    add_problem_options,
    apply_config_file,
    effective_options,
    option,
    parse_bounds,
    parse_gains,
    parse_int,
    parse_number,
    resolve_problem,
)
from .tables import format_rows

TUNE_DEFAULTS: dict[str, Any] = {
    "seed": "0",
    "population": "20",
    "generations": "1000",
    "crossover_prob": "0.6",
    "mutation_prob": "0.4",
    "elitism": "2",
    "selection": "tournament",
    "tournament_size": "3",
    "crossover": "blend",
    "blend_alpha": "0.5",
    "sbx_eta": "15",
    "mutation": "polynomial",
    "mutation_eta": "20",
    "mutation_scale": "0.1",
    "stall_generations": "100",
    "tolerance": "1e-6",
    "target_cost": None,
    "max_time": None,
    "bounds": None,
    "objective": "ise",
    "effort_weight": "0",
    "overshoot_weight": "0",
    "baseline": None,
    "out": None,
    "json": False,
    "quiet": False,
    "workers": "auto",
    "scheduler": None,
    "view": False,
    "html": None,
    "time_scale": "1",
    "geometry": "auto",
    "port": None,
}


SELECTIONS = ("tournament", "rank", "roulette")


CROSSOVERS = ("blend", "sbx")


MUTATIONS = ("polynomial", "gaussian")


def add_ga_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("genetic algorithm (defaults: the paper's)")
    g.add_argument("--seed", help="random seed; the same seed gives the same result (default 0)")
    g.add_argument("--population", help="individuals per generation (default 20)")
    g.add_argument("--generations", help="maximum generations (default 1000)")
    g.add_argument("--crossover-prob", help="probability a pair is crossed (default 0.6)")
    g.add_argument("--mutation-prob", help="probability a child is mutated (default 0.4)")
    g.add_argument("--elitism", help="best individuals kept unchanged (default 2)")
    g.add_argument("--selection", choices=SELECTIONS, help="parent selection (default tournament)")
    g.add_argument("--tournament-size", help="tournament size (default 3)")
    g.add_argument("--crossover", choices=CROSSOVERS, help="crossover (default blend, BLX-alpha)")
    g.add_argument("--blend-alpha", help="BLX alpha (default 0.5)")
    g.add_argument("--sbx-eta", help="SBX distribution index (default 15)")
    g.add_argument("--mutation", choices=MUTATIONS, help="mutation (default polynomial)")
    g.add_argument("--mutation-eta", help="polynomial mutation index (default 20)")
    g.add_argument("--mutation-scale", help="Gaussian mutation sigma as a fraction of the range (default 0.1)")
    g.add_argument(
        "--stall-generations", help="stop as converged after this many generations without progress (default 100)"
    )
    g.add_argument("--tolerance", help="relative improvement that counts as progress (default 1e-6)")
    g.add_argument("--target-cost", help="stop when the best cost reaches this")
    g.add_argument("--max-time", help="wall-time limit [s]")
    o = p.add_argument_group("objective and bounds")
    o.add_argument("--objective", choices=METRICS, help="integral error cost (default ise, the paper's)")
    o.add_argument("--effort-weight", help="weight of int tau^2 dt added to the cost (default 0)")
    o.add_argument("--overshoot-weight", help="weight per percent overshoot added to the cost (default 0)")
    o.add_argument(
        "--bounds",
        help="gain bounds: LOW:HIGH for all, or kp=LOW:HIGH,ki=...,kd=... "
        "(default: paper [0,100]; else from the robot)",
    )
    o.add_argument("--baseline", help="baseline gains to compare against, Kp1,Ki1,Kd1,... (default: the preset's)")


def add_output_options(p: argparse.ArgumentParser) -> None:
    out = p.add_argument_group("output")
    out.add_argument("--out", help="folder for results.json and the figures")
    out.add_argument("--json", action="store_true", default=None, help="print the result as one JSON object")
    out.add_argument("--quiet", action="store_true", default=None, help="no progress line")
    out.add_argument("--config", help="TOML file setting any of these options (command-line options win)")
    d = p.add_argument_group("distributed evaluation")
    d.add_argument(
        "--workers",
        help="local worker processes per generation: N, 0 (serial), or auto (default: one per idle core "
        "when a generation takes long enough to pay for them)",
    )
    d.add_argument("--scheduler", help="evaluate each generation on the Dask scheduler at ADDRESS (pidga[dist])")


def ga_config_from(args: argparse.Namespace, defaults: dict[str, Any] = TUNE_DEFAULTS) -> GAConfig:
    def num(name: str) -> float:
        return parse_number(option(args, name, defaults), "--" + name.replace("_", "-"))

    def whole(name: str, minimum: int = 0) -> int:
        return parse_int(option(args, name, defaults), "--" + name.replace("_", "-"), minimum)

    selection: Selection
    name = option(args, "selection", defaults)
    if name == "tournament":
        selection = Tournament(size=whole("tournament_size", 1))
    elif name == "rank":
        selection = Rank()
    else:
        selection = Roulette()
    crossover: Crossover
    if option(args, "crossover", defaults) == "blend":
        crossover = BlendCrossover(alpha=num("blend_alpha"))
    else:
        crossover = SBXCrossover(eta=num("sbx_eta"))
    mutation: Mutation
    if option(args, "mutation", defaults) == "polynomial":
        mutation = PolynomialMutation(eta=num("mutation_eta"))
    else:
        mutation = GaussianMutation(scale=num("mutation_scale"))
    target = option(args, "target_cost", defaults)
    max_time = option(args, "max_time", defaults)
    return GAConfig(
        population=whole("population", 2),
        max_generations=whole("generations", 1),
        crossover_prob=num("crossover_prob"),
        mutation_prob=num("mutation_prob"),
        elitism=whole("elitism"),
        selection=selection,
        crossover=crossover,
        mutation=mutation,
        stall_generations=whole("stall_generations"),
        tolerance=num("tolerance"),
        target_cost=None if target is None else parse_number(target, "--target-cost"),
        max_time=None if max_time is None else parse_number(max_time, "--max-time"),
    )


def tune_config_from(
    args: argparse.Namespace, problem: Problem, defaults: dict[str, Any] = TUNE_DEFAULTS
) -> TuneConfig:
    preset = problem.preset
    lower, upper = preset.lower.copy(), preset.upper.copy()
    bounds = option(args, "bounds", defaults)
    if bounds is not None:
        lo, hi = parse_bounds(bounds, preset.robot.n)
        given = ~np.isnan(lo)
        lower[given], upper[given] = lo[given], hi[given]
        bad = np.argwhere(lower > upper)
        if bad.size:
            j, t = bad[0]
            raise ConfigError("--bounds", f"joint {preset.robot.joint_names[j]} {('kp', 'ki', 'kd')[t]}: low > high")
    objective = Objective(
        metric=str(option(args, "objective", defaults)),
        effort_weight=parse_number(option(args, "effort_weight", defaults), "--effort-weight"),
        overshoot_weight=parse_number(option(args, "overshoot_weight", defaults), "--overshoot-weight"),
    )
    return TuneConfig(
        lower=lower,
        upper=upper,
        ga=ga_config_from(args, defaults),
        objective=objective,
        sim=problem.sim,
        controller=problem.controller,
        seed=parse_int(option(args, "seed", defaults), "--seed"),
    )


class Progress:
    """A one-line progress display on stderr, only on a terminal."""

    def __init__(self, enabled: bool, total: int) -> None:
        self.enabled = enabled
        self.total = total

    def __call__(self, ga: Any) -> None:
        if self.enabled:
            best = ga.costs[0] if ga.costs is not None else math.nan
            sys.stderr.write(
                f"\rgeneration {ga.generation}/{self.total}  best {best:.6g}  evaluations {ga.evaluations}"
            )
            sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


def make_executor(
    args: argparse.Namespace, problem: Problem, population: int, generations: int = 1000
) -> tuple[Any, Any, int | None]:
    """(executor, dask client, chunks) from ``--workers`` / ``--scheduler``; Nones for serial.

    ``--workers auto`` (the default) starts one persistent worker process per idle core when a
    generation is long enough to pay for it (:func:`pidga.distributed.auto_workers`); ``0`` is
    serial, in this process."""
    workers = option(args, "workers", TUNE_DEFAULTS)
    scheduler = option(args, "scheduler", TUNE_DEFAULTS)
    if scheduler is not None:
        if str(workers).strip().lower() != "auto":
            raise ConfigError("--workers", "give either --workers or --scheduler, not both")
        from ..distributed import dask_executor

        executor, client = dask_executor(str(scheduler))
        n = max(1, len(client.scheduler_info().get("workers", {})))  # type: ignore[attr-defined]
        return executor, client, n
    from ..distributed import auto_workers, process_pool

    if str(workers).strip().lower() == "auto":
        n = auto_workers(problem.preset.robot, problem.task, problem.sim, population, generations)
    else:
        n = parse_int(workers, "--workers", 0)
    if n == 0:
        return None, None, None
    return process_pool(n), None, None


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from ..tune import tune

    apply_config_file(args, parser)
    resume = getattr(args, "resume", None)
    if resume is not None:
        if not str(resume).strip():
            raise ConfigError("--resume", "must name the folder of the run to continue")
        stored = load_checkpoint(resume).get("options") or {}
        for key, value in stored.items():
            dest = key.replace("-", "_")
            if key not in RUN_ONLY and getattr(args, dest, None) is None:
                setattr(args, dest, value)
        if args.out is None:
            args.out = resume
    problem = resolve_problem(args)
    config = tune_config_from(args, problem)
    baseline_text = option(args, "baseline", TUNE_DEFAULTS)
    baseline = parse_gains(baseline_text, problem, "--baseline")
    label = problem.preset.baseline_label if baseline_text is None else "baseline"
    options = effective_options(args, PROBLEM_DEFAULTS, TUNE_DEFAULTS)
    out = option(args, "out", TUNE_DEFAULTS)
    html = getattr(args, "html", None)
    if html:
        from .view import check_html_path

        check_html_path(html)
    quiet = bool(option(args, "quiet", TUNE_DEFAULTS)) or bool(option(args, "json", TUNE_DEFAULTS))
    progress = Progress(
        enabled=not quiet and sys.stdout.isatty() and sys.stderr.isatty(), total=config.ga.max_generations
    )
    tuning = Run(
        out,
        options=options,
        interrupt_out=None if out else "pidga-tune-interrupted",
        handle_signals=True,
        progress=[progress],
    )
    executor, client, chunks = make_executor(args, problem, config.ga.population, config.ga.max_generations)
    try:
        result = tune(
            problem.preset,
            config,
            task=problem.task,
            baselines={label: baseline},
            executor=executor,
            chunks=chunks,
            resume=resume if resume is not None else False,
            run=tuning,
        )
    finally:
        progress.close()
        if executor is not None:
            executor.shutdown(wait=True)
        if client is not None:
            client.close()  # type: ignore[attr-defined]
    written = list(result.written)
    if option(args, "json", TUNE_DEFAULTS):
        print(json.dumps(tuning.payload(result, config, problem.task), indent=2))
    else:
        print_tune_report(result, problem, written)
    if (getattr(args, "view", None) or html) and not result.interrupted:
        from .view import show

        labelled = [("tuned", result.best.gains)] + [(b.label, b.gains) for b in result.baselines]
        show(args, problem, labelled, html, serve_live=bool(getattr(args, "view", None)))
    if result.interrupted:
        where = tuning.out or tuning.interrupt_out
        print(
            f"pidga: interrupted after generation {result.ga.generations}; best so far in {where}/results.json; "
            f"continue with: pidga tune --resume {where}",
            file=sys.stderr,
        )
        return tuning.interrupts.exit_code
    return 0


def print_tune_report(result: Any, problem: Problem, written: list[Path]) -> None:
    rows = [("tuned", result.best.metrics)] + [(b.label, b.metrics) for b in result.baselines]
    ga = result.ga
    state = f"converged at generation {ga.converged_generation}" if ga.converged else f"stopped ({ga.stop_reason})"
    print(
        f"{problem.preset.robot.name}: {ga.generations} generations, {ga.evaluations} evaluations, "
        f"{state}, {result.elapsed:.1f} s"
    )
    g = result.best.gains
    print("tuned gains (Kp, Ki, Kd per joint):")
    for j, name in enumerate(result.joint_names):
        print(f"  {name}: {g.kp[0, j]:.6g}, {g.ki[0, j]:.6g}, {g.kd[0, j]:.6g}")
    print("gains vector: " + ",".join(f"{x:.6g}" for x in g.to_vector()[0]))
    print(format_rows(rows, "metrics on the task:"))
    for path in written:
        print(f"wrote {path}")


def add_parser(sub: Any) -> None:
    p = sub.add_parser("tune", help="tune the gains with the GA and compare them with a baseline")
    add_problem_options(p)
    add_ga_options(p)
    add_output_options(p)
    p.add_argument("--resume", help="continue the interrupted run whose checkpoint is in this folder")
    from .view import add_view_options

    add_view_options(p, standalone=False)
    p.set_defaults(func=lambda a: run(a, p))
