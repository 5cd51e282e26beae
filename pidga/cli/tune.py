"""``pidga tune``: tune the gains and compare them with a baseline; its GA and output options.

The run itself (checkpoints, resume, interrupts, output files) is the library's
:class:`pidga.tuning.run.Run`; this module only turns options into a configuration and prints.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from pidga.cli.codes import NOT_SHIPPABLE, NOTHING_STABLE
from pidga.cli.margin_options import add_margin_options, add_stability_option
from pidga.cli.options import (
    PROBLEM_DEFAULTS,
    Problem,
    apply_config_file,
    effective_options,
    option,
    parse_gains,
    parse_int,
    resolve_problem,
)
from pidga.cli.problem_options import add_problem_options
from pidga.cli.progress import Progress
from pidga.cli.scenario_options import add_scenario_options
from pidga.cli.search import TUNE_DEFAULTS, add_ga_options, tune_config_from
from pidga.cli.tune_report import print_tune_report
from pidga.exceptions import ConfigError
from pidga.tuning.checkpoint import RUN_ONLY, load_checkpoint
from pidga.tuning.run import Run
from pidga.tuning.waiting import close_client, close_executor


def add_output_options(p: argparse.ArgumentParser) -> None:
    out = p.add_argument_group("output")
    out.add_argument("--out", help="folder for results.json and the figures")
    out.add_argument("--json", action="store_true", default=None, help="print the result as one JSON object")
    out.add_argument("--quiet", action="store_true", default=None, help="no progress line")
    out.add_argument("--config", help="TOML file setting any of these options (command-line options win)")
    out.add_argument(
        "--no-replay", action="store_true", default=None, help="do not write the Meshcat replay (replay.html)"
    )
    out.add_argument(
        "--export", help="also write the tuned gains as FORMAT[,FORMAT] into --out: ros2-jtc, ros2-pid, mjcf, drake"
    )
    d = p.add_argument_group("distributed evaluation")
    d.add_argument(
        "--workers",
        help="parallel chunks per generation, on threads (native dynamics) or else worker processes: N, "
        "0 (serial), or auto (default: one per idle core when a generation takes long enough to pay for them)",
    )
    d.add_argument("--scheduler", help="evaluate each generation on the Dask scheduler at ADDRESS (pidga[dist])")


def make_executor(
    args: argparse.Namespace, problem: Problem, population: int, generations: int = 1000
) -> tuple[Any, Any, int | None]:
    """(executor, dask client, chunks) from ``--workers`` / ``--scheduler``; Nones for serial.

    ``--workers auto`` (the default) uses one chunk runner per idle core when a generation is
    long enough to pay for it (:func:`pidga.tuning.distributed.auto_workers`): threads of this process
    with the native batch dynamics, else persistent worker processes; ``0`` is serial."""
    workers = option(args, "workers", TUNE_DEFAULTS)
    scheduler = option(args, "scheduler", TUNE_DEFAULTS)
    if scheduler is not None:
        if str(workers).strip().lower() != "auto":
            raise ConfigError("--workers", "give either --workers or --scheduler, not both")
        from pidga.tuning.distributed import dask_executor

        executor, client = dask_executor(str(scheduler))
        n = max(1, len(client.scheduler_info().get("workers", {})))  # type: ignore[attr-defined]
        return executor, client, n
    from pidga.tuning.distributed import auto_workers, local_pool

    if str(workers).strip().lower() == "auto":
        n = auto_workers(problem.preset.robot, problem.task, problem.sim, population, generations)
    else:
        n = parse_int(workers, "--workers", 0)
    if n == 0:
        return None, None, None
    return local_pool(problem.preset.robot, problem.sim, n), None, None


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    progress: list[Progress] = []
    try:
        return _run(args, parser, progress)
    finally:
        for p in progress:  # a pending status line is not printed after an error
            p._cancel()


def _run(args: argparse.Namespace, parser: argparse.ArgumentParser, made: list[Progress]) -> int:
    from pidga.tuning.tune import tune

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
    quiet = bool(option(args, "quiet", TUNE_DEFAULTS)) or bool(option(args, "json", TUNE_DEFAULTS))
    progress = Progress(enabled=not quiet, total=0)
    made.append(progress)
    progress.say(f"loading {option(args, 'robot', PROBLEM_DEFAULTS)} ...")
    problem = resolve_problem(args)
    config = tune_config_from(args, problem)
    progress.total = config.ga.max_generations
    progress.say(f"{problem.preset.robot.name}: preparing the simulator (compiled on first use) ...")
    baseline_text = option(args, "baseline", TUNE_DEFAULTS)
    baseline_file = option(args, "baseline_from", TUNE_DEFAULTS)
    if baseline_file is not None:
        if baseline_text is not None:
            raise ConfigError("--baseline-from", "give either --baseline or --baseline-from, not both")
        from pidga.deploy.importer import read_gains

        baseline = read_gains(baseline_file, problem.preset.robot.joint_names)
        label = f"from {Path(baseline_file).name}"
    else:
        baseline = parse_gains(baseline_text, problem, "--baseline")
        label = problem.preset.baseline_label if baseline_text is None else "baseline"
    if option(args, "seed_population", TUNE_DEFAULTS):
        if config.optimizer is not None:
            raise ConfigError("--seed-population", "only the GA takes a seed population (drop --optimizer)")
        _check_in_bounds(baseline, config, problem.preset.robot.joint_names)
        config = replace(config, seed_population=baseline.to_vector())
        print(f"pidga: note: warm start: the GA's first generation holds the baseline '{label}'", file=sys.stderr)
    exports = option(args, "export", TUNE_DEFAULTS)
    formats = []
    if exports is not None:
        from pidga.cli.export import parse_formats

        formats = parse_formats(exports)
        if option(args, "out", TUNE_DEFAULTS) is None:
            raise ConfigError("--export", "needs --out, the folder the files are written to")
        _check_exports(formats, problem, baseline)
    options = effective_options(args, PROBLEM_DEFAULTS, TUNE_DEFAULTS)
    out = option(args, "out", TUNE_DEFAULTS)
    html = getattr(args, "html", None)
    if html:
        from pidga.cli.view import check_html_path

        check_html_path(html)
    tuning = Run(
        out,
        options=options,
        interrupt_out=None if out else "pidga-tune-interrupted",
        handle_signals=True,
        progress=[progress],
        replay=not option(args, "no_replay", TUNE_DEFAULTS),
        command=getattr(args, "command_line", None),
    )
    executor, client, chunks = make_executor(args, problem, config.ga.population, config.ga.max_generations)
    if not quiet:
        from pidga.tuning.distributed import generation_size, generation_workload
        from pidga.tuning.tune import racing_selection, resolve_optimizer

        def say_workload() -> None:
            rollouts, seconds = generation_workload(problem.preset.robot, problem.task, config)
            count = chunks or next((getattr(executor, k) for k in ("pidga_workers", "_max_workers", "workers")
                                    if getattr(executor, k, None)), None)  # fmt: skip
            runners = f", spread over {count} runner{'s' * (count != 1)}" if executor is not None and count else ""
            size = generation_size(config, 3 * problem.preset.robot.n)
            per = rollouts // size
            scenarios = f" x {per} scenarios" if per > 1 else ""
            n = problem.preset.robot.n
            raced = per > 1 and racing_selection(resolve_optimizer(problem.preset, config), n) is not None
            scenarios += "; racing simulates most individuals on a few of them" if raced else ""
            text = f"a generation costs at most {rollouts:,} rollouts ({size} individuals{scenarios})"
            print(f"pidga: {text}, about {seconds:.2g} s of simulation on one core{runners}", file=sys.stderr)

        tuning.on_start.append(say_workload)
    baselines = {label: baseline}
    if problem.preset.name == "paper" and baseline_text is None and baseline_file is None:
        from pidga.control.gains import Gains
        from pidga.tuning.presets import PAPER_GA, PAPER_GA_LABEL

        baselines[PAPER_GA_LABEL] = Gains.from_vector(PAPER_GA, problem.preset.robot.n)  # said beside PID1
    finished = False
    try:
        if option(args, "compare_nominal", TUNE_DEFAULTS):
            baselines[NOMINAL_LABEL] = _tune_nominal(problem, config, executor, chunks, progress)
        result = tune(
            problem.preset,
            config,
            task=problem.task,
            baselines=baselines,
            executor=executor,
            chunks=chunks,
            resume=resume if resume is not None else False,
            run=tuning,
        )
        finished = True
    except KeyboardInterrupt:
        if not tuning.interrupts.requested:
            raise
        # Stopped within the first generation, or at once by a second signal.
        first = " in the first generation; nothing to resume" if tuning.finished == 0 else ""
        print(f"pidga: interrupted{first}", file=sys.stderr)
        return tuning.interrupts.exit_code  # 130 for Ctrl-C, 143 for SIGTERM
    finally:
        progress.close()
        if executor is not None:
            # Never waiting on a worker that does not answer; after a fault what is still out
            # is dropped (Dask's executor waits for every future, and a cluster without workers
            # runs none).
            close_executor(executor, finished)
        if client is not None:
            close_client(client, finished)
    written = list(result.written)
    if formats and not result.interrupted:
        # A signal after the search (while the files were written) still gets every output it
        # is told of: the exports are a second's work from the results just written.
        written += _write_exports(formats, result, problem, Path(str(out)))
    if option(args, "json", TUNE_DEFAULTS):
        print(json.dumps(tuning.payload(result, config, problem.task), indent=2))
    else:
        print_tune_report(result, problem, written)
    for note in result.warnings:
        print(f"pidga: warning: {note}", file=sys.stderr)
    if (getattr(args, "view", None) or html) and not result.interrupted and not tuning.interrupts.requested:
        from pidga.cli.view import show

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
    if tuning.interrupts.requested:  # the signal came after the search, while the files were written
        where = tuning.out or tuning.interrupt_out
        print(f"pidga: interrupted after the search had finished; every output in {where} is complete", file=sys.stderr)
        return tuning.interrupts.exit_code
    if option(args, "widen_bounds", TUNE_DEFAULTS) and not result.interrupted:
        wider = widened_bounds(args, problem, config, result.best.gains.to_vector()[0])
        if wider is not None:
            return rerun_wider(args, parser, wider)
    if result.best.metrics.get("diverged"):
        print("pidga: error: no gain set stayed stable: the tuned gains diverged too", file=sys.stderr)
        return NOTHING_STABLE
    # Gains that are unstable, or whose oscillation does not die out over the long horizon, fail
    # the run; gains that only miss a margin are MARGINAL in the table and the warnings.
    entry = (result.stability or {}).get("tuned")
    if entry and (entry["linear"]["verdict"] == "unstable" or entry["growth"]["verdict"] != "ok"):
        print(f"pidga: error: the tuned gains are {entry['verdict'].upper()} (results written; see the warnings)",
              file=sys.stderr)  # fmt: skip
        return NOT_SHIPPABLE
    return 0


#: The label of the gains ``--compare-nominal`` tunes on the nominal scenario only.
NOMINAL_LABEL = "tuned on nominal"


def _tune_nominal(problem: Problem, config: Any, executor: Any, chunks: Any, progress: Progress) -> Any:
    """The gains the same search finds on the nominal task and model alone (same budget and seed)."""
    from pidga.tuning.tune import tune

    if config.robust is None:
        raise ConfigError("--compare-nominal", "compares robust with nominal tuning: give scenarios (--payload, ...)")
    progress.say("tuning on the nominal model first, for --compare-nominal ...")
    nominal = tune(problem.preset, replace(config, robust=None), task=problem.task, baselines={},
                   executor=executor, chunks=chunks, run=Run(figures=False, replay=False))  # fmt: skip
    return nominal.best.gains


#: How far ``--widen-bounds`` moves a bound the tuned gains ended on.
WIDEN = 4.0


def widened_bounds(args: argparse.Namespace, problem: Problem, config: Any, x: np.ndarray) -> str | None:
    """The ``--bounds`` text of a re-run with every bound the gains ``x`` hit moved
    :data:`WIDEN` times out (an upper bound of 0 to 1), or ``None`` when none was hit."""
    from pidga.tuning.diagnostics import TERMS, on_bounds

    hits = on_bounds(x, config.lower, config.upper)
    if not hits:
        return None
    names = problem.preset.robot.joint_names
    items = []
    for j, t, side in hits:
        lo, hi = float(config.lower[j, t]), float(config.upper[j, t])
        lo, hi = (lo, hi * WIDEN if hi > 0 else 1.0) if side == "upper" else (lo / WIDEN, hi)
        items.append(f"{names[j]}.{TERMS[t]}={lo:.6g}:{hi:.6g}")
    given = option(args, "bounds", TUNE_DEFAULTS)
    if given is not None and "=" not in str(given):  # one box for every gain: spell it per term first
        given = ",".join(f"{term}={given}" for term in TERMS)
    # A JOINT.TERM the user gave and the re-run widens is written once, widened.
    widened = {item.split("=", 1)[0] for item in items}
    parts = [part for part in str(given or "").split(",") if part.strip()]
    kept = [part for part in parts if part.split("=", 1)[0].strip() not in widened]
    return ",".join(kept + items)


def rerun_wider(args: argparse.Namespace, parser: argparse.ArgumentParser, bounds: str) -> int:
    """Tune again with ``bounds``, into ``OUT/widened`` (once: the re-run does not widen again)."""
    out = option(args, "out", TUNE_DEFAULTS)
    target = None if out is None else str(Path(str(out)) / "widened")
    print(
        f"pidga: note: re-running with wider bounds {bounds}" + (f" into {target}" if target else ""), file=sys.stderr
    )
    again = argparse.Namespace(**{**vars(args), "bounds": bounds, "widen_bounds": False, "out": target, "resume": None})
    return run(again, parser)


def _check_in_bounds(gains: Any, config: Any, joint_names: Any) -> None:
    """The seed gains must lie in the search box: name the first joint and term that does not."""
    x = gains.to_vector()[0].reshape(-1, 3)
    for j, t in zip(*np.nonzero((x < config.lower) | (x > config.upper)), strict=True):
        term = ("kp", "ki", "kd")[t]
        raise ConfigError(
            "--seed-population",
            f"joint {joint_names[j]} {term} = {x[j, t]:g} is outside the bounds "
            f"[{config.lower[j, t]:g}, {config.upper[j, t]:g}]; widen them with --bounds",
        )


def _check_exports(formats: list[str], problem: Problem, baseline: Any) -> None:
    """Refuse a law mismatch before the run, not after it."""
    from pidga.deploy.export import export_gains, gain_set

    for fmt in formats:
        try:
            export_gains(
                fmt,
                gain_set(problem.preset.robot, baseline, problem.controller, integrator=problem.sim.integrator),
                dt=problem.sim.dt,
            )
        except ConfigError as exc:
            raise ConfigError("--export", exc.problem) from None


def _write_exports(formats: list[str], result: Any, problem: Problem, out: Path) -> list[Path]:
    from pidga.cli.export import write_export
    from pidga.deploy.export import FILENAME, gain_set

    source = gain_set(problem.preset.robot, result.best.gains, problem.controller, integrator=problem.sim.integrator)
    return [write_export(f, source, out / FILENAME[f], None, False, problem.sim.dt) for f in formats]


def add_parser(sub: Any) -> None:
    p = sub.add_parser("tune", help="tune the gains with the GA and compare them with a baseline")
    add_problem_options(p)
    add_ga_options(p)
    add_scenario_options(p)
    add_margin_options(p)
    add_stability_option(p)
    add_output_options(p)
    p.add_argument("--resume", help="continue the interrupted run whose checkpoint is in this folder")
    from pidga.cli.view import add_view_options

    add_view_options(p, standalone=False)
    p.set_defaults(func=lambda a: run(a, p))
