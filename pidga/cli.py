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
import signal
import sys
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .controller import Gains, PIDConfig
from .exceptions import ConfigError, PidgaError
from .ga import (
    BlendCrossover,
    Crossover,
    GAConfig,
    GaussianMutation,
    Mutation,
    PolynomialMutation,
    Rank,
    Roulette,
    SBXCrossover,
    Selection,
    Tournament,
)
from .metrics import Metrics, compute_metrics
from .presets import PAPER_URDF, Preset, paper_preset, robot_preset
from .robot import load_robot
from .simulate import INTEGRATORS, SimConfig, simulate
from .task import Task
from .tune import METRICS, Objective, TuneConfig

_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv}
SELECTIONS = ("tournament", "rank", "roulette")
CROSSOVERS = ("blend", "sbx")
MUTATIONS = ("polynomial", "gaussian")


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

    try:
        value = ev(ast.parse(str(text).strip(), mode="eval").body)
    except (SyntaxError, ValueError, ZeroDivisionError, OverflowError):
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


def parse_bounds(text: str, n: int, field: str = "--bounds") -> tuple[np.ndarray, np.ndarray]:
    """Gain bounds: ``LOW:HIGH`` for every gain, or ``kp=LOW:HIGH,ki=...,kd=...`` per term.

    Terms not named keep their defaults (see :func:`pidga.default_bounds`), returned as NaN.
    """
    lower = np.full((n, 3), np.nan)
    upper = np.full((n, 3), np.nan)
    allowed = "LOW:HIGH or kp=LOW:HIGH,ki=LOW:HIGH,kd=LOW:HIGH"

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
    for item in text.split(","):
        if "=" not in item:
            raise ConfigError(field, f"'{item}' must be TERM=LOW:HIGH (allowed: {allowed})")
        key, value = (s.strip() for s in item.split("=", 1))
        if key.lower() not in terms:
            raise ConfigError(field, f"unknown term '{key}' (valid: kp, ki, kd)")
        lo, hi = span(value)
        lower[:, terms[key.lower()]], upper[:, terms[key.lower()]] = lo, hi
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
    "q0": None,
    "target": None,
    "duration": None,
    "dt": None,
    "integrator": "euler",
    "no_saturation": False,
    "no_anti_windup": False,
    "gravity_ff": False,
    "derivative": "error",
    "derivative_filter": "0",
    "control_period": None,
}


def add_problem_options(p: argparse.ArgumentParser) -> None:
    """Options shared by every command that simulates: robot, joints, task, numerics."""
    g = p.add_argument_group("robot and task (default: the paper's arm and task)")
    g.add_argument(
        "--robot",
        help="URDF file, URDF XML text, an example-robot-data name (ur5, panda, z1, ...), or 'paper' (default)",
    )
    g.add_argument("--joints", help="comma-separated joints to control; the others are locked")
    g.add_argument("--q0", help="initial joint positions [rad or m], e.g. 'pi,pi/2'")
    g.add_argument("--target", help="held target positions [rad or m], e.g. 'pi/2,pi'")
    g.add_argument("--duration", help="horizon [s] (paper: 5; other robots: 3)")
    g.add_argument("--dt", help="physics time step [s] (default 0.001)")
    g.add_argument("--integrator", choices=INTEGRATORS, help="time stepping (default euler: semi-implicit)")
    c = p.add_argument_group("controller")
    c.add_argument(
        "--no-saturation", action="store_true", default=None, help="do not clip torques at the URDF effort limits"
    )
    c.add_argument(
        "--no-anti-windup", action="store_true", default=None, help="integrate the error even while saturated"
    )
    c.add_argument(
        "--gravity-ff", action="store_true", default=None, help="add gravity feed-forward G(q) to the PID output"
    )
    c.add_argument(
        "--derivative", choices=("error", "measurement"), help="what the D term differentiates (default error)"
    )
    c.add_argument("--derivative-filter", help="D-term low-pass time constant [s] (default 0: off)")
    c.add_argument("--control-period", help="controller period [s], a multiple of --dt (default: every step)")


def _opt(args: argparse.Namespace, name: str, defaults: dict[str, Any]) -> Any:
    value = getattr(args, name, None)
    return defaults.get(name) if value is None else value


