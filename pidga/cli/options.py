"""Option parsing shared by every command: numbers, lists, bounds, the robot and task, TOML files.

Written once here; each command module adds its own options and reads them through
:func:`option`, which falls back to the documented defaults.
"""

from __future__ import annotations

import argparse
import ast
import math
import operator
import sys
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pidga.control.actuators import ActuatorConfig
from pidga.control.controller import Gains, PIDConfig
from pidga.control.sensors import SensorConfig
from pidga.exceptions import ConfigError
from pidga.model.robot import load_robot
from pidga.sim.config import SimConfig
from pidga.sim.task import Task, retarget, wrap_notes
from pidga.tuning.presets import PAPER_URDF, Preset, paper_preset, rebound, robot_preset

_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv}


#: Longest text accepted as one number (``pi`` expressions): a guard against inputs that make
#: the expression parser recurse or allocate without bound.
MAX_NUMBER_TEXT = 200


def parse_number(text: str, field: str) -> float:
    """A number, allowing ``pi`` and simple arithmetic (``pi/2``, ``-3*pi/4``)."""

    def ev(node: ast.AST) -> float:
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id == "pi":
            return math.pi
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            value = ev(node.operand)
            return -value if isinstance(node.op, ast.USub) else value
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.left), ev(node.right))
        raise ValueError(text)

    if len(str(text)) > MAX_NUMBER_TEXT:
        raise ConfigError(field, f"a number of {len(str(text))} characters is too long (at most {MAX_NUMBER_TEXT})")
    try:
        value = ev(ast.parse(str(text).strip(), mode="eval").body)
    except (SyntaxError, ValueError, ZeroDivisionError, OverflowError, RecursionError, MemoryError):
        raise ConfigError(field, f"'{text}' is not a number (numbers, pi and + - * / are allowed)") from None
    if not math.isfinite(value):
        raise ConfigError(field, f"'{text}' is not a finite number")
    return value


def parse_int(text: str, field: str, minimum: int = 0) -> int:
    """A whole number of at least ``minimum``."""
    try:
        value = int(str(text).strip())
    except ValueError:
        raise ConfigError(field, f"'{text}' is not a whole number") from None
    if value < minimum:
        raise ConfigError(field, f"must be >= {minimum}, got {value}")
    return value


def parse_list(text: str, field: str) -> list[float]:
    """Comma- or space-separated numbers."""
    tokens = [t for t in str(text).replace(",", " ").split() if t]
    if not tokens:
        raise ConfigError(field, "needs at least one number")
    return [parse_number(t, field) for t in tokens]


def parse_bounds(
    text: str, n: int, field: str = "--bounds", joint_names: Sequence[str] = ()
) -> tuple[np.ndarray, np.ndarray]:
    """Gain bounds: ``LOW:HIGH`` for every gain, or ``TERM=LOW:HIGH`` items for a term of every
    joint (``kp=0:100,kd=0:20``) or ``JOINT.TERM=LOW:HIGH`` for one joint's (``elbow.kp=0:400``);
    later items win. Terms not named keep their defaults (see :func:`pidga.default_bounds`),
    returned as NaN."""
    lower = np.full((n, 3), np.nan)
    upper = np.full((n, 3), np.nan)
    allowed = "LOW:HIGH, or TERM=LOW:HIGH and JOINT.TERM=LOW:HIGH items (TERM: kp, ki, kd)"

    def span(part: str) -> tuple[float, float]:
        if part.count(":") != 1:
            raise ConfigError(field, f"'{part}' must be LOW:HIGH (allowed: {allowed})")
        lo_s, hi_s = part.split(":")
        lo, hi = parse_number(lo_s, field), parse_number(hi_s, field)
        if lo > hi:
            raise ConfigError(field, f"low {lo:g} > high {hi:g} in '{part}'")
        return lo, hi

    text = str(text).strip()
    if "=" not in text:
        lo, hi = span(text)
        lower[:], upper[:] = lo, hi
        return lower, upper
    terms = {"kp": 0, "ki": 1, "kd": 2}
    seen: set[str] = set()
    for item in text.split(","):
        if "=" not in item:
            raise ConfigError(field, f"'{item}' must be TERM=LOW:HIGH (allowed: {allowed})")
        key, value = (part.strip() for part in item.split("=", 1))
        joint, _, term = key.rpartition(".")
        if term.lower() not in terms:
            raise ConfigError(field, f"unknown term '{term}' in '{key}' (valid: kp, ki, kd)")
        if key.lower() in seen:
            raise ConfigError(field, f"'{key}' is given twice")
        seen.add(key.lower())
        rows: int | slice = slice(None)
        if joint:
            if joint not in joint_names:
                raise ConfigError(field, f"'{joint}' is not a controlled joint (valid: {', '.join(joint_names)})")
            rows = list(joint_names).index(joint)
        lo, hi = span(value)
        lower[rows, terms[term.lower()]], upper[rows, terms[term.lower()]] = lo, hi
    return lower, upper


