"""Tuning: an optimizer searching PID gains of any robot, one batched simulation per generation.

The chromosome is the paper's: ``Kp1, Ki1, Kd1, Kp2, Ki2, Kd2, ...``. Each generation's
candidates are simulated together (optionally split over an executor's workers); the result
reports the tuned gains beside the baseline on every metric. The optimizer is anything with
the :class:`~pidga.optim.optimizer.Optimizer` interface (the paper's GA by default); a
:class:`~pidga.tuning.run.Run` adds checkpoints, resume, interrupts and the output files.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from pidga.analysis.verdict import assess, problems
from pidga.control.controller import Gains
from pidga.exceptions import ConfigError, WorkerError
from pidga.model.robot import Robot
from pidga.optim.ga import GeneticAlgorithm
from pidga.optim.optimizer import Optimizer, OptimizerResult
from pidga.sim.config import SimConfig
from pidga.sim.metrics import compute_metrics
from pidga.sim.resources import check_memory
from pidga.sim.simulate import Rollouts, advance, finish, simulate
from pidga.sim.task import Task
from pidga.tuning.config import TuneConfig
from pidga.tuning.objective import Objective
from pidga.tuning.presets import Preset, default_optimizer
from pidga.tuning.record import Evaluation, TuneResult
from pidga.tuning.run import Run
from pidga.tuning.waiting import Abandoned, in_slices

__all__ = ["Evaluation", "Objective", "TuneConfig", "TuneResult", "evaluate", "make_cost", "new_ga", "tune"]

CostFunction = Callable[[np.ndarray], np.ndarray]


#: Rows a serial generation simulates at once (times the workers with an executor); a larger
#: one is sliced (see :class:`Sliced`).
SERIAL_ROWS = 4096


def make_cost(
    robot: Robot,
    task: Task,
    config: TuneConfig,
    executor: Executor | None = None,
    chunks: int | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> CostFunction:
    """The GA's cost function: gain vectors ``(m, 3n)`` to costs ``(m,)``, one batched simulation.

    With an ``executor``, the batch is split into ``chunks`` parts (default: one per worker)
    simulated in parallel by :mod:`pidga.tuning.distributed`.
    """
    sim = _quiet(config.sim, config.objective)
    if config.robust is not None and config.robust.active:
        from pidga.tuning.robust import RobustCost
        from pidga.tuning.scenarios import draw

        scenarios = draw(robot, task, config.robust.space)
        robust = RobustCost(robot, scenarios, config.robust, config.controller, sim, config.objective, executor,
                            should_stop)  # fmt: skip
        selection = racing_selection(config, robot.n) if len(scenarios) > 1 else None
        if selection is not None:
            from pidga.tuning.racing import RacedCost

            keep, carry = selection
            raced = RacedCost(robust, keep, carry=carry, early=config.robust.early_stop)
            return _screened(raced, robot, task, config, robust.models, should_stop)
        return _screened(robust, robot, task, config, robust.models, should_stop)
    if executor is not None:
        from pidga.tuning.distributed import DistributedCost

        spread = DistributedCost(
            robot, task, config.controller, sim, config.objective, executor, chunks, should_stop=should_stop
        )
        sliced = Sliced(spread, SERIAL_ROWS * spread.workers, should_stop)
        return _screened(sliced, robot, task, config, None, should_stop)

    rollouts = Rollouts(robot, task, config.controller, sim)

    def batch(x: np.ndarray) -> np.ndarray:
        return config.objective(finish(advance(rollouts.prepare(Gains.from_vector(x, robot.n)))))

    return _screened(Sliced(batch, SERIAL_ROWS, should_stop), robot, task, config, None, should_stop)


def racing_selection(config: TuneConfig, n: int) -> tuple[int, bool] | None:
    """How a robust run's optimizer selects, for racing (:mod:`pidga.tuning.racing`): ``(keep,
    carry)``, the individuals whose exact costs it needs and whether they survive into the next
    generation; ``None`` when it does not race (racing off, a GA without elitism, a method that
    reads every rank: CMA-ES races with ``active=False``, what :func:`tune` makes of ``None``)."""
    if config.robust is None or not config.robust.racing:
        return None
    if config.uses_ga:
        return (config.ga.elitism, True) if config.ga.elitism > 0 else None
    from pidga.optim.cmaes import CMAESConfig, default_population

    opt = config.optimizer
    if isinstance(opt, CMAESConfig) and opt.active is False:
        return (opt.population or default_population(3 * n)) // 2, False
    return None


class Sliced:
    """``cost`` on slices of at most ``rows`` rows of a huge generation (each row's rollout is
    its own: the same costs), so that a Ctrl-C or SIGTERM is honoured within one slice, not
    after the whole generation (whose compiled loops do not look at signals)."""

    def __init__(self, cost: CostFunction, rows: int, should_stop: Callable[[], bool] | None) -> None:
        self.cost, self.rows, self.should_stop = cost, rows, should_stop

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if len(x) <= self.rows:
            return self.cost(x)
        return np.concatenate([self.cost(x[rows]) for rows in in_slices(len(x), self.rows, self.should_stop)])


def _screened(
    cost: CostFunction,
    robot: Robot,
    task: Task,
    config: TuneConfig,
    models: list[Robot] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> CostFunction:
    """``cost`` behind the stability screen of ``config.stability`` (``None`` or ``"off"``:
    none; :func:`tune` resolves ``None`` from the preset first), on ``models`` (default: the
    nominal robot; a robust run's every scenario model, at the nominal task's poses)."""
    if config.stability in (None, "off"):
        return cost
    from pidga.analysis.screen import Screen
    from pidga.tuning.screening import Screened

    margins = config.stability == "margins"
    on = _margin_models(config, models)
    screen = Screen(models or [robot], task, config.controller, config.sim, margins=margins, margin_models=on)
    requirements = config.requirements if margins else None
    return Screened(cost, screen, config.objective.divergence_penalty, requirements, should_stop)


def _margin_models(config: TuneConfig, models: list[Robot] | None) -> int | None:
    """On how many of a robust run's scenario models (the first) the margins are required
    (:attr:`pidga.tuning.robust.RobustConfig.margins_on`); ``None``: every model given."""
    return config.robust.margin_models if config.robust is not None and models else None


def _models(cost: CostFunction) -> list[Robot] | None:
    """A robust run's scenario models, as its cost loaded them (``None``: the nominal one)."""
    from pidga.tuning.screening import Screened

    inner = cost.cost if isinstance(cost, Screened) else cost
    models = getattr(inner, "models", None)
    return models if models is not None and len(models) > 1 else None


