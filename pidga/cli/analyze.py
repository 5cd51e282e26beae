"""``pidga analyze``: is the loop stable, and with what margins, at the poses of the task.

The closed loop is linearized as it is simulated (:mod:`pidga.analysis.linear`) at poses from
the start to the target; per gain set the poles (spectral radius, least damping and its mode)
and per joint the gain, phase and delay margins, the loop broken at that joint's actuator; and
the gains simulated over four times the horizon for growth. Exit code 0 when the gains meet
the margins asked for (and do not grow), 1 when they do not, 2 for a user mistake.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from pidga.cli.margin_options import add_margin_options, requirements_from
from pidga.cli.options import resolve_problem
from pidga.cli.problem_options import add_problem_options
from pidga.cli.verify import add_gain_source_options, gains_to_check, options_from_results
from pidga.outputs.results import jsonable


def _fmt(x: float | None, digits: int = 3) -> str:
    return "inf" if x is None or (isinstance(x, float) and math.isinf(x)) else f"{x:.{digits}g}"


def table(entry: dict[str, Any]) -> str:
    """One gain set's verdict: poles, then the margins per joint and the growth."""
    from pidga.analysis.verdict import radius_text

    lin, growth = entry["linear"], entry["growth"]
    rows = [
        f"{lin['label']}: {entry['verdict'].upper()}  (|z|max {radius_text(lin['spectral_radius'], 5)}, least damping "
        f"{lin['least_damping']:.3f} at {lin['least_damped_hz']:.4g} Hz, mode of {', '.join(lin['mode_joints'])}; "
        f"{lin['poses']} poses)"
    ]
    rows.append(f"  {'joint':<22} {'PM deg':>8} {'GM dB':>8} {'delay ms':>9} {'cross Hz':>9} {'growth':>8}")
    for name, j in lin["joints"].items():
        delay = j["delay_margin_s"]
        rows.append(
            f"  {name:<22} {_fmt(j['phase_margin_deg']):>8} {_fmt(j['gain_margin_db']):>8} "
            f"{_fmt(None if delay is None else 1e3 * delay):>9} {_fmt(j['crossover_hz']):>9} "
            f"{growth['joints'][name]['ratio']:>8.3g}"
        )
    rows += [f"  fails: {f}" for f in lin["failures"]]
    if growth["verdict"] != "ok":
        rows.append(f"  over {growth['horizon']:g} s the torque oscillation is {growth['verdict'].upper()}"
                    f" ({', '.join(growth['failing'])}: last second / second after the move)")  # fmt: skip
    return "\n".join(rows)


def run(args: argparse.Namespace) -> int:
    from pidga.analysis.verdict import assess

    data = options_from_results(args, args.results) if args.results is not None else None
    requirements = requirements_from(args)
    problem = resolve_problem(args)
    label, gains = gains_to_check(args, problem, data)
    result = assess(problem.preset.robot, [(label, gains)], problem.task, problem.controller, problem.sim, requirements)
    entry = result[label]
    if args.json:
        print(json.dumps(jsonable({"gains": label, **entry}), indent=2))
    else:
        print(table(entry))
    return 0 if entry["verdict"] == "ok" else 1


def add_parser(sub: Any) -> None:
    p = sub.add_parser("analyze", help="stability and margins of gains, the loop linearized as it is simulated")
    add_gain_source_options(p.add_argument_group("gains"))
    add_margin_options(p)
    add_problem_options(p, threads=False)
    p.set_defaults(func=run)
