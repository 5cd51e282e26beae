"""``pidga compare``: several optimizers on the user's robot and task, same budget and seeds."""

from __future__ import annotations

import argparse
import copy
import json
import sys
from dataclasses import replace
from typing import Any

from pidga.cli.options import apply_config_file, option, parse_int, resolve_problem
from pidga.cli.problem_options import add_problem_options
from pidga.cli.search import OPTIMIZER_NAMES, TUNE_DEFAULTS, add_ga_options, optimizer_config_from, tune_config_from
from pidga.exceptions import ConfigError
from pidga.optim.comparison import Comparison
from pidga.outputs.results import atomic_write_json, jsonable
from pidga.tuning.compare import compare
from pidga.tuning.run import check_out_dir

#: Most seeds per method ``compare`` runs (each a whole search).
MAX_SEEDS = 1000
DEFAULTS = {"optimizers": "ga,cmaes,de,random", "seeds": "5", "budget": "2000", "out": None, "json": False}


def table(result: Comparison) -> str:
    """The comparison as a terminal table."""
    summary = result.summary((result.budget,))
    lines = [
        f"reference cost {result.reference:.6g} ({result.reference_source}); budget {result.budget} evaluations",
        f"{'method':<8} {'final (median)':>15} {'evals to 1% (best/median/worst)':>32} {'reached':>8} {'time s':>8}",
    ]
    for name, row in summary.items():
        best, med, worst = (row[f"evals_to_1pct_{k}"] for k in ("best", "median", "worst"))
        # A seed that never came within 1 % within the budget is "never"; so is the median when
        # half the seeds or more never did.
        evals = " / ".join("never" if x is None else str(int(x)) for x in (best, med, worst))
        lines.append(
            f"{name:<8} {row['final_cost_median']:>15.6g} {evals:>32} "
            f"{row['reached_1pct']:>3}/{row['seeds']:<4} {row['wall_median_s']:>8.2f}"
        )
    return "\n".join(lines)


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    apply_config_file(args, parser)
    names = [n.strip() for n in str(option(args, "optimizers", DEFAULTS)).split(",") if n.strip()]
    valid = [n for n in OPTIMIZER_NAMES if n != "auto"]  # compare names the methods themselves
    unknown = [n for n in names if n not in valid]
    if unknown or not names:
        raise ConfigError("--optimizers", f"unknown {unknown or 'empty list'} (valid: {', '.join(valid)})")
    seeds = parse_int(option(args, "seeds", DEFAULTS), "--seeds", 1)
    if seeds > MAX_SEEDS:
        raise ConfigError("--seeds", f"{seeds} seeds per method is more than pidga compares ({MAX_SEEDS})")
    budget = parse_int(option(args, "budget", DEFAULTS), "--budget", 1)
    out = option(args, "out", DEFAULTS)
    if out is not None:
        check_out_dir(out)
    problem = resolve_problem(args)
    # Every method runs for the whole budget: no stall or generation limit cuts one short.
    args.stall_generations, args.generations = "0", str(10**6)
    config = tune_config_from(copy.copy(args), problem)  # (it records its choices in the copy)
    methods: dict[str, Any] = {}
    for name in names:
        method_args = copy.copy(args)  # the same options, this method's name
        method_args.optimizer = name
        methods[name] = optimizer_config_from(method_args, config.ga)
    quiet = bool(option(args, "json", DEFAULTS))
    result = compare(
        problem.preset.robot,
        problem.task,
        replace(config, optimizer=None),
        methods,
        list(range(seeds)),
        budget,
        progress=None if quiet else lambda t: print(f"{t.optimizer} seed {t.seed}: {t.best[-1]:.6g}", file=sys.stderr),
    )
    summary = {"reference": result.reference, "reference_source": result.reference_source, "budget": budget}
    summary["methods"] = result.summary((budget,))
    if out is not None:
        from pidga.outputs.plots import plot_comparison, save_figure
        from pidga.outputs.report import compare_report

        paths = [atomic_write_json(check_out_dir(out) / "comparison.json", summary)]
        paths.append(
            save_figure(plot_comparison(result, f"{problem.preset.robot.name}: optimizers"), f"{out}/comparison.png")
        )
        paths.append(compare_report(out, problem.preset.robot.name, table(result), getattr(args, "command_line", "")))
    if quiet:
        print(json.dumps(jsonable(summary), indent=2))
    else:
        print(table(result))
        for path in paths if out is not None else []:
            print(f"wrote {path}")
    return 0


def add_parser(sub: Any) -> None:
    p = sub.add_parser("compare", help="run several optimizers with the same budget and seeds and compare them")
    add_problem_options(p)
    add_ga_options(p, tune=False)
    c = p.add_argument_group("comparison")
    c.add_argument("--optimizers", help="comma list of ga, cmaes, de, random (default all)")
    c.add_argument("--seeds", help="seeds per method, 0..N-1 (default 5)")
    c.add_argument("--budget", help="evaluations per run (default 2000)")
    c.add_argument("--out", help="folder for comparison.json, comparison.png and report.html")
    c.add_argument("--json", action="store_true", default=None, help="print the summary as JSON")
    c.add_argument("--config", help="TOML file setting any of these options")
    p.set_defaults(func=lambda a: run(a, p))


__all__ = ["DEFAULTS", "TUNE_DEFAULTS", "add_parser", "run", "table"]