def resolve_problem(args: argparse.Namespace) -> Problem:
    """Build preset, task and settings from parsed options."""
    d = PROBLEM_DEFAULTS
    joints_text = _opt(args, "joints", d)
    joints = [j.strip() for j in str(joints_text).split(",") if j.strip()] if joints_text else None
    source = str(_opt(args, "robot", d))
    if source == "paper" and joints is None:
        preset = paper_preset()
    else:
        robot = load_robot(str(PAPER_URDF) if source == "paper" else source, joints=joints)
        preset = robot_preset(robot)
    robot = preset.robot
    base = preset.task
    q0 = np.array(parse_list(args.q0, "--q0")) if args.q0 is not None else base.q0
    target = np.array(parse_list(args.target, "--target")) if args.target is not None else base.reference.target  # type: ignore[attr-defined]
    for field, values in (("--q0", q0), ("--target", target)):
        if len(values) != robot.n:
            raise ConfigError(
                field, f"needs {robot.n} values for joints {', '.join(robot.joint_names)}, got {len(values)}"
            )
    duration = parse_number(args.duration, "--duration") if args.duration is not None else base.duration
    if duration <= 0:
        raise ConfigError("--duration", f"must be > 0 [s], got {duration}")
    dt = parse_number(args.dt, "--dt") if args.dt is not None else preset.dt
    if dt <= 0:
        raise ConfigError("--dt", f"must be > 0 [s], got {dt}")
    if dt > duration:
        raise ConfigError("--dt", f"{dt} s is longer than the duration {duration} s")
    task = Task.step(q0, target, duration)
    task.check(robot)
    period_text = _opt(args, "control_period", d)
    period = parse_number(period_text, "--control-period") if period_text is not None else None
    controller = PIDConfig(
        saturate=not _opt(args, "no_saturation", d),
        anti_windup=not _opt(args, "no_anti_windup", d),
        derivative=str(_opt(args, "derivative", d)),
        derivative_filter=parse_number(_opt(args, "derivative_filter", d), "--derivative-filter"),
        gravity_feedforward=bool(_opt(args, "gravity_ff", d)),
        control_period=period,
    )
    controller.steps_per_update(dt)
    sim = SimConfig(dt=dt, integrator=str(_opt(args, "integrator", d)))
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


def format_table(metrics: Metrics, index: int, title: str) -> str:
    """A readable per-joint table of one individual's metrics."""
    row = metrics.row(index)
    return format_rows([("", row)], title)


def _fmt(x: Any) -> str:
    if x is None:
        return "never"
    if isinstance(x, float) and not math.isfinite(x):
        return "never"
    return f"{x:.4g}"


def format_rows(rows: Sequence[tuple[str, dict[str, Any]]], title: str) -> str:
    """Per-joint metrics of several labelled gain sets, one table."""
    cols = ("ise", "iae", "overshoot", "rise_time", "settling_time", "steady_state_error", "peak_torque")
    heads = ("ISE", "IAE", "overshoot %", "rise s", "settle s", "ss error", "peak |tau|")
    first_joints = rows[0][1]["joints"]
    label_w = max([5] + [len(label) for label, _ in rows])
    width = max(8, *(len(j) for j in first_joints))
    lines = [title]
    header = (f"{'gains':<{label_w}} " if len(rows) > 1 or rows[0][0] else "") + f"{'joint':<{width}} "
    lines.append(header + " ".join(f"{h:>11}" for h in heads))
    for label, row in rows:
        for name, entry in row["joints"].items():
            prefix = f"{label:<{label_w}} " if len(rows) > 1 or label else ""
            lines.append(prefix + f"{name:<{width}} " + " ".join(f"{_fmt(entry[c]):>11}" for c in cols))
        status = "DIVERGED" if row["diverged"] else "ok"
        prefix = f"{label:<{label_w}} " if len(rows) > 1 or label else ""
        lines.append(prefix + f"total ISE {_fmt(row['ise'])}   IAE {_fmt(row['iae'])}   {status}")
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
            "task": _task_dict(problem),
        }
        print(json.dumps(out, indent=2))
    else:
        label = "baseline " + problem.preset.baseline_label if args.gains is None else "given gains"
        print(
            format_table(metrics, 0, f"{robot.name}: {label}, {problem.task.duration:g} s at dt={problem.sim.dt:g} s")
        )
    return 0