@dataclass(frozen=True)
class Problem:
    """What the robot/task options of a command resolve to."""

    preset: Preset
    task: Task
    sim: SimConfig
    controller: PIDConfig


# Options every simulating command takes, with their documented defaults (None: the preset's).


PROBLEM_DEFAULTS: dict[str, Any] = {
    "robot": "paper",
    "joints": None,
    "package_dir": None,
    "armature": None,
    "q0": None,
    "target": None,
    "duration": None,
    "dt": None,
    "integrator": "euler",
    "threads": None,
    "no_saturation": False,
    "no_anti_windup": False,
    "gravity_ff": False,
    "derivative": "error",
    "derivative_filter": "0",
    "control_period": None,
    "position_noise": "0",
    "velocity_noise": "0",
    "noise_seed": "0",
    "encoder_counts": "0",
    "velocity": "measured",
    "delay": "0",
    "actuator_lag": "0",
    "torque_rate": None,
    "law": "paper",
    "distro": "jazzy",
    "ff_velocity_scale": "0",
    "i_clamp": "1",
}


def option(args: argparse.Namespace, name: str, defaults: dict[str, Any]) -> Any:
    """The value of option ``name``: given, else from ``defaults``."""
    value = getattr(args, name, None)
    return defaults.get(name) if value is None else value


def package_dirs(given: Any) -> tuple[str, ...] | None:
    """The ``--package-dir`` folders, each checked to exist (``None``: none given)."""
    if not given:
        return None
    out = []
    for folder in given if isinstance(given, (list, tuple)) else [given]:
        path = Path(str(folder)).expanduser()
        if not path.is_dir():
            raise ConfigError("--package-dir", f"{folder}: no such folder")
        out.append(str(path.resolve()))
    return tuple(out)


def resolve_problem(args: argparse.Namespace) -> Problem:
    """Build preset, task and settings from parsed options."""
    d = PROBLEM_DEFAULTS
    joints_text = option(args, "joints", d)
    joints = None if joints_text is None else [j.strip() for j in str(joints_text).split(",") if j.strip()]
    if joints is not None and not joints:
        raise ConfigError("--joints", f"'{joints_text}' names no joint (give comma-separated joint names)")
    source = str(option(args, "robot", d))
    armature = None if (text := option(args, "armature", d)) is None else parse_list(text, "--armature")
    dirs = package_dirs(option(args, "package_dir", d))
    if source == "paper" and joints is None and armature is None and dirs is None:
        preset = paper_preset()
    else:
        robot = load_robot(
            str(PAPER_URDF) if source == "paper" else source, joints=joints, armature=armature, package_dirs=dirs
        )
        preset = robot_preset(robot)
    robot = preset.robot
    for note in robot.warnings:
        print(f"pidga: warning: {note}", file=sys.stderr)
    base = preset.task
    q0_text, target_text = getattr(args, "q0", None), getattr(args, "target", None)
    q0 = np.array(parse_list(q0_text, "--q0")) if q0_text is not None else base.q0
    target = np.array(parse_list(target_text, "--target")) if target_text is not None else base.reference.target  # type: ignore[attr-defined]
    for field, values in (("--q0", q0), ("--target", target)):
        if len(values) != robot.n:
            raise ConfigError(
                field, f"needs {robot.n} values for joints {', '.join(robot.joint_names)}, got {len(values)}"
            )
    duration = None if getattr(args, "duration", None) is None else parse_number(args.duration, "--duration")
    if duration is not None and duration <= 0:
        raise ConfigError("--duration", f"must be > 0 [s], got {duration}")
    task = retarget(robot, base, q0, target, duration)
    duration = task.duration
    dt = parse_number(args.dt, "--dt") if args.dt is not None else preset.dt
    if dt <= 0:
        raise ConfigError("--dt", f"must be > 0 [s], got {dt}")
    if dt > duration:
        raise ConfigError("--dt", f"{dt} s is longer than the duration {duration} s")
    task.check(robot)
    period_text = option(args, "control_period", d)
    period = parse_number(period_text, "--control-period") if period_text is not None else None

    def joint_values(name: str, minimum: float = 0.0) -> float | list[float]:
        values = parse_list(option(args, name, d), "--" + name.replace("_", "-"))
        if len(values) not in (1, robot.n):
            raise ConfigError(
                "--" + name.replace("_", "-"), f"needs 1 value or {robot.n} (one per joint), got {len(values)}"
            )
        if min(values) < minimum:
            raise ConfigError("--" + name.replace("_", "-"), f"must be >= {minimum:g}, got {min(values):g}")
        return values[0] if len(values) == 1 else values

    sensors = SensorConfig(
        position_noise=joint_values("position_noise"),
        velocity_noise=joint_values("velocity_noise"),
        noise_seed=parse_int(option(args, "noise_seed", d), "--noise-seed"),
        encoder_counts=joint_values("encoder_counts"),
        velocity=str(option(args, "velocity", d)),
        delay=parse_int(option(args, "delay", d), "--delay"),
    )
    rate = option(args, "torque_rate", d)
    lag = parse_number(option(args, "actuator_lag", d), "--actuator-lag")
    if lag < 0:
        raise ConfigError("--actuator-lag", f"must be >= 0 [s], got {lag:g}")
    rate_value = None if rate is None else parse_number(rate, "--torque-rate")
    if rate_value is not None and rate_value <= 0:
        raise ConfigError("--torque-rate", f"must be > 0 [N*m/s], got {rate_value:g}")
    actuator = ActuatorConfig(lag=lag, torque_rate=rate_value)
    controller = PIDConfig(
        saturate=not option(args, "no_saturation", d),
        anti_windup=not option(args, "no_anti_windup", d),
        derivative=str(option(args, "derivative", d)),
        derivative_filter=parse_number(option(args, "derivative_filter", d), "--derivative-filter"),
        gravity_feedforward=bool(option(args, "gravity_ff", d)),
        control_period=period,
        sensors=sensors,
        actuator=actuator,
        law=str(option(args, "law", d)),
        distro=str(option(args, "distro", d)),
        ff_velocity_scale=parse_number(option(args, "ff_velocity_scale", d), "--ff-velocity-scale"),
        i_clamp=parse_number(option(args, "i_clamp", d), "--i-clamp"),
    )
    controller.check_horizon(dt, duration)
    for note in wrap_notes(robot, task, controller, dt):
        print(f"pidga: warning: {note}", file=sys.stderr)
    threads_text = option(args, "threads", d)
    threads = None if threads_text is None else parse_int(threads_text, "--threads", 1)
    sim = SimConfig(dt=dt, integrator=str(option(args, "integrator", d)), threads=threads)
    from pidga import startup

    if preset.name != "paper" and (controller != PIDConfig() or sim.dt != preset.dt or sim.integrator != "euler"):
        preset = rebound(preset, controller, sim)
    startup.release()  # the robot is loaded: a Ctrl-C from now on is handled as usual
    return Problem(preset=preset, task=task, sim=sim, controller=controller)


