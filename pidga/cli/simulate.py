"""``pidga simulate``: simulate one gain set and print its metrics."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from pidga.analysis.verdict import assess, problems
from pidga.cli.analyze import table as stability_table
from pidga.cli.codes import NOT_SHIPPABLE, NOTHING_STABLE
from pidga.cli.margin_options import add_margin_options, requirements_from
from pidga.cli.options import parse_gains, resolve_problem
from pidga.cli.problem_options import add_problem_options
from pidga.cli.scenario_options import add_scenario_options, robust_config_from
from pidga.cli.tables import format_table
from pidga.outputs.results import jsonable, task_dict
from pidga.sim.metrics import compute_metrics
from pidga.sim.simulate import simulate
from pidga.tuning.diagnostics import run_warnings


def run(args: argparse.Namespace) -> int:
    problem = resolve_problem(args)
    gains = parse_gains(args.gains, problem)
    robot = problem.preset.robot
    result = simulate(robot, gains, problem.task, problem.controller, problem.sim)
    metrics = compute_metrics(result)
    label = "baseline " + problem.preset.baseline_label if args.gains is None else "given gains"
    notes = run_warnings(label, metrics.row(0), result.step)
    stability = assess(robot, [(label, gains)], problem.task, problem.controller, problem.sim, requirements_from(args))
    entry = stability[label]
    notes += problems(label, entry)
    if args.json:
        row = metrics.row(0)
        out = {
            "robot": robot.source,
            "joint_names": list(robot.joint_names),
            "gains": {k: v[0] for k, v in gains.as_dict().items()},
            "ise": row["ise"],
            "ise_until_divergence": row.get("ise_until_divergence"),
            "diverged": row["diverged"],
            "diverged_time": float(result.diverged_time[0]) if result.diverged[0] else None,
            "metrics": row["joints"],
            "task": task_dict(problem.task, problem.sim),
            "warnings": notes,
            "stability": entry,
        }
    robust = robust_config_from(args, problem)
    table = scenarios_of(problem, robust, gains, label) if robust is not None else None
    if args.json:
        # Exactly one JSON document on stdout, the scenarios inside it.
        out["scenarios"] = table
        print(json.dumps(jsonable(out), indent=2))
    else:
        print(format_table(metrics, 0, f"{robot.name}: {label}; {problem.task.describe()} at dt={problem.sim.dt:g} s"))
        print(stability_table(entry))
        if table is not None:
            print(scenario_text(table, label))
    for note in notes:
        print(f"pidga: warning: {note}", file=sys.stderr)
    if result.diverged[0]:
        return NOTHING_STABLE
    # Unstable, or an oscillation that does not die out over 4x the horizon: as `pidga tune`.
    return NOT_SHIPPABLE if entry["linear"]["verdict"] == "unstable" or entry["growth"]["verdict"] != "ok" else 0


def scenarios_of(problem: Any, robust: Any, gains: Any, label: str) -> dict[str, Any]:
    """The per-scenario table of one gain set (JSON-ready)."""
    from pidga.tuning.objective import Objective
    from pidga.tuning.robust import run_report

    notes: list[str] = []
    args = (problem.controller, problem.sim, Objective(), [(label, gains)], notes)
    return run_report(problem.preset.robot, problem.task, robust, *args)


def scenario_text(table: dict[str, Any], label: str) -> str:
    """Per scenario: cost (ISE), diverged or not, and each constraint's worst margin."""
    rows = table["per_scenario"][label]
    lines = [f"per scenario ({len(rows)}), {label}:"]
    for row in rows:
        checks = "  ".join(
            f"{name} {'ok' if c['met'] else 'VIOLATED'} ({c['margin']:+.3g})" for name, c in row["constraints"].items()
        )
        state = "DIVERGED" if row["diverged"] else f"cost {row['cost']:.4g}"
        lines.append(f"  {row['scenario']:<48} {state:<16} {checks}")
    s = table["summary"][label]
    lines.append(f"  mean {s['mean']:.4g}, worst {s['worst']:.4g}, {'feasible' if s['feasible'] else 'INFEASIBLE'}")
    return "\n".join(lines)


def add_parser(sub: Any) -> None:
    p = sub.add_parser("simulate", help="simulate one gain set and print its metrics")
    add_problem_options(p)
    add_scenario_options(p, tune=False)
    add_margin_options(p)
    p.add_argument("--gains", help="Kp1,Ki1,Kd1,Kp2,Ki2,Kd2,... (default: the preset's baseline, PID1 for the paper)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.set_defaults(func=run)