def _task_dict(problem: Problem) -> dict[str, Any]:
    return {
        "q0": problem.task.q0.tolist(),
        "target": np.asarray(problem.task.reference.target).tolist(),  # type: ignore[attr-defined]
        "duration": problem.task.duration,
        "dt": problem.sim.dt,
        "integrator": problem.sim.integrator,
    }


# --- tune ------------------------------------------------------------------------------------

TUNE_DEFAULTS: dict[str, Any] = {
    "seed": "0",
    "population": "20",
    "generations": "1000",
    "crossover_prob": "0.6",
    "mutation_prob": "0.4",
    "elitism": "2",
    "selection": "tournament",
    "tournament_size": "3",
    "crossover": "blend",
    "blend_alpha": "0.5",
    "sbx_eta": "15",
    "mutation": "polynomial",
    "mutation_eta": "20",
    "mutation_scale": "0.1",
    "stall_generations": "100",
    "tolerance": "1e-6",
    "target_cost": None,
    "max_time": None,
    "bounds": None,
    "objective": "ise",
    "effort_weight": "0",
    "overshoot_weight": "0",
    "baseline": None,
    "out": None,
    "json": False,
    "quiet": False,
    "workers": None,
    "scheduler": None,
    "view": False,
    "html": None,
    "time_scale": "1",
    "geometry": "auto",
    "port": None,
}


def add_ga_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("genetic algorithm (defaults: the paper's)")
    g.add_argument("--seed", help="random seed; the same seed gives the same result (default 0)")
    g.add_argument("--population", help="individuals per generation (default 20)")
    g.add_argument("--generations", help="maximum generations (default 1000)")
    g.add_argument("--crossover-prob", help="probability a pair is crossed (default 0.6)")
    g.add_argument("--mutation-prob", help="probability a child is mutated (default 0.4)")
    g.add_argument("--elitism", help="best individuals kept unchanged (default 2)")
    g.add_argument("--selection", choices=SELECTIONS, help="parent selection (default tournament)")
    g.add_argument("--tournament-size", help="tournament size (default 3)")
    g.add_argument("--crossover", choices=CROSSOVERS, help="crossover (default blend, BLX-alpha)")
    g.add_argument("--blend-alpha", help="BLX alpha (default 0.5)")
    g.add_argument("--sbx-eta", help="SBX distribution index (default 15)")
    g.add_argument("--mutation", choices=MUTATIONS, help="mutation (default polynomial)")
    g.add_argument("--mutation-eta", help="polynomial mutation index (default 20)")
    g.add_argument("--mutation-scale", help="Gaussian mutation sigma as a fraction of the range (default 0.1)")
    g.add_argument(
        "--stall-generations", help="stop as converged after this many generations without progress (default 100)"
    )
    g.add_argument("--tolerance", help="relative improvement that counts as progress (default 1e-6)")
    g.add_argument("--target-cost", help="stop when the best cost reaches this")
    g.add_argument("--max-time", help="wall-time limit [s]")
    o = p.add_argument_group("objective and bounds")
    o.add_argument("--objective", choices=METRICS, help="integral error cost (default ise, the paper's)")
    o.add_argument("--effort-weight", help="weight of int tau^2 dt added to the cost (default 0)")
    o.add_argument("--overshoot-weight", help="weight per percent overshoot added to the cost (default 0)")
    o.add_argument(
        "--bounds",
        help="gain bounds: LOW:HIGH for all, or kp=LOW:HIGH,ki=...,kd=... "
        "(default: paper [0,100]; else from the robot)",
    )
    o.add_argument("--baseline", help="baseline gains to compare against, Kp1,Ki1,Kd1,... (default: the preset's)")