def parse_gains(text: str | None, problem: Problem, field: str = "--gains") -> Gains:
    """Gains in the paper's order (Kp1,Ki1,Kd1,Kp2,...), or the preset's baseline when absent."""
    if text is None:
        return problem.preset.baseline
    values = parse_list(text, field)
    robot = problem.preset.robot
    if len(values) != 3 * robot.n:
        raise ConfigError(
            field, f"needs {3 * robot.n} values, Kp,Ki,Kd for each of {', '.join(robot.joint_names)}; got {len(values)}"
        )
    return Gains.from_vector(values, robot.n)


def apply_config_file(args: argparse.Namespace, parser: argparse.ArgumentParser) -> dict[str, Any]:
    """Fill options not given on the command line from ``--config FILE.toml``.

    Keys are the long option names (``population``, ``crossover-prob`` or ``crossover_prob``);
    unknown keys are errors. Returns what the file set.
    """
    path = getattr(args, "config", None)
    if not path:
        return {}
    p = Path(path)
    if not p.is_file():
        raise ConfigError(str(p), "config file not found")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(str(p), f"is not valid TOML ({exc})") from None
    flags = {a.dest for a in parser._actions if isinstance(a, argparse._StoreTrueAction)}
    valid = {a.dest for a in parser._actions if a.dest not in ("help", "config", "debug", "func", "command")}
    used: dict[str, Any] = {}
    for key, value in data.items():
        dest = key.replace("-", "_")
        if dest not in valid:
            raise ConfigError(
                f"{p}: key '{key}'", f"unknown (valid: {', '.join(sorted(v.replace('_', '-') for v in valid))})"
            )
        if isinstance(value, dict):
            raise ConfigError(f"{p}: key '{key}'", "must be a value, not a table")
        if dest in flags:
            if not isinstance(value, bool):
                raise ConfigError(f"{p}: key '{key}'", f"must be true or false, got {value!r}")
        elif isinstance(value, bool):
            raise ConfigError(f"{p}: key '{key}'", f"must be a number or text, got {value!r}")
        elif isinstance(value, list):
            value = ",".join(str(v) for v in value)
        else:
            value = str(value)
        action = next(a for a in parser._actions if a.dest == dest)
        if action.choices is not None and value not in action.choices:
            raise ConfigError(f"{p}: key '{key}'", f"must be one of {', '.join(action.choices)}, got '{value}'")
        if getattr(args, dest, None) is None:
            setattr(args, dest, value)
        used[key] = value
    return used


def effective_options(args: argparse.Namespace, *defaults: dict[str, Any]) -> dict[str, Any]:
    """Every option with the value in force (given, from the config file, or default)."""
    merged: dict[str, Any] = {}
    for table in defaults:
        for key, default in table.items():
            value = getattr(args, key, None)
            merged[key.replace("_", "-")] = default if value is None else value
    return merged
