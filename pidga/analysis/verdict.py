"""The verdict on gain sets an engineer would ship: the linearized loop and a longer horizon.

:func:`assess` judges labelled gain sets on a task by both the linear analysis
(:func:`pidga.analysis.stability.analyze`: poles and margins at the task's poses) and the
long-horizon simulation (:func:`pidga.analysis.growth.check_growth`); the worse of the two
verdicts stands (``"unstable"`` over ``"marginal"`` over ``"ok"``). The result is JSON-ready,
as ``results.json``, ``simulate --json``, ``pidga analyze --json`` and the report hold it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from pidga.analysis.growth import check_growth
from pidga.analysis.stability import Requirements, analyze
from pidga.control.controller import PIDConfig
from pidga.control.gains import Gains
from pidga.model.robot import Robot
from pidga.sim.config import SimConfig
from pidga.sim.task import Task

VERDICTS = ("ok", "marginal", "unstable")


def worse(a: str, b: str) -> str:
    """The worse of two verdicts."""
    return a if VERDICTS.index(a) >= VERDICTS.index(b) else b


def assess(
    robot: Robot,
    labelled: Sequence[tuple[str, Gains]],
    task: Task,
    controller: PIDConfig | None = None,
    sim: SimConfig | None = None,
    requirements: Requirements | None = None,
    models: Sequence[Robot] | None = None,
    margin_models: int | None = None,
) -> dict[str, dict[str, Any]]:
    """Per label: ``{"verdict", "linear", "growth"}`` (JSON-ready); the linear analysis on
    ``robot`` and every model of ``models`` (a robust run's scenario models), the margins on
    the first ``margin_models`` of them when given."""
    requirements = requirements or Requirements()
    labels = [label for label, _ in labelled]
    growth = check_growth(robot, Gains.stack([g for _, g in labelled]), task, controller, sim, labels)
    out: dict[str, dict[str, Any]] = {}
    for (label, gains), grown in zip(labelled, growth, strict=True):
        linear = analyze(robot, gains, task, controller, sim, requirements, label=label, models=models,
                         margin_models=margin_models)  # fmt: skip
        out[label] = {
            "verdict": worse(linear.verdict, grown.verdict),
            "linear": linear.as_dict(),
            "growth": grown.as_dict(robot.joint_names),
        }
    return out


def radius_text(radius: float, digits: int = 4) -> str:
    """The largest closed-loop pole magnitude ``|z|max`` with at least ``digits`` decimals, and
    as many more as it takes to show which side of 1 it is on: a stable loop's 0.99996 is not
    printed as 1.0000 beside its OK."""
    for d in range(digits, 13):
        text = f"{radius:.{d}f}"
        if (float(text) < 1.0) == (radius < 1.0) and (float(text) > 1.0) == (radius > 1.0):
            return text
    return repr(float(radius))


def summary_lines(stability: dict[str, dict[str, Any]]) -> list[str]:
    """The verdicts as lines for a terminal or a warning: one per gain set, with what fails."""
    lines = []
    for label, entry in stability.items():
        verdict = entry["verdict"]
        linear, growth = entry["linear"], entry["growth"]
        pm = [j["phase_margin_deg"] for j in linear["joints"].values() if j["phase_margin_deg"] is not None]
        gm = [j["gain_margin_db"] for j in linear["joints"].values() if j["gain_margin_db"] is not None]
        text = (
            f"{label}: {verdict.upper()} (|z|max {radius_text(linear['spectral_radius'])}, least damping "
            f"{linear['least_damping']:.3f}"
            + (f", min PM {min(pm):.1f} deg" if pm else "")
            + (f", min GM {min(gm):.1f} dB" if gm else "")
            + (
                f"; over {growth['horizon']:g} s: {growth['verdict']})"
                if growth.get("checked", True)
                else f"; {growth['horizon']:g} s too long to record: growth not checked)"
            )
        )
        lines.append(text)
    return lines


def problems(label: str, entry: dict[str, Any]) -> list[str]:
    """What makes a gain set marginal or unstable, for a warning (empty when ok)."""
    if entry["verdict"] == "ok":
        return []
    out = list(entry["linear"]["failures"])
    growth = entry["growth"]
    if growth["diverged"]:
        out.append(f"diverged within {growth['horizon']:g} s")
    elif growth["verdict"] != "ok":
        worst = growth["failing"][0]
        ratio = growth["joints"][worst]["ratio"]
        what = "grows" if growth["verdict"] == "unstable" else "does not decay"
        out.append(
            f"torque oscillation {what} over {growth['horizon']:g} s ({worst}: last second {ratio:.2f}x the "
            f"second after the move)"
        )
    who = label if label.endswith("gains") else f"{label} gains"
    return [f"{who} are {entry['verdict'].upper()}: " + "; ".join(out)]