def add_output_options(p: argparse.ArgumentParser) -> None:
    out = p.add_argument_group("output")
    out.add_argument("--out", help="folder for results.json and the figures")
    out.add_argument("--json", action="store_true", default=None, help="print the result as one JSON object")
    out.add_argument("--quiet", action="store_true", default=None, help="no progress line")
    out.add_argument("--config", help="TOML file setting any of these options (command-line options win)")
    d = p.add_argument_group("distributed evaluation")
    d.add_argument("--workers", help="evaluate each generation on N local worker processes")
    d.add_argument("--scheduler", help="evaluate each generation on the Dask scheduler at ADDRESS (pidga[dist])")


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


def ga_config_from(args: argparse.Namespace, defaults: dict[str, Any] = TUNE_DEFAULTS) -> GAConfig:
    def num(name: str) -> float:
        return parse_number(_opt(args, name, defaults), "--" + name.replace("_", "-"))

    def whole(name: str, minimum: int = 0) -> int:
        return parse_int(_opt(args, name, defaults), "--" + name.replace("_", "-"), minimum)

    selection: Selection
    name = _opt(args, "selection", defaults)
    if name == "tournament":
        selection = Tournament(size=whole("tournament_size", 1))
    elif name == "rank":
        selection = Rank()
    else:
        selection = Roulette()
    crossover: Crossover
    if _opt(args, "crossover", defaults) == "blend":
        crossover = BlendCrossover(alpha=num("blend_alpha"))
    else:
        crossover = SBXCrossover(eta=num("sbx_eta"))
    mutation: Mutation
    if _opt(args, "mutation", defaults) == "polynomial":
        mutation = PolynomialMutation(eta=num("mutation_eta"))
    else:
        mutation = GaussianMutation(scale=num("mutation_scale"))
    target = _opt(args, "target_cost", defaults)
    max_time = _opt(args, "max_time", defaults)
    return GAConfig(
        population=whole("population", 2),
        max_generations=whole("generations", 1),
        crossover_prob=num("crossover_prob"),
        mutation_prob=num("mutation_prob"),
        elitism=whole("elitism"),
        selection=selection,
        crossover=crossover,
        mutation=mutation,
        stall_generations=whole("stall_generations"),
        tolerance=num("tolerance"),
        target_cost=None if target is None else parse_number(target, "--target-cost"),
        max_time=None if max_time is None else parse_number(max_time, "--max-time"),
    )


def tune_config_from(
    args: argparse.Namespace, problem: Problem, defaults: dict[str, Any] = TUNE_DEFAULTS
) -> TuneConfig:
    preset = problem.preset
    lower, upper = preset.lower.copy(), preset.upper.copy()
    bounds = _opt(args, "bounds", defaults)
    if bounds is not None:
        lo, hi = parse_bounds(bounds, preset.robot.n)
        given = ~np.isnan(lo)
        lower[given], upper[given] = lo[given], hi[given]
        bad = np.argwhere(lower > upper)
        if bad.size:
            j, t = bad[0]
            raise ConfigError("--bounds", f"joint {preset.robot.joint_names[j]} {('kp', 'ki', 'kd')[t]}: low > high")
    objective = Objective(
        metric=str(_opt(args, "objective", defaults)),
        effort_weight=parse_number(_opt(args, "effort_weight", defaults), "--effort-weight"),
        overshoot_weight=parse_number(_opt(args, "overshoot_weight", defaults), "--overshoot-weight"),
    )
    return TuneConfig(
        lower=lower,
        upper=upper,
        ga=ga_config_from(args, defaults),
        objective=objective,
        sim=problem.sim,
        controller=problem.controller,
        seed=parse_int(_opt(args, "seed", defaults), "--seed"),
    )


def effective_options(args: argparse.Namespace, *defaults: dict[str, Any]) -> dict[str, Any]:
    """Every option with the value in force (given, from the config file, or default)."""
    merged: dict[str, Any] = {}
    for table in defaults:
        for key, default in table.items():
            value = getattr(args, key, None)
            merged[key.replace("_", "-")] = default if value is None else value
    return merged


class Progress:
    """A one-line progress display on stderr, only on a terminal."""

    def __init__(self, enabled: bool, total: int) -> None:
        self.enabled = enabled
        self.total = total

    def __call__(self, ga: Any) -> None:
        if self.enabled:
            best = ga.costs[0] if ga.costs is not None else math.nan
            sys.stderr.write(
                f"\rgeneration {ga.generation}/{self.total}  best {best:.6g}  evaluations {ga.evaluations}"
            )
            sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


