"""Tuning: an optimizer searching PID gains of any robot, one batched simulation per generation.

The chromosome is the paper's: ``Kp1, Ki1, Kd1, Kp2, Ki2, Kd2, ...``. Each generation's
candidates are simulated together (optionally split over an executor's workers); the result
reports the tuned gains beside the baseline on every metric. The optimizer is anything with
the :class:`~pidga.optimizer.Optimizer` interface (the paper's GA by default); a
:class:`~pidga.run.Run` adds checkpoints, resume, interrupts and the output files.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .checks import real, whole
from .controller import Gains, PIDConfig
from .distributed import Abandoned
from .exceptions import ConfigError, WorkerError
from .ga import GAConfig, GeneticAlgorithm
from .metrics import compute_metrics
from .optimizer import Optimizer, OptimizerResult
from .presets import Preset
from .resources import check_memory
from .robot import Robot
from .run import Run
from .simulate import Rollouts, SimConfig, SimResult, advance, finish, simulate
from .task import Task

METRICS = ("ise", "iae", "itae", "itse")
#: Default weight of the velocity-limit penalty (see :class:`Objective`).
VELOCITY_WEIGHT = 100.0


@dataclass(frozen=True)
class Objective:
    """The cost a tuner minimises, from a simulation of B individuals.

    ``cost = sum_j metric_j + effort_weight * sum_j int tau_j^2 dt
    + overshoot_weight * sum_j overshoot_j[%]
    + velocity_weight * sum_j max(0, peak|v_j| / vlimit_j - 1)``.

    The last term keeps the joints within their URDF velocity limits (joints without one are
    free): a penalty, not yet a constraint, but heavy enough (100 per 100 % over the limit, by
    default) that any gains within the limits beat gains outside them on every robot whose
    tracking cost is below that.
    A diverged individual costs ``divergence_penalty * (2 - t_div / T)``: finite, worse than
    any sane controller, and lower the longer it survived, so selection still prefers the
    better of two failures.

    Attributes:
        metric: ``"ise"`` (the paper's eq. 5), ``"iae"``, ``"itae"`` or ``"itse"``.
        effort_weight: Weight of the control effort [1/(N^2*m^2*s) in cost units].
        overshoot_weight: Weight per percent of overshoot.
        velocity_weight: Weight of the relative excess over the URDF velocity limits (0: off).
        divergence_penalty: Scale of the cost of a diverged individual.
    """

    metric: str = "ise"
    effort_weight: float = 0.0
    overshoot_weight: float = 0.0
    velocity_weight: float = VELOCITY_WEIGHT
    divergence_penalty: float = 1e6

    def __post_init__(self) -> None:
        if self.metric not in METRICS:
            raise ConfigError("objective", f"must be one of {', '.join(METRICS)}, got '{self.metric}'")
        real(self, "effort_weight", low=0.0)
        real(self, "overshoot_weight", low=0.0)
        real(self, "velocity_weight", low=0.0)
        real(self, "divergence_penalty", low=0.0, open_low=True)

    @property
    def integrals(self) -> tuple[str, ...]:
        """The running integrals the simulator must accumulate for this objective."""
        return (self.metric, "effort") if self.effort_weight > 0 else (self.metric,)

    def __call__(self, result: SimResult) -> np.ndarray:
        """Costs ``(B,)``."""
        cost = result.integrals[self.metric].sum(axis=1)
        if self.effort_weight > 0:
            cost = cost + self.effort_weight * result.integrals["effort"].sum(axis=1)
        if self.overshoot_weight > 0:
            size = np.maximum(np.abs(result.step), 1e-9)
            pct = np.where(np.abs(result.step) > 1e-9, 100.0 * result.peak_excursion / size, 0.0)
            cost = cost + self.overshoot_weight * pct.sum(axis=1)
        if self.velocity_weight > 0 and result.peak_velocity is not None and result.velocity_limit is not None:
            limit = np.asarray(result.velocity_limit, dtype=float)
            with np.errstate(divide="ignore", invalid="ignore"):
                excess = np.where(np.isfinite(limit), np.maximum(result.peak_velocity / limit - 1.0, 0.0), 0.0)
            cost = cost + self.velocity_weight * excess.sum(axis=1)
        survived = result.diverged_time / result.duration
        penalty = self.divergence_penalty * (2.0 - survived)
        cost = np.where(result.diverged | ~np.isfinite(cost), penalty, cost)
        return np.asarray(cost, dtype=float)


@dataclass(frozen=True)
class TuneConfig:
    """Everything a tuning run needs besides the robot and task.

    Attributes:
        ga: GA settings (paper defaults).
        optimizer: Another search method's settings (:class:`pidga.optimizers.CMAESConfig`,
            ``DEConfig``, ``RandomConfig``); ``None`` uses the GA of ``ga``.
        objective: What to minimise.
        sim: Simulation settings; recording is turned off while tuning.
        controller: PID options, shared by tuned and baseline gains.
        lower: Lower gain bounds ``(n, 3)`` for (Kp, Ki, Kd) per joint.
        upper: Upper gain bounds ``(n, 3)``. Under the ``"mjcf-position"`` law the Ki bounds
            are set to 0 (a position actuator has no integral term).
        seed: Seed of the random generator (``None``: fresh entropy).
        seed_population: Gain vectors ``(k, 3n)`` put into the GA's first generation (a warm
            start from known gains, reported as such); ``None``: a random first generation.
        robust: Tune over scenarios with constraints (:class:`pidga.robust.RobustConfig`);
            ``None``: the one task on the nominal model.
    """

    lower: np.ndarray
    upper: np.ndarray
    ga: GAConfig = field(default_factory=GAConfig)
    optimizer: Any = None
    objective: Objective = field(default_factory=Objective)
    sim: SimConfig = field(default_factory=SimConfig)
    controller: PIDConfig = field(default_factory=PIDConfig)
    seed: int | None = 0
    seed_population: np.ndarray | None = None
    robust: Any = None

    def __post_init__(self) -> None:
        whole(self, "seed", low=0, allow_none=True)
        if self.seed_population is not None and self.optimizer is not None:
            raise ConfigError("seed_population", "only the GA takes a seed population (optimizer is not None)")
        try:
            lower = np.asarray(self.lower, dtype=float)
            upper = np.asarray(self.upper, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError("bounds", "must be arrays of numbers") from None
        if lower.ndim != 2 or lower.shape[1] != 3 or lower.shape != upper.shape:
            raise ConfigError("bounds", f"need (joints, 3) arrays for Kp, Ki, Kd; got {lower.shape} and {upper.shape}")
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
            raise ConfigError("bounds", "must be finite numbers")
        bad = np.argwhere(lower > upper)
        if bad.size:
            j, t = bad[0]
            raise ConfigError(
                "bounds", f"joint {j} {('kp', 'ki', 'kd')[t]}: low {lower[j, t]:g} > high {upper[j, t]:g}"
            )
        if self.controller.law == "mjcf-position":
            # A MuJoCo position actuator has no integral term: Ki is not searched, and is 0.
            lower, upper = lower.copy(), upper.copy()
            lower[:, 1] = upper[:, 1] = 0.0
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)


@dataclass(frozen=True)
class Evaluation:
    """One gain set judged on the task: its cost and all its metrics (JSON-ready)."""

    label: str
    gains: Gains
    cost: float
    metrics: dict[str, object]


@dataclass(frozen=True)
class TuneResult:
    """Outcome of :func:`tune`.

    Attributes:
        best: The tuned gains, evaluated on the task with all metrics.
        baselines: The baseline gains evaluated the same way.
        ga: The optimizer's own result (history, generations, convergence).
        robot: Robot source.
        joint_names: Joints, in gain order.
        elapsed: Wall time of the whole run [s].
        interrupted: Stopped by SIGINT/SIGTERM: ``best`` is the best so far.
        optimizer: Name of the optimizer (``"ga"``).
        written: Files the run wrote (results, figures).
        warnings: What the user must know before trusting the gains, one line each
            (:mod:`pidga.diagnostics`).
        robust: With scenarios: the per-scenario table of every gain set, and the held-out check
            (:mod:`pidga.robust`), JSON-ready; else ``None``.
    """

    best: Evaluation
    baselines: tuple[Evaluation, ...]
    ga: OptimizerResult
    robot: str
    joint_names: tuple[str, ...]
    elapsed: float
    interrupted: bool = False
    optimizer: str = "ga"
    written: tuple[Path, ...] = ()
    warnings: tuple[str, ...] = ()
    robust: dict[str, Any] | None = None

    @property
    def gains(self) -> Gains:
        return self.best.gains


CostFunction = Callable[[np.ndarray], np.ndarray]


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
    simulated in parallel by :mod:`pidga.distributed`.
    """
    sim = _quiet(config.sim, config.objective)
    if config.robust is not None and config.robust.active:
        from .robust import RobustCost
        from .scenarios import draw

        scenarios = draw(robot, task, config.robust.space)
        return RobustCost(robot, scenarios, config.robust, config.controller, sim, config.objective, executor)
    if executor is not None:
        from .distributed import DistributedCost

        return DistributedCost(
            robot, task, config.controller, sim, config.objective, executor, chunks, should_stop=should_stop
        )

    rollouts = Rollouts(robot, task, config.controller, sim)

    def cost(x: np.ndarray) -> np.ndarray:
        return config.objective(finish(advance(rollouts.prepare(Gains.from_vector(x, robot.n)))))

    return cost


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
        out: Folder for checkpoints, ``results.json`` and figures (a :class:`~pidga.run.Run`);
            SIGINT/SIGTERM then stop the run cleanly after the current generation.
        resume: Continue the run whose checkpoint is in ``out``, to exactly the result of an
            uninterrupted run.
        run: A :class:`~pidga.run.Run` to use instead of one made from ``out``.
    """
    start = time.monotonic()
    robot = preset.robot
    task = task or preset.task
    config = config or TuneConfig(lower=preset.lower, upper=preset.upper)
    if config.lower.shape != (robot.n, 3):
        raise ConfigError(
            "bounds", f"need one (Kp, Ki, Kd) row for each of {robot.n} joints, got {config.lower.shape[0]}"
        )
    task.check(robot)
    population = getattr(config.optimizer or config.ga, "population", None) or 0
    check_memory(64.0 * population * 3 * robot.n * 4, f"a population of {population:,}", "population")
    run = run or Run(out)
    opt = optimizer or new_optimizer(config)
    run.begin(opt, robot, config, task, resume)
    cost = make_cost(robot, task, config, executor, chunks, should_stop=lambda: run.interrupts.requested)
    with run:
        try:
            while not opt.stop():
                x = opt.ask()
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
    interrupted = run.interrupts.requested
    history = opt.result
    finishing = time.monotonic()
    best_gains = Gains.from_vector(history.x, robot.n)
    baselines = {preset.baseline_label: preset.baseline} if baselines is None else baselines
    labels = ["tuned", *baselines]
    evaluated = evaluate(robot, task, Gains.stack([best_gains, *baselines.values()]), config, labels)
    notes = _diagnose(robot, task, config, history, evaluated) if opt.generation else []
    robust = None
    if config.robust is not None and config.robust.active:
        from .robust import run_report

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
    )
    written = run.finish(result, opt, robot, config, task)
    return replace(result, written=tuple(written)) if written else result


def _diagnose(
    robot: Robot, task: Task, config: TuneConfig, history: OptimizerResult, evaluated: list[Evaluation]
) -> list[str]:
    """The run's warnings: a first generation that all diverged, gains on their bounds, and
    what each evaluated gain set does wrong."""
    from . import diagnostics

    steps = task.reference.sample(np.array([task.duration]))[0][0] - task.q0
    notes = diagnostics.first_generation(
        float(history.best[0]), config.objective.divergence_penalty, robot, task.q0, config.upper, config.sim.dt
    )
    notes += diagnostics.bound_warnings(robot.joint_names, history.x, config.lower, config.upper)
    for ev in evaluated:
        notes += diagnostics.run_warnings(ev.label, ev.metrics, steps)
    return notes


def new_ga(config: TuneConfig) -> Optimizer:
    """A fresh optimizer over the configured gain box (the GA unless ``config.optimizer`` names
    another method), seeded from ``config.seed``."""
    rng = np.random.default_rng(config.seed)
    if config.optimizer is None:
        return GeneticAlgorithm(
            config.lower.ravel(), config.upper.ravel(), config.ga, rng=rng, initial=config.seed_population
        )
    from .optimizers import make_optimizer

    return make_optimizer(config.optimizer, config.lower.ravel(), config.upper.ravel(), rng)


new_optimizer = new_ga
