"""The ``pidga`` command line: a thin layer over the library.

Every user mistake becomes one line on stderr, ``pidga: error: ...``, and exit code 2;
``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import ast
import json
import math
import operator
import sys
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from . import __version__
from .controller import Gains, PIDConfig
from .exceptions import ConfigError, PidgaError
from .metrics import Metrics, compute_metrics
from .presets import Preset, paper_preset, robot_preset
from .robot import load_robot
from .simulate import INTEGRATORS, SimConfig, simulate
from .task import Task

_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv}


def parse_number(text: str, field: str) -> float:
    """A number, allowing ``pi`` and simple arithmetic (``pi/2``, ``-3*pi/4``)."""

    def ev(node: ast.AST) -> float:
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id == "pi":
            return math.pi
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            value = ev(node.operand)
            return -value if isinstance(node.op, ast.USub) else value
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.left), ev(node.right))
        raise ValueError(text)

    try:
        value = ev(ast.parse(text.strip(), mode="eval").body)
    except (SyntaxError, ValueError, ZeroDivisionError):
        raise ConfigError(field, f"'{text}' is not a number (numbers, pi and + - * / are allowed)") from None
    if not math.isfinite(value):
        raise ConfigError(field, f"'{text}' is not a finite number")
    return value


def parse_list(text: str, field: str) -> list[float]:
    """Comma- or space-separated numbers."""
    tokens = [t for t in text.replace(",", " ").split() if t]
    if not tokens:
        raise ConfigError(field, "needs at least one number")
    return [parse_number(t, field) for t in tokens]


@dataclass(frozen=True)
class Problem:
    """What the robot/task options of a command resolve to."""

    preset: Preset
    task: Task
    sim: SimConfig
    controller: PIDConfig


def add_problem_options(p: argparse.ArgumentParser) -> None:
    """Options shared by every command that simulates: robot, joints, task, numerics."""
    g = p.add_argument_group("robot and task (default: the paper's arm and task)")
    g.add_argument(
        "--robot",
        default="paper",
        help="URDF file, URDF XML text, an example-robot-data name (ur5, panda, z1, ...), or 'paper' (default)",
    )
    g.add_argument("--joints", help="comma-separated joints to control; the others are locked")
    g.add_argument("--q0", help="initial joint positions [rad or m], e.g. 'pi,pi/2'")
    g.add_argument("--target", help="held target positions [rad or m], e.g. 'pi/2,pi'")
    g.add_argument("--duration", type=str, help="horizon [s] (paper: 5)")
    g.add_argument("--dt", type=str, help="physics time step [s] (default 0.001)")
    g.add_argument("--integrator", choices=INTEGRATORS, default="euler", help="time stepping (default euler)")
    c = p.add_argument_group("controller")
    c.add_argument("--no-saturation", action="store_true", help="do not clip torques at the URDF effort limits")
    c.add_argument("--gravity-ff", action="store_true", help="add gravity feed-forward G(q) to the PID output")
    c.add_argument("--derivative", choices=("error", "measurement"), default="error", help="what the D term differentiates")
    c.add_argument("--derivative-filter", type=str, default="0", help="D-term low-pass time constant [s] (0: off)")
    c.add_argument("--control-period", type=str, help="controller period [s], a multiple of --dt (default: every step)")


def resolve_problem(args: argparse.Namespace) -> Problem:
    """Build preset, task and settings from parsed options."""
    joints = [j.strip() for j in args.joints.split(",") if j.strip()] if args.joints else None
    if args.robot == "paper" and joints is None:
        preset = paper_preset()
    else:
        source = args.robot
        if source == "paper":
            from .presets import PAPER_URDF

            source = str(PAPER_URDF)
        preset = robot_preset(load_robot(source, joints=joints))
    robot = preset.robot
    base = preset.task
    q0 = np.array(parse_list(args.q0, "--q0")) if args.q0 else base.q0
    target = np.array(parse_list(args.target, "--target")) if args.target else getattr(base.reference, "target")
    for field, values in (("--q0", q0), ("--target", target)):
        if len(values) != robot.n:
            raise ConfigError(field, f"needs {robot.n} values for joints {', '.join(robot.joint_names)}, got {len(values)}")
    duration = parse_number(args.duration, "--duration") if args.duration else base.duration
    if duration <= 0:
        raise ConfigError("--duration", f"must be > 0 [s], got {duration}")
    dt = parse_number(args.dt, "--dt") if args.dt else preset.dt
    if dt <= 0:
        raise ConfigError("--dt", f"must be > 0 [s], got {dt}")
    if dt > duration:
        raise ConfigError("--dt", f"{dt} s is longer than the duration {duration} s")
    task = Task.step(q0, target, duration)
    task.check(robot)
    period = parse_number(args.control_period, "--control-period") if args.control_period else None
    controller = PIDConfig(
        saturate=not args.no_saturation,
        derivative=args.derivative,
        derivative_filter=parse_number(args.derivative_filter, "--derivative-filter"),
        gravity_feedforward=args.gravity_ff,
        control_period=period,
    )
    controller.steps_per_update(dt)
    return Problem(preset=preset, task=task, sim=SimConfig(dt=dt, integrator=args.integrator), controller=controller)


def parse_gains(text: str | None, problem: Problem, field: str = "--gains") -> Gains:
    """Gains in the paper's order (Kp1,Ki1,Kd1,Kp2,...), or the preset's baseline when absent."""
    if text is None:
        return problem.preset.baseline
    values = parse_list(text, field)
    n = problem.preset.robot.n
    if len(values) != 3 * n:
        raise ConfigError(
            field, f"needs {3 * n} values, Kp,Ki,Kd for each of {', '.join(problem.preset.robot.joint_names)}; got {len(values)}"
        )
    return Gains.from_vector(values, n)


def format_table(metrics: Metrics, index: int, title: str) -> str:
    """A readable per-joint table of one individual's metrics."""

    def fmt(x: float | None, unit: str = "") -> str:
        if x is None:
            return "-"
        if not math.isfinite(x):
            return "never"
        return f"{x:.4g}{unit}"

    row = metrics.row(index)
    cols = ("ise", "iae", "overshoot", "rise_time", "settling_time", "steady_state_error", "peak_torque")
    heads = ("ISE", "IAE", "overshoot %", "rise s", "settle s", "ss error", "peak |tau|")
    joints = row["joints"]
    assert isinstance(joints, dict)
    width = max(8, *(len(j) for j in joints))
    lines = [title, f"{'joint':<{width}} " + " ".join(f"{h:>11}" for h in heads)]
    for name, entry in joints.items():
        lines.append(f"{name:<{width}} " + " ".join(f"{fmt(entry[c]):>11}" for c in cols))
    status = "DIVERGED" if row["diverged"] else "ok"
    lines.append(f"total ISE {fmt(row['ise'])}   IAE {fmt(row['iae'])}   {status}")
    return "\n".join(lines)