def run_tuning(args: argparse.Namespace, problem: Problem, config: TuneConfig, baselines: dict[str, Gains]) -> Any:
    from .tune import tune

    quiet = bool(_opt(args, "quiet", TUNE_DEFAULTS)) or bool(_opt(args, "json", TUNE_DEFAULTS))
    progress = Progress(
        enabled=not quiet and sys.stdout.isatty() and sys.stderr.isatty(), total=config.ga.max_generations
    )
    try:
        return tune(problem.preset, config, task=problem.task, baselines=baselines, callback=progress)
    finally:
        progress.close()


def write_outputs(
    out_dir: Path, payload: dict[str, Any], problem: Problem, evaluated: list[tuple[str, Gains]], ga: Any
) -> list[Path]:
    """results.json and the figures (the figures only when matplotlib is installed)."""
    from .results import atomic_write_json

    written = [atomic_write_json(out_dir / "results.json", payload)]
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        print("pidga: note: matplotlib not installed, no figures (pip install 'pidga[plot]')", file=sys.stderr)
        return written
    from .plots import Run, save_report_figures

    gains = Gains.stack([g for _, g in evaluated])
    res = simulate(problem.preset.robot, gains, problem.task, problem.controller, problem.sim)
    runs = [Run(label, res, i) for i, (label, _) in enumerate(evaluated)]
    written += save_report_figures(out_dir, runs, ga)
    return written


def result_payload(result: Any, problem: Problem, options: dict[str, Any]) -> dict[str, Any]:
    from .results import package_versions, tune_result_dict, urdf_hash

    payload = tune_result_dict(result)
    payload["task"] = _task_dict(problem)
    payload["config"] = options
    payload["urdf_sha256"] = urdf_hash(problem.preset.robot.urdf_xml)
    payload["versions"] = package_versions()
    return payload


def make_executor(args: argparse.Namespace) -> tuple[Any, Any, int | None]:
    """(executor, dask client, chunks) from ``--workers`` / ``--scheduler``; Nones for serial."""
    workers = _opt(args, "workers", TUNE_DEFAULTS)
    scheduler = _opt(args, "scheduler", TUNE_DEFAULTS)
    if workers is not None and scheduler is not None:
        raise ConfigError("--workers", "give either --workers or --scheduler, not both")
    if workers is not None:
        from .distributed import process_pool

        n = parse_int(workers, "--workers", 1)
        return process_pool(n), None, n
    if scheduler is not None:
        from .distributed import dask_executor

        executor, client = dask_executor(str(scheduler))
        n = max(1, len(client.scheduler_info().get("workers", {})))  # type: ignore[attr-defined]
        return executor, client, n
    return None, None, None


class _Stopper:
    """Turns the first SIGINT/SIGTERM into a request to stop after the current generation."""

    def __init__(self) -> None:
        self.signal: int | None = None
        self._old: dict[int, Any] = {}

    def __enter__(self) -> _Stopper:
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self._old[sig] = signal.signal(sig, self._handle)
            except ValueError:  # not the main thread: leave signals alone
                pass
        return self

    def _handle(self, signum: int, _frame: Any) -> None:
        if self.signal is not None:
            raise KeyboardInterrupt  # a second signal: stop now
        self.signal = signum

    def __exit__(self, *exc: object) -> None:
        for sig, handler in self._old.items():
            signal.signal(sig, handler)

    @property
    def exit_code(self) -> int:
        return 128 + int(self.signal or 0)