def _raced(cost: CostFunction) -> Any:
    """The :class:`~pidga.tuning.racing.RacedCost` behind ``cost``, if it races."""
    from pidga.tuning.racing import RacedCost
    from pidga.tuning.screening import Screened

    inner = cost.cost if isinstance(cost, Screened) else cost
    return inner if isinstance(inner, RacedCost) else None


def _screening(cost: CostFunction, config: TuneConfig) -> dict[str, object] | None:
    """What the stability screen and the scenario racing did in this call (see
    :attr:`TuneResult.screening`)."""
    from pidga.tuning.screening import Screened

    raced = _raced(cost)
    out: dict[str, object] = {}
    if isinstance(cost, Screened):
        out = {"mode": config.stability, "evaluated": cost.evaluated, "not_simulated": cost.screened,
               "unstable": cost.unstable}  # fmt: skip
    if raced is not None:
        out["scenario_rollouts"] = raced.rollouts
        out["scenario_rollouts_full"] = raced.full_rollouts
        out["active_scenarios"] = len(raced.active)
    return out or None


def _quiet(sim: SimConfig, objective: Objective) -> SimConfig:
    return replace(sim, record=False, integrals=objective.integrals)


def evaluate(
    robot: Robot, task: Task, gains: Gains, config: TuneConfig, labels: list[str] | None = None
) -> list[Evaluation]:
    """Simulate gain sets with recording and report cost and every metric of each."""
    result = simulate(robot, gains, task, config.controller, config.sim)
    costs = config.objective(result)
    metrics = compute_metrics(result)
    labels = labels or [f"#{i}" for i in range(gains.batch)]
    return [Evaluation(labels[i], gains.row(i), float(costs[i]), metrics.row(i)) for i in range(gains.batch)]


