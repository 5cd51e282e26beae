"""Tuning over scenarios: every individual on every scenario, costs aggregated, constraints first.

Each generation simulates the population once per scenario (each call batched over the whole
population; on an executor the scenarios run in parallel, one per worker), aggregates the
per-scenario costs (``mean``, ``worst``, or ``cvar``: the mean of the worst ``alpha`` share),
sums the constraint violations over scenarios, and hands the optimizer Deb's feasibility-first
order (:func:`pidga.tuning.constraints.feasibility_key`). After the run :func:`scenario_table` says,
per gain set, scenario and constraint, what was met and by what margin, and :func:`holdout`
judges the gains on a fresh draw of scenarios (another seed): the honest figure of how well
they generalise.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass, field, replace
from functools import partial
from typing import Any

import numpy as np

from pidga.control.controller import Gains, PIDConfig
from pidga.exceptions import ConfigError, WorkerError
from pidga.model.robot import Robot, RobotSpec
from pidga.sim.config import SimConfig
from pidga.sim.dynamics import rollout_seconds
from pidga.sim.early_stop import Race
from pidga.sim.metrics import compute_metrics
from pidga.sim.simulate import Rollouts, advance, finish, simulate
from pidga.sim.task import Task
from pidga.tuning.constraints import Constraints, feasibility_key, margins, violation
from pidga.tuning.jobs import Rows, merge_jobs, split_jobs
from pidga.tuning.scenarios import RANGES, Scenario, ScenarioSpace, draw, variant_robot
from pidga.tuning.waiting import Pace

AGGREGATES = ("mean", "worst", "cvar")
#: Seed offset of the held-out draw.
HOLDOUT_SEED = 1_000_003


@dataclass(frozen=True)
class RobustConfig:
    """Scenarios, how their costs combine, and the constraints every one must meet.

    Attributes:
        space: What to draw scenarios from.
        aggregate: ``"mean"``, ``"worst"`` or ``"cvar"`` (with ``alpha``).
        alpha: Share of the worst scenarios ``cvar`` averages, in (0, 1].
        constraints: Hard bounds, checked on every scenario.
        holdout: Model variants of the held-out check (0: none); it draws the same tasks kinds.
        racing: Race the scenarios on an active set (:mod:`pidga.tuning.racing`; the GA, and
            CMA-ES with its μ-only update): the kept individuals and their costs as with every
            scenario simulated, for fewer rollouts; ``False``: every individual on every scenario.
        early_stop: Under racing, stop a row's rollout once its cost or violation so far rules it
            out (:mod:`pidga.sim.early_stop`): the same kept individuals and costs. Off by
            default: on the robust UR5 benchmark (cvar over 45 scenarios) it stopped 34 of
            28797 rollouts (GA) and none (CMA-ES), and its looks made the runs 12 % and 5 %
            slower (docs/robust.md).
        margins_on: Where a stability screen with margins (``stability="margins"``) requires
            them: ``"nominal"`` (the default) on the nominal model, every scenario model being
            required stable; ``"every"`` on every scenario model too. The margins are the
            allowance for what the model does not know: asked of a model the scenarios already
            make heavier, they are asked twice. On a Panda with payloads 0-2 kg, 45 deg on the
            2 kg model held the shoulder's gains down, and the robust gains did worse than
            plain-URDF gains on every payload, the real 1.3 kg included (docs/robust.md).
    """

    space: ScenarioSpace = field(default_factory=ScenarioSpace)
    aggregate: str = "mean"
    alpha: float = 0.2
    constraints: Constraints = field(default_factory=Constraints)
    holdout: int = 0
    racing: bool = True
    margins_on: str = "nominal"
    early_stop: bool = False

    def __post_init__(self) -> None:
        if self.aggregate not in AGGREGATES:
            raise ConfigError("aggregate", f"must be one of {', '.join(AGGREGATES)}, got '{self.aggregate}'")
        if not (0 < float(self.alpha) <= 1):
            raise ConfigError("aggregate", f"cvar's alpha must be in (0, 1], got {self.alpha}")
        if int(self.holdout) < 0:
            raise ConfigError("holdout", f"must be >= 0, got {self.holdout}")
        if self.margins_on not in MARGINS_ON:
            raise ConfigError("margins_on", f"must be one of {', '.join(MARGINS_ON)}, got {self.margins_on!r}")

    @property
    def margin_models(self) -> int | None:
        """How many scenario models (the first: the nominal one) the margins are judged on
        (``None``: every one)."""
        return 1 if self.margins_on == "nominal" else None

    @property
    def active(self) -> bool:
        return self.space.active or self.constraints.active


#: Where a robust run's stability screen requires the margins (:attr:`RobustConfig.margins_on`).
MARGINS_ON = ("nominal", "every")


def combine(costs: np.ndarray, how: str, alpha: float = 0.2) -> np.ndarray:
    """Per-individual aggregate ``(B,)`` of per-scenario costs ``(B, S)``."""
    if how == "mean":
        return costs.mean(axis=1)
    if how == "worst":
        return costs.max(axis=1)
    k = max(1, math.ceil(alpha * costs.shape[1]))
    return np.sort(costs, axis=1)[:, -k:].mean(axis=1)


def scenario_rows(
    robot: Robot,
    task: Task,
    controller: PIDConfig,
    sim: SimConfig,
    objective: Any,
    constraints: Constraints,
    x: np.ndarray,
    rollouts: Rollouts | None = None,
    limit: np.ndarray | None = None,
) -> Rows:
    """``(costs (B,), violations (B,), exact (B,))`` of gain vectors ``x`` on one scenario's robot
    and task (on a kept rollout of ``rollouts`` when given: the same numbers, without building it
    again). With ``limit (B, 2)`` (a cost and a violation per row) a row whose cost or violation
    so far passes its limit stops early (:mod:`pidga.sim.early_stop`): its cost and violation are
    then lower bounds (the violation of the constraints that only grow, :data:`~pidga.tuning.constraints.GROWING`), and
    ``exact`` is False for it."""
    record = sim.record or constraints.needs_trajectories
    gains = Gains.from_vector(x, robot.n)
    if rollouts is not None and not record:
        race = None
        if limit is not None:
            limit = np.asarray(limit, dtype=float)
            race = Race(limit, partial(_bounds, robot, objective, constraints, limit))
        r = advance(rollouts.prepare(gains, slot=len(x)), race)
        result, exact = finish(r), ~r.stopped
    else:
        result = simulate(robot, gains, task, controller, replace(sim, record=record))
        exact = np.ones(len(x), dtype=bool)
    costs = objective(result)
    v = _violation(constraints, robot, result)
    if not exact.all():
        v[~exact] = _violation(constraints.growing, robot, result)[~exact]
    return costs, v, exact


def _violation(constraints: Constraints, robot: Robot, result: Any) -> np.ndarray:
    if not constraints.active:
        return np.zeros(len(result.diverged))
    return violation(constraints, robot, margins(constraints, robot, compute_metrics(result)))


def _bounds(
    robot: Robot, objective: Any, constraints: Constraints, limit: np.ndarray, r: Any, rows: np.ndarray
) -> np.ndarray:
    """``(B', 2)``: lower bounds of the cost and of the violation of a rollout's rows as it
    stands (the violation only where it may decide: a finite limit, and a cost within its own)."""
    result = finish(r)
    cost = objective(result)
    out = np.zeros((len(cost), 2))
    out[:, 0] = cost
    growing = constraints.growing
    open_ = (limit[rows, 1] < np.inf) & (cost <= limit[rows, 0])
    if growing.active and open_.any():
        out[:, 1] = _violation(growing, robot, result)
    return out


def _remote_rows(spec: RobotSpec, *args: Any) -> Rows:
    from pidga.tuning.distributed import worker_robot

    return scenario_rows(worker_robot(spec), *args)


class RobustCost:
    """The optimizer's cost over scenarios: aggregated costs, feasibility first."""

    def __init__(
        self,
        robot: Robot,
        scenarios: list[Scenario],
        config: RobustConfig,
        controller: PIDConfig,
        sim: SimConfig,
        objective: Any,
        executor: Executor | None = None,
        should_stop: Callable[[], bool] | None = None,
    ) -> None:
        self.should_stop = should_stop
        loaded: dict[Any, Robot] = {}
        for s in scenarios:  # one model per variant, shared by the tasks run on it
            if s.variant not in loaded:
                loaded[s.variant] = variant_robot(robot, s.variant)
        #: Every scenario model, once each (the nominal one first).
        self.models = list(loaded.values())
        self.robots = [loaded[s.variant] for s in scenarios]
        self.scenarios, self.config = scenarios, config
        self.controller, self.sim, self.objective, self.executor = controller, sim, objective, executor
        # Each scenario's rollouts kept between generations (one per batch size), as the
        # nominal path keeps its own.
        self.kept = [[Rollouts(r, s.task, controller, sim)] for r, s in zip(self.robots, scenarios, strict=True)]
        self.pace = Pace()  # a generation on remote workers that is not back in time is a fault

    def _kept(self, s: int, j: int) -> Rollouts:
        """The ``j``-th kept rollout of scenario ``s`` (one per piece of it run at once)."""
        while len(self.kept[s]) <= j:
            self.kept[s].append(Rollouts(self.robots[s], self.scenarios[s].task, self.controller, self.sim))
        return self.kept[s][j]

    def rows(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-scenario costs and violations ``(B, S)``."""
        everyone = np.arange(len(x))
        out = self.run(x, [(s, everyone) for s in range(len(self.scenarios))])
        return np.stack([c for c, _, _ in out], axis=1), np.stack([v for _, v, _ in out], axis=1)

    def run(self, x: np.ndarray, jobs: list[tuple[int, np.ndarray]], limit: np.ndarray | None = None) -> list[Rows]:
        """``(costs, violations, exact)`` of each job ``(scenario index, row indices of x)``: each
        job one batched simulation of those rows on that scenario, the jobs in parallel on the
        executor. ``limit (len(x), S, 2)``: each row's cost and violation limits per scenario,
        past which it stops early (:func:`scenario_rows`; ``None``: every row runs to the horizon)."""
        from pidga.tuning.distributed import is_thread_pool, run_on_threads

        cfg = self.config.constraints
        threads = self.executor is not None and is_thread_pool(self.executor)
        origin = list(range(len(jobs)))
        if threads:  # enough pieces that every thread has work to the end of the round
            workers = int(getattr(self.executor, "pidga_workers", 0) or getattr(self.executor, "_max_workers", 0) or 2)
            jobs, origin = split_jobs(jobs, [self.scenarios[s].task.duration for s, _ in jobs], 2 * workers)
        # A kept rollout serves one job at a time: a scenario named twice gets its second one.
        seen: dict[int, int] = {}
        kept: list[Rollouts | None] = []
        for s, _ in jobs:
            kept.append(self._kept(s, seen.get(s, 0)))
            seen[s] = seen.get(s, 0) + 1
        work = [(self.robots[s], (self.scenarios[s].task, self.controller, self.sim, self.objective, cfg, x[rows]))
                for s, rows in jobs]  # fmt: skip
        limits = [None if limit is None else limit[rows, s] for s, rows in jobs]
        if self.executor is None:
            return [scenario_rows(r, *a, k, b) for k, (r, a), b in zip(kept, work, limits, strict=True)]
        if threads:  # this process's threads: the robots themselves
            # Longest first (horizon times rows), so that no thread is left with a long one at the end.
            size = [self.scenarios[s].task.duration * len(rows) for s, rows in jobs]
            order = sorted(range(len(jobs)), key=lambda i: -size[i])
            calls: list[Callable[[], Any]] = [
                partial(scenario_rows, r, *a, k, b) for k, (r, a), b in zip(kept, work, limits, strict=True)
            ]
            return merge_jobs(list(run_on_threads(self.executor, calls, order=order)), origin)
        from concurrent.futures import BrokenExecutor, CancelledError

        dt = self.sim.dt
        estimate = sum(rollout_seconds(len(r), self.scenarios[s].task.duration / dt, self.robots[s].model.nv)
                       for s, r in jobs)  # fmt: skip
        try:
            futures = [self.executor.submit(_remote_rows, r.spec(), *a, None, b)
                       for (r, a), b in zip(work, limits, strict=True)]  # fmt: skip
            # Never forever: a stop request, a cluster that lost every worker, or a worker that
            # does not answer ends the wait.
            self.pace.wait(futures, estimate, self.should_stop, getattr(self.executor, "pidga_live_workers", None))
            return [f.result() for f in futures]
        except (BrokenExecutor, CancelledError, EOFError, ConnectionError, OSError) as exc:
            kind = type(exc).__name__
            raise WorkerError(f"a worker stopped while simulating the scenarios ({kind})") from None

    def __call__(self, x: np.ndarray) -> np.ndarray:
        costs, violations = self.rows(x)
        return feasibility_key(combine(costs, self.config.aggregate, self.config.alpha), violations.sum(axis=1))


def scenario_table(
    robot: Robot, scenarios: list[Scenario], config: RobustConfig, controller: PIDConfig, sim: SimConfig,
    objective: Any, labelled: list[tuple[str, Gains]],
) -> dict[str, Any]:  # fmt: skip
    """Per gain set and scenario: cost, ISE, and each constraint's worst margin (JSON-ready)."""
    gains = Gains.stack([g for _, g in labelled])
    rows: dict[str, list[dict[str, Any]]] = {label: [] for label, _ in labelled}
    costs = np.zeros((len(labelled), len(scenarios)))
    violations = np.zeros_like(costs)
    for s_index, scenario in enumerate(scenarios):
        model = variant_robot(robot, scenario.variant)
        result = simulate(model, gains, scenario.task, controller, replace(sim, record=True))
        metrics = compute_metrics(result)
        cost = objective(result)
        margin = margins(config.constraints, model, metrics) if config.constraints.active else {}
        v = violation(config.constraints, model, margin) if margin else np.zeros(len(labelled))
        limits = config.constraints.limits(model) if margin else {}
        costs[:, s_index], violations[:, s_index] = cost, v
        for i, (label, _) in enumerate(labelled):
            checks = {name: _check(m[i], limits[name], model.joint_names) for name, m in margin.items()}
            entry = {"scenario": scenario.name, "cost": float(cost[i]), "ise": float(result.ise[i])}
            entry.update(diverged=bool(result.diverged[i]), feasible=bool(v[i] == 0), constraints=checks)
            rows[label].append(entry)
    summary = {
        label: {
            "aggregate": float(combine(costs[i : i + 1], config.aggregate, config.alpha)[0]),
            "nominal": float(costs[i, 0]),
            "mean": float(costs[i].mean()),
            "worst": float(costs[i].max()),
            "feasible": bool(np.all(violations[i] == 0)),
            "violation": float(violations[i].sum()),
        }
        for i, (label, _) in enumerate(labelled)
    }
    return {"scenarios": [s.name for s in scenarios], "per_scenario": rows, "summary": summary}


def _check(margin: np.ndarray, limit: np.ndarray, joints: tuple[str, ...]) -> dict[str, Any]:
    """One constraint on one gain set and scenario: met, the worst joint's margin, value and limit."""
    j = int(np.argmin(margin))
    lim = float(limit[j])
    value = lim - float(margin[j]) if np.isfinite(lim) and np.isfinite(margin[j]) else None
    return {"met": bool(np.all(margin >= 0)), "margin": float(margin[j]), "joint": joints[j],
            "value": value, "limit": lim if np.isfinite(lim) else None}  # fmt: skip


def holdout(
    robot: Robot, nominal: Task, config: RobustConfig, controller: PIDConfig, sim: SimConfig, objective: Any,
    labelled: list[tuple[str, Gains]],
) -> dict[str, Any] | None:  # fmt: skip
    """The gains on a fresh draw (``config.holdout`` model variants, another seed): nominal, mean,
    worst and whether every held-out scenario met the constraints; ``None`` when not asked."""
    if not config.holdout:
        return None
    space = config.space
    ranged = any(getattr(space, k) is not None for k in RANGES)
    fresh = replace(space, samples=config.holdout if ranged else 0, seed=space.seed + HOLDOUT_SEED)
    scenarios = draw(robot, nominal, fresh)
    table = scenario_table(robot, scenarios, config, controller, sim, objective, labelled)
    return {
        "seed": fresh.seed,
        "scenarios": table["scenarios"],
        "per_scenario": table["per_scenario"],
        **table["summary"],
    }


def _worst_miss(rows: list[dict[str, Any]]) -> str:
    """The constraint the gains miss by most, in words: which, where, by how much (a joint that
    never settles or never rises has no value: it is said as "never")."""
    misses = [(check["margin"], row["scenario"], name, check) for row in rows
              for name, check in row["constraints"].items() if not check["met"]]  # fmt: skip
    if not misses:
        return "every constraint met, a scenario diverged"
    _, scenario, name, check = min(misses, key=lambda m: m[0])
    value = "never" if check["value"] is None else f"{check['value']:.4g}"
    limit = "" if check["limit"] is None else f" against {check['limit']:.4g}"
    count = f"{len(misses)} constraint-scenario pair{'s' * (len(misses) != 1)} missed"
    return f"worst: {name} of {check['joint']} on scenario {scenario}: {value}{limit}; {count}"


def run_report(
    robot: Robot, task: Task, config: RobustConfig, controller: PIDConfig, sim: SimConfig, objective: Any,
    labelled: list[tuple[str, Gains]], notes: list[str],
) -> dict[str, Any]:  # fmt: skip
    """What a robust run reports: the per-scenario table of every gain set, the constraints, the
    aggregate and the held-out check; adds a warning to ``notes`` when nothing is feasible."""
    scenarios = draw(robot, task, config.space)
    table = scenario_table(robot, scenarios, config, controller, sim, objective, labelled)
    best = table["summary"][labelled[0][0]]
    if config.constraints.active and not best["feasible"]:
        notes.append(
            "no gains met every constraint on every scenario: the least-violating gains are reported "
            f"({_worst_miss(table['per_scenario'][labelled[0][0]])}); loosen the constraints or widen the bounds"
        )
    table["constraints"] = {
        name: [float(x) if np.isfinite(x) else None for x in bound]
        for name, bound in config.constraints.limits(robot).items()
    }
    table["aggregate"] = config.aggregate + (f":{config.alpha:g}" if config.aggregate == "cvar" else "")
    table["holdout"] = holdout(robot, task, config, controller, sim, objective, labelled)
    return table