def cmd_tune(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from .checkpoint import RUN_ONLY, check_urdf, compare_options, load_checkpoint, save_checkpoint
    from .results import urdf_hash
    from .tune import new_ga

    apply_config_file(args, parser)
    resume = getattr(args, "resume", None)
    checkpoint = None
    if resume:
        checkpoint = load_checkpoint(resume)
        stored = checkpoint["options"]
        for key, value in stored.items():
            dest = key.replace("-", "_")
            if key in RUN_ONLY:
                continue
            if getattr(args, dest, None) is None:
                setattr(args, dest, value)
        if args.out is None:
            args.out = resume
    problem = resolve_problem(args)
    config = tune_config_from(args, problem)
    baseline_text = _opt(args, "baseline", TUNE_DEFAULTS)
    baseline = parse_gains(baseline_text, problem, "--baseline")
    label = problem.preset.baseline_label if baseline_text is None else "baseline"
    options = effective_options(args, PROBLEM_DEFAULTS, TUNE_DEFAULTS)
    digest = urdf_hash(problem.preset.robot.urdf_xml)
    ga = new_ga(config)
    if checkpoint is not None:
        compare_options(checkpoint["options"], options, str(resume))
        check_urdf(checkpoint["urdf_sha256"], digest, problem.preset.robot.source, str(resume))
        ga.restore(checkpoint["ga"])
    out = _opt(args, "out", TUNE_DEFAULTS)
    quiet = bool(_opt(args, "quiet", TUNE_DEFAULTS)) or bool(_opt(args, "json", TUNE_DEFAULTS))
    progress = Progress(
        enabled=not quiet and sys.stdout.isatty() and sys.stderr.isatty(), total=config.ga.max_generations
    )

    from .tune import tune

    executor, client, chunks = make_executor(args)
    with _Stopper() as stopper:

        def after_generation(g: Any) -> bool:
            progress(g)
            if out:
                save_checkpoint(out, options, digest, g.state())
            return stopper.signal is not None

        try:
            result = tune(
                problem.preset,
                config,
                task=problem.task,
                baselines={label: baseline},
                callback=after_generation,
                executor=executor,
                chunks=chunks,
                ga=ga,
            )
        finally:
            progress.close()
            if executor is not None:
                executor.shutdown(wait=True)
            if client is not None:
                client.close()  # type: ignore[attr-defined]
    interrupted = stopper.signal is not None
    if interrupted and not out:
        out = "pidga-tune-interrupted"
        save_checkpoint(out, options, digest, ga.state())
    payload = result_payload(result, problem, options)
    payload["interrupted"] = interrupted
    if interrupted:
        payload["stop_reason"] = "interrupted"
    written: list[Path] = []
    if out:
        evaluated = [("tuned", result.best.gains)] + [(b.label, b.gains) for b in result.baselines]
        written = write_outputs(Path(out), payload, problem, evaluated, result.ga)
    if _opt(args, "json", TUNE_DEFAULTS):
        print(json.dumps(payload, indent=2))
    else:
        print_tune_report(result, problem, written)
    view_html = getattr(args, "html", None)
    if (getattr(args, "view", None) or view_html) and not interrupted:
        labelled = [("tuned", result.best.gains)] + [(b.label, b.gains) for b in result.baselines]
        show(args, problem, labelled, view_html, serve_live=bool(getattr(args, "view", None)))
    if interrupted:
        print(
            f"pidga: interrupted after generation {result.ga.generations}; best so far in {out}/results.json; "
            f"continue with: pidga tune --resume {out}",
            file=sys.stderr,
        )
        return stopper.exit_code
    return 0


def print_tune_report(result: Any, problem: Problem, written: list[Path]) -> None:
    rows = [("tuned", result.best.metrics)] + [(b.label, b.metrics) for b in result.baselines]
    ga = result.ga
    state = f"converged at generation {ga.converged_generation}" if ga.converged else f"stopped ({ga.stop_reason})"
    print(
        f"{problem.preset.robot.name}: {ga.generations} generations, {ga.evaluations} evaluations, "
        f"{state}, {result.elapsed:.1f} s"
    )
    g = result.best.gains
    print("tuned gains (Kp, Ki, Kd per joint):")
    for j, name in enumerate(result.joint_names):
        print(f"  {name}: {g.kp[0, j]:.6g}, {g.ki[0, j]:.6g}, {g.kd[0, j]:.6g}")
    print("gains vector: " + ",".join(f"{x:.6g}" for x in g.to_vector()[0]))
    print(format_rows(rows, "metrics on the task:"))
    for path in written:
        print(f"wrote {path}")


# --- reproduce ------------------------------------------------------------------------------


def cmd_reproduce(args: argparse.Namespace) -> int:
    """The paper's study: GA with the paper's settings, then PID1 / paper GA / pidga tuned."""
    from .presets import PAPER_GA
    from .tune import evaluate

    problem = resolve_problem(argparse.Namespace(**{k: None for k in PROBLEM_DEFAULTS}))
    config = tune_config_from(args, problem)
    result = run_tuning(args, problem, config, {"PID1": problem.preset.baseline})
    paper = evaluate(problem.preset.robot, problem.task, Gains.from_vector(PAPER_GA, 2), config, ["paper GA"])[0]
    rows = [("PID1", result.baselines[0].metrics), ("paper GA", paper.metrics), ("pidga", result.best.metrics)]
    ga = result.ga
    lines = [
        "Reproduction of 'Optimize the parameters of the PID controller using genetic algorithm "
        "for robot manipulators'",
        f"task: q0 = [pi, pi/2] -> [pi/2, pi], {problem.task.duration:g} s, "
        f"dt = {problem.sim.dt:g} s ({problem.sim.integrator})",
        f"GA: population {config.ga.population}, crossover {config.ga.crossover_prob}, "
        f"mutation {config.ga.mutation_prob}, "
        f"bounds [0, 100], seed {config.seed}: {ga.generations} generations, {ga.evaluations} evaluations, "
        + (f"converged at generation {ga.converged_generation}" if ga.converged else f"stopped ({ga.stop_reason})")
        + f", {result.elapsed:.1f} s",
        "",
        "gains (Kp1, Ki1, Kd1, Kp2, Ki2, Kd2):",
        "  PID1     " + ", ".join(f"{x:g}" for x in problem.preset.baseline.to_vector()[0]),
        "  paper GA " + ", ".join(f"{x:g}" for x in PAPER_GA),
        "  pidga    " + ", ".join(f"{x:.4g}" for x in result.best.gains.to_vector()[0]),
        "",
        format_rows(rows, "metrics:"),
        "",
        f"ISE: PID1 {rows[0][1]['ise']:.4f}, paper GA {rows[1][1]['ise']:.4f}, pidga {rows[2][1]['ise']:.4f} "
        f"({100 * (1 - rows[2][1]['ise'] / rows[1][1]['ise']):.1f} % below the paper's GA gains)",
    ]
    table = "\n".join(lines)
    out = Path(_opt(args, "out", {"out": "pidga-reproduce"}))
    from .results import atomic_write_text

    payload = result_payload(result, problem, effective_options(args, TUNE_DEFAULTS))
    from .results import evaluation_dict

    payload["paper_ga"] = evaluation_dict(paper)
    evaluated = [("PID1", problem.preset.baseline), ("paper GA", paper.gains), ("pidga", result.best.gains)]
    written = write_outputs(out, payload, problem, evaluated, ga)
    written.append(atomic_write_text(out / "table.txt", table + "\n"))
    if _opt(args, "json", TUNE_DEFAULTS):
        print(json.dumps(payload, indent=2))
    else:
        print(table)
        for path in written:
            print(f"wrote {path}")
    return 0


# --- view -----------------------------------------------------------------------------------


def gains_from_results(path: str, problem: Problem) -> Gains:
    """The tuned gains of a ``results.json`` written by ``pidga tune --out``."""
    p = Path(path)
    if p.is_dir():
        p = p / "results.json"
    if not p.is_file():
        raise ConfigError("--results", f"{p}: no such file")
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
        vector = data["best"]["vector"]
    except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError):
        raise ConfigError("--results", f"{p}: not a pidga results.json (needs best.vector)") from None
    n = problem.preset.robot.n
    if len(vector) != 3 * n:
        raise ConfigError("--results", f"{p}: has gains for {len(vector) // 3} joints, the robot has {n}")
    return Gains.from_vector(vector, n)