def tune(
    preset: Preset,
    config: TuneConfig | None = None,
    *,
    task: Task | None = None,
    baselines: dict[str, Gains] | None = None,
    callback: Callable[[Optimizer], object] | None = None,
    executor: Executor | None = None,
    chunks: int | None = None,
    optimizer: Optimizer | None = None,
    out: str | Path | None = None,
    resume: bool = False,
    run: Run | None = None,
) -> TuneResult:
    """Tune the PID gains of ``preset.robot`` on a task.

    Args:
        preset: Robot, default task, baseline and bounds (:func:`pidga.paper_preset`,
            :func:`pidga.robot_preset`).
        config: Settings; default: the preset's bounds and the paper's GA.
        task: Task to tune on; default the preset's.
        baselines: Gains to report beside the tuned ones; default the preset's baseline.
        callback: Called with the optimizer after each generation; returning ``True`` stops.
        executor: Optional :class:`concurrent.futures.Executor` to spread each generation.
        chunks: Chunks per generation with an executor (default: its worker count).
        optimizer: The search method (default: the GA of ``config``, seeded from ``config.seed``).
        out: Folder for checkpoints, ``results.json`` and figures (a :class:`~pidga.tuning.run.Run`);
            SIGINT/SIGTERM then stop the run cleanly after the current generation.
        resume: Continue the run whose checkpoint is in ``out``, to exactly the result of an
            uninterrupted run.
        run: A :class:`~pidga.tuning.run.Run` to use instead of one made from ``out``.
    """
    start = time.monotonic()
    robot = preset.robot
    task = task or preset.task
    config = config or TuneConfig()
    if config.lower is None:  # the preset's bounds (validated as if given)
        config = replace(config, lower=preset.lower, upper=preset.upper)
    if config.stability is None:
        config = replace(config, stability=preset.stability)
    config = resolve_optimizer(preset, config)
    if config.lower.shape != (robot.n, 3):
        raise ConfigError(
            "bounds", f"need one (Kp, Ki, Kd) row for each of {robot.n} joints, got {config.lower.shape[0]}"
        )
    task.check(robot)
    population = getattr(config.optimizer or config.ga, "population", None) or 0  # (resolved above)
    check_memory(64.0 * population * 3 * robot.n * 4, f"a population of {population:,}", "population")
    run = run or Run(out)
    opt = optimizer or new_optimizer(config)
    cost = make_cost(robot, task, config, executor, chunks, should_stop=lambda: run.interrupts.requested)
    run.begin(opt, robot, config, task, resume, racing=_raced(cost))
    with run:
        for hook in run.on_start:  # every check has passed and the folder is ours: the search begins
            hook()
        try:
            raced = _raced(cost)
            while not opt.stop():
                x = opt.ask()
                if raced is not None and not raced.carry:
                    raced.keep = getattr(opt, "selected", raced.keep)  # CMA-ES's μ (it doubles at an IPOP restart)
                opt.tell(x, cost(x))
                if run.after_generation(opt) or (callback is not None and callback(opt) is True):
                    break
        except Abandoned:
            # Stopped while a generation was out: the last finished one stands (and is the
            # checkpoint), exactly as if the signal had come between two generations.
            if opt.generation == 0:
                raise KeyboardInterrupt from None
        except WorkerError as exc:
            raise WorkerError(f"{exc}; {run.fault(opt)}") from None
        # Still inside the run: a signal while the results are evaluated and written is held
        # until every file is whole (then the caller sees run.interrupts.requested).
        return _conclude(preset, config, task, baselines, run, opt, cost, start)


def _conclude(preset: Preset, config: TuneConfig, task: Task, baselines: dict[str, Gains] | None, run: Run,
              opt: Optimizer, cost: Any, start: float) -> TuneResult:  # fmt: skip
    """The search's outcome: the best and the baselines evaluated, judged and written."""
    robot = preset.robot
    interrupted = run.interrupts.requested
    history = opt.result
    finishing = time.monotonic()
    best_gains = Gains.from_vector(history.x, robot.n)
    baselines = {preset.baseline_label: preset.baseline} if baselines is None else baselines
    labels = ["tuned", *baselines]
    evaluated = evaluate(robot, task, Gains.stack([best_gains, *baselines.values()]), config, labels)
    notes = _diagnose(preset, task, config, history, evaluated) if opt.generation else []
    models = _models(cost)
    stability = assess(robot, [(e.label, e.gains) for e in evaluated], task, config.controller, config.sim,
                       config.requirements, models, _margin_models(config, models))  # fmt: skip
    for label, entry in stability.items():
        notes += problems(label, entry)
    robust = None
    if config.robust is not None and config.robust.active:
        from pidga.tuning.robust import run_report

        labelled = list(zip(labels, [e.gains for e in evaluated], strict=True))
        robust = run_report(
            robot, task, config.robust, config.controller, config.sim, config.objective, labelled, notes
        )
    result = TuneResult(
        best=evaluated[0],
        baselines=tuple(evaluated[1:]),
        ga=history,
        robot=robot.source,
        joint_names=robot.joint_names,
        # The run's whole wall time: the search's (across resumes) and this call's evaluation.
        elapsed=history.elapsed + (time.monotonic() - finishing) if opt.generation else time.monotonic() - start,
        interrupted=interrupted,
        optimizer=opt.name,
        warnings=tuple(notes),
        robust=robust,
        stability=stability,
        screening=_screening(cost, config),
    )
    written = run.finish(result, opt, robot, config, task)
    return replace(result, written=tuple(written)) if written else result