def cmd_simulate(args: argparse.Namespace) -> int:
    problem = resolve_problem(args)
    gains = parse_gains(args.gains, problem)
    robot = problem.preset.robot
    result = simulate(robot, gains, problem.task, problem.controller, problem.sim)
    metrics = compute_metrics(result)
    if args.json:
        row = metrics.row(0)
        out = {
            "robot": robot.source,
            "joint_names": list(robot.joint_names),
            "gains": {k: v[0] for k, v in gains.as_dict().items()},
            "ise": row["ise"],
            "diverged": row["diverged"],
            "diverged_time": float(result.diverged_time[0]) if result.diverged[0] else None,
            "metrics": row["joints"],
            "task": {
                "q0": problem.task.q0.tolist(),
                "target": np.asarray(getattr(problem.task.reference, "target")).tolist(),
                "duration": problem.task.duration,
                "dt": problem.sim.dt,
                "integrator": problem.sim.integrator,
            },
        }
        print(json.dumps(out, indent=2))
    else:
        label = "baseline " + problem.preset.baseline_label if args.gains is None else "given gains"
        print(format_table(metrics, 0, f"{robot.name}: {label}, {problem.task.duration:g} s at dt={problem.sim.dt:g} s"))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pidga", description="Tune robot joint PID gains with a genetic algorithm.")
    parser.add_argument("--version", action="version", version=f"pidga {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks instead of one-line errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sim = sub.add_parser("simulate", help="simulate one gain set and print its metrics")
    add_problem_options(sim)
    sim.add_argument("--gains", help="Kp1,Ki1,Kd1,Kp2,Ki2,Kd2,... (default: the preset's baseline, PID1 for the paper)")
    sim.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    sim.set_defaults(func=cmd_simulate)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 2 user error)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args))
    except PidgaError as exc:
        if args.debug:
            raise
        print(f"pidga: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pidga: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