def show(
    args: argparse.Namespace, problem: Problem, labelled: list[tuple[str, Gains]], html: str | None, serve_live: bool
) -> list[Path]:
    """Simulate the labelled gain sets and show them (live server) or export them (HTML)."""
    from .viewer import Rollout, ViewConfig, export_html, serve

    robot = problem.preset.robot
    gains = Gains.stack([g for _, g in labelled])
    result = simulate(robot, gains, problem.task, problem.controller, problem.sim)
    rollouts = [Rollout(label, result, i) for i, (label, _) in enumerate(labelled)]
    target = np.asarray(problem.task.reference.target)  # type: ignore[attr-defined]
    scale = parse_number(getattr(args, "time_scale", None) or "1", "--time-scale")
    if scale <= 0:
        raise ConfigError("--time-scale", f"must be > 0, got {scale}")
    view = ViewConfig(time_scale=scale, geometry=getattr(args, "geometry", None) or "auto")
    written: list[Path] = []
    if html:
        written.append(export_html(html, robot, rollouts, target, view))
        print(f"wrote {written[-1]}")
    if serve_live:
        port = getattr(args, "port", None)

        def ready(url: str) -> None:
            print(f"meshcat: {url}  ({', '.join(label for label, _ in labelled)}; Ctrl-C to stop)", flush=True)

        serve(
            robot, rollouts, target, view, port=None if port is None else parse_int(port, "--port", 1), on_ready=ready
        )
    return written