def resolve_optimizer(preset: Preset, config: TuneConfig) -> TuneConfig:
    """``config`` with ``optimizer="auto"`` made the preset's choice (:func:`default_optimizer`,
    with the plateau rule :data:`~pidga.optim.stopping.PLATEAU` for a nominal tune of any robot
    but the paper's, unless set),
    a CMA-ES with ``diagonal=None`` made separable for a nominal tune and full for a robust one,
    and a robust CMA-ES with ``active=None`` made the update that reads only the μ best ranks,
    so that it races (the others are told bounds, :mod:`pidga.tuning.racing`)."""
    from pidga.optim.cmaes import CMAESConfig
    from pidga.optim.stopping import PLATEAU

    if isinstance(config.optimizer, str):  # "auto": the preset's choice
        config = replace(config, optimizer=default_optimizer(preset, config))
        nominal = config.robust is None or not config.robust.active
        if config.optimizer is None and preset.name != "paper" and nominal and config.ga.plateau_generations is None:
            config = replace(config, ga=replace(config.ga, plateau_generations=PLATEAU[0]))
    opt = config.optimizer
    if isinstance(opt, CMAESConfig) and opt.diagonal is None:  # diagonal for a nominal tune (measured)
        opt = replace(opt, diagonal=config.robust is None or not config.robust.active)
    robust = config.robust is not None and config.robust.active and config.robust.racing
    if isinstance(opt, CMAESConfig) and opt.active is None and robust:
        opt = replace(opt, active=False)
    return replace(config, optimizer=opt) if opt is not config.optimizer else config


def _diagnose(
    preset: Preset, task: Task, config: TuneConfig, history: OptimizerResult, evaluated: list[Evaluation]
) -> list[str]:
    """The run's warnings: a first generation that all diverged, gains on their bounds, and
    what each evaluated gain set does wrong."""
    from pidga.tuning import diagnostics

    robot, lower, upper, why = preset.robot, preset.lower, preset.upper, preset.why
    steps = task.reference.sample(np.array([task.duration]))[0][0] - task.q0
    from pidga.tuning.constraints import FEASIBILITY_OFFSET

    best_first = float(history.best[0])
    # A first generation that was all infeasible (short of the margins or constraints) was
    # ranked, not diverged: the diverged warning is for rollouts that blew up.
    notes = (
        diagnostics.first_generation(
            best_first, config.objective.divergence_penalty, robot, task.q0, config.upper, config.sim.dt
        )
        if best_first < FEASIBILITY_OFFSET
        else []
    )
    why = why if (np.array_equal(config.lower, lower) and np.array_equal(config.upper, upper)) else ()
    notes += diagnostics.bound_warnings(robot.joint_names, history.x, config.lower, config.upper, why, robot.friction)
    for ev in evaluated:
        notes += diagnostics.run_warnings(ev.label, ev.metrics, steps)
    return notes


def new_ga(config: TuneConfig) -> Optimizer:
    """A fresh optimizer over the configured gain box (the GA unless ``config.optimizer`` names
    another method), seeded from ``config.seed``."""
    rng = np.random.default_rng(config.seed)
    if config.uses_ga:
        return GeneticAlgorithm(
            config.lower.ravel(), config.upper.ravel(), config.ga, rng=rng, initial=config.seed_population
        )
    from pidga.optim.methods import make_optimizer

    return make_optimizer(config.optimizer, config.lower.ravel(), config.upper.ravel(), rng)


new_optimizer = new_ga
