"""The outcome of a tuning run as plain data: :class:`Evaluation`, :class:`TuneResult`, and
their JSON form (what ``results.json`` holds)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pidga.control.controller import Gains
from pidga.optim.optimizer import OptimizerResult
from pidga.outputs.results import jsonable


@dataclass(frozen=True)
class Evaluation:
    """One gain set judged on the task: its cost and all its metrics (JSON-ready)."""

    label: str
    gains: Gains
    cost: float
    metrics: dict[str, object]


@dataclass(frozen=True, repr=False)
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
            (:mod:`pidga.tuning.diagnostics`).
        robust: With scenarios: the per-scenario table of every gain set, and the held-out check
            (:mod:`pidga.tuning.robust`), JSON-ready; else ``None``.
        stability: Per gain set (by label), the verdict of the linearized loop and of the long
            horizon (:func:`pidga.analysis.verdict.assess`), JSON-ready; ``None``: not judged.
        screening: With a stability screen (:mod:`pidga.tuning.screening`), this call's
            ``{"mode", "evaluated", "not_simulated", "unstable"}``: how many individuals the
            search judged, how many of them it did not simulate, and how many of those were
            unstable; with scenario racing (:mod:`pidga.tuning.racing`) also
            ``scenario_rollouts``, ``scenario_rollouts_full`` (what simulating every individual
            on every scenario would have cost) and ``active_scenarios``; ``None``: every
            individual was simulated.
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
    stability: dict[str, Any] | None = None
    screening: dict[str, Any] | None = None

    def __repr__(self) -> str:
        """One line: robot, method, tuned cost against the first baseline's, time (the full
        record is in the fields; ``repr`` of all of them ran to 19 KB)."""
        base = f", {self.baselines[0].label} {self.baselines[0].cost:.4g}" if self.baselines else ""
        state = ", interrupted" if self.interrupted else ""
        return (f"TuneResult({self.robot}: {self.optimizer}, {self.ga.generations} generations, cost "
                f"{self.best.cost:.4g}{base}, {self.elapsed:.1f} s{state})")  # fmt: skip

    @property
    def gains(self) -> Gains:
        """The tuned gains (a batch of one: ``gains.kp[0]``...; see :attr:`by_joint`)."""
        return self.best.gains

    @property
    def by_joint(self) -> dict[str, dict[str, float]]:
        """The tuned gains by joint name: ``{joint: {"kp", "ki", "kd"}}``."""
        return self.best.gains.by_joint(self.joint_names)


def evaluation_dict(ev: Evaluation) -> dict[str, Any]:
    """An evaluated gain set as JSON-ready data."""
    g = ev.gains
    return {
        "label": ev.label,
        "gains": {"kp": g.kp[0].tolist(), "ki": g.ki[0].tolist(), "kd": g.kd[0].tolist()},
        "vector": g.to_vector()[0].tolist(),
        "fitness": ev.cost,
        "metrics": ev.metrics,
    }


def tune_result_dict(result: TuneResult) -> dict[str, Any]:
    """The whole tuning result as JSON-ready data (``best``, ``baselines``, ``history``, ...)."""
    ga = result.ga
    return jsonable(
        {
            "robot": result.robot,
            "joint_names": list(result.joint_names),
            "best": evaluation_dict(result.best),
            "baselines": [evaluation_dict(b) for b in result.baselines],
            "generations": ga.generations,
            "evaluations": ga.evaluations,
            "converged": ga.converged,
            "converged_generation": ga.converged_generation,
            "stop_reason": "interrupted" if result.interrupted else ga.stop_reason,
            # How much the last generations still gave: the plateau rule's measure.
            "recent_improvement": {"generations": ga.window, "relative": ga.improvement},
            "interrupted": result.interrupted,
            "optimizer": result.optimizer,
            "elapsed": result.elapsed,
            "warnings": list(result.warnings),
            "robust": result.robust,
            "stability": result.stability,
            "screening": result.screening,
            # The robust run's headline figures, also at the top level (the full table is in "robust").
            "scenarios": None if result.robust is None else result.robust["scenarios"],
            "scenario_costs": None
            if result.robust is None
            else [r["cost"] for r in result.robust["per_scenario"]["tuned"]],
            "holdout": None if result.robust is None else result.robust["holdout"],
            "constraints": None if result.robust is None else result.robust["constraints"],
            "history": {
                "best": ga.best,
                "mean": ga.mean,
                "worst": ga.worst,
                "best_gains": ga.best_x,
            },
        }
    )
