"""``pidga reproduce``: the paper's study in one command, its table and its figures."""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from typing import Any

from pidga.cli.options import PROBLEM_DEFAULTS, effective_options, option, resolve_problem
from pidga.cli.progress import Progress
from pidga.cli.tables import format_rows
from pidga.cli.tune import TUNE_DEFAULTS, make_executor, tune_config_from
from pidga.control.controller import Gains
from pidga.outputs.results import atomic_write_text, jsonable, package_versions, task_dict, urdf_hash
from pidga.tuning.checkpoint import describe
from pidga.tuning.presets import PAPER_GA, PAPER_GA_LABEL
from pidga.tuning.record import evaluation_dict, tune_result_dict
from pidga.tuning.run import Run, check_out_dir, write_results
from pidga.tuning.tune import tune
from pidga.tuning.waiting import close_executor


def run(args: argparse.Namespace) -> int:
    """The paper's study: GA with the paper's settings, then PID1 / paper GA / pidga tuned."""
    out = check_out_dir(str(option(args, "out", {"out": "pidga-reproduce"})))
    problem = resolve_problem(argparse.Namespace(**{k: None for k in PROBLEM_DEFAULTS}))
    # The paper's objective as the paper has it: ISE alone, no margin constraints (the default
    # `pidga tune` of the same arm searches with them, as for every robot).
    config = replace(tune_config_from(args, problem), stability="off")
    quiet = bool(option(args, "quiet", TUNE_DEFAULTS)) or bool(option(args, "json", TUNE_DEFAULTS))
    progress = Progress(enabled=not quiet, total=config.ga.max_generations)
    executor, _, chunks = make_executor(args, problem, config.ga.population, config.ga.max_generations)
    finished = False
    try:
        result = tune(
            problem.preset,
            config,
            task=problem.task,
            baselines={"PID1": problem.preset.baseline, PAPER_GA_LABEL: Gains.from_vector(PAPER_GA, 2)},
            executor=executor,
            chunks=chunks,
            run=Run(progress=[progress]),
        )
        finished = True
    finally:
        progress.close()
        if executor is not None:
            close_executor(executor, finished)  # never wait on a worker that does not answer
    paper = result.baselines[1]
    rows = [("PID1", result.baselines[0].metrics), ("paper GA", paper.metrics), ("pidga", result.best.metrics)]
    stability = result.stability or {}
    verdicts = {label: stability[key]["verdict"] for label, key in
                (("PID1", "PID1"), ("paper GA", PAPER_GA_LABEL), ("pidga", "tuned")) if key in stability}  # fmt: skip
    ga = result.ga
    ise = [float(row["ise"]) for _, row in rows]  # type: ignore[arg-type]
    lines = [
        "Reproduction of 'Optimize the parameters of the PID controller using genetic algorithm "
        "for robot manipulators'",
        f"task: q0 = [pi, pi/2] -> [pi/2, pi], {problem.task.duration:g} s, "
        f"dt = {problem.sim.dt:g} s ({problem.sim.integrator})",
        f"GA: population {config.ga.population}, crossover {config.ga.crossover_prob}, "
        f"mutation {config.ga.mutation_prob}, "
        f"bounds [0, 100], seed {config.seed}: {ga.generations} generations, {ga.evaluations} evaluations, "
        + (f"converged at generation {ga.converged_generation}" if ga.converged else f"stopped ({ga.stop_reason})")
        + f", {result.elapsed:.1f} s",
        "",
        "gains (Kp1, Ki1, Kd1, Kp2, Ki2, Kd2):",
        "  PID1     " + ", ".join(f"{x:g}" for x in problem.preset.baseline.to_vector()[0]),
        "  paper GA " + ", ".join(f"{x:g}" for x in PAPER_GA),
        "  pidga    " + ", ".join(f"{x:.4g}" for x in result.best.gains.to_vector()[0]),
        "",
        format_rows(rows, "metrics:", verdicts),
        "",
        f"ISE: PID1 {ise[0]:.4f}, paper GA {ise[1]:.4f}, pidga {ise[2]:.4f} "
        f"({100 * (1 - ise[2] / ise[1]):.1f} % below the paper's GA gains)",
    ]
    table = "\n".join(lines)
    payload = tune_result_dict(result)
    payload["task"] = task_dict(problem.task, problem.sim)
    payload["config"] = effective_options(args, TUNE_DEFAULTS)
    payload["urdf_sha256"] = urdf_hash(problem.preset.robot.urdf_xml)
    payload["versions"] = package_versions()
    payload["paper_ga"] = evaluation_dict(paper)
    payload["controller"] = describe(problem.controller)
    payload["limits"] = jsonable(
        {"effort": problem.preset.robot.effort_limit, "velocity": problem.preset.robot.velocity_limit}
    )
    payload["command"] = getattr(args, "command_line", None)
    payload["robot_name"] = problem.preset.robot.name
    evaluated = [("PID1", problem.preset.baseline), ("paper GA", paper.gains), ("pidga", result.best.gains)]
    written = write_results(
        out, payload, problem.preset.robot, problem.task, problem.controller, problem.sim, evaluated, ga
    )
    written.append(atomic_write_text(out / "table.txt", table + "\n"))
    if option(args, "json", TUNE_DEFAULTS):
        print(json.dumps(payload, indent=2))
    else:
        print(table)
        for path in written:
            print(f"wrote {path}")
    return 0


def add_parser(sub: Any) -> None:
    p = sub.add_parser("reproduce", help="the paper's study in one command: table and figures")
    p.add_argument("--out", help="output folder (default pidga-reproduce)")
    p.add_argument("--seed", help="random seed (default 0)")
    p.add_argument("--generations", "--max-generations", dest="generations",
                   help="maximum generations (default 1000, the paper's; the library's max_generations)")  # fmt: skip
    p.add_argument("--json", action="store_true", default=None, help="print the result as one JSON object")
    p.add_argument("--quiet", action="store_true", default=None, help="no progress line")
    p.add_argument(
        "--workers",
        help="parallel chunks per generation (threads, or processes without the native dynamics): "
        "N, 0 (serial) or auto (default)",
    )
    p.set_defaults(func=run)