def add_view_options(p: argparse.ArgumentParser, standalone: bool) -> None:
    v = p.add_argument_group("viewer (pidga[viz])")
    if standalone:
        v.add_argument("--gains", help="gains to show, Kp1,Ki1,Kd1,... (default: the preset's baseline)")
        v.add_argument("--compare", help="a second gain set to show beside the first")
        v.add_argument("--results", help="results.json (or its folder) from 'pidga tune --out': show its tuned gains")
        v.add_argument("--html", help="write a self-contained HTML replay to this file and exit (no server)")
    else:
        v.add_argument(
            "--view", action="store_true", default=None, help="show tuned beside baseline in Meshcat at the end"
        )
        v.add_argument("--html", help="write a self-contained HTML replay of tuned beside baseline")
    v.add_argument("--time-scale", help="simulated seconds per second of playback (default 1)")
    v.add_argument(
        "--geometry", choices=("auto", "visual", "collision"), help="which URDF geometry to draw (default auto)"
    )
    v.add_argument("--port", help="web port of the Meshcat server (default: first free from 7000)")


def cmd_view(args: argparse.Namespace) -> int:
    problem = resolve_problem(args)
    labelled: list[tuple[str, Gains]] = []
    if args.results:
        labelled.append(("tuned", gains_from_results(args.results, problem)))
    if args.gains is not None or not labelled:
        label = "gains" if args.gains is not None else problem.preset.baseline_label
        labelled.append((label, parse_gains(args.gains, problem)))
    if args.compare is not None:
        labelled.append(("compare", parse_gains(args.compare, problem, "--compare")))
    elif args.results and args.gains is None:
        labelled.append((problem.preset.baseline_label, problem.preset.baseline))
    show(args, problem, labelled, args.html, serve_live=not args.html)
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
    sim.set_defaults(func=lambda a: cmd_simulate(a))

    tune = sub.add_parser("tune", help="tune the gains with the GA and compare them with a baseline")
    add_problem_options(tune)
    add_ga_options(tune)
    add_output_options(tune)
    tune.add_argument("--resume", help="continue the interrupted run whose checkpoint is in this folder")
    add_view_options(tune, standalone=False)
    tune.set_defaults(func=lambda a: cmd_tune(a, tune))

    view = sub.add_parser("view", help="watch gains move the robot in Meshcat, or export an HTML replay")
    add_problem_options(view)
    add_view_options(view, standalone=True)
    view.set_defaults(func=lambda a: cmd_view(a))

    rep = sub.add_parser("reproduce", help="the paper's study in one command: table and figures")
    rep.add_argument("--out", help="output folder (default pidga-reproduce)")
    rep.add_argument("--seed", help="random seed (default 0)")
    rep.add_argument("--generations", help="maximum generations (default 1000, the paper's)")
    rep.add_argument("--json", action="store_true", default=None, help="print the result as one JSON object")
    rep.add_argument("--quiet", action="store_true", default=None, help="no progress line")
    rep.set_defaults(func=lambda a: cmd_reproduce(a))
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
    except BrokenPipeError:
        # The reader of our output went away (e.g. `| head`): not an error of ours.
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
