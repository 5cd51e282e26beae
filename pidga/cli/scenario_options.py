"""Options of robust tuning: scenarios (tasks x model variants), aggregation, constraints, holdout.

Every option is also a key of ``--config FILE.toml``; ``--scenarios FILE.toml`` holds the
same keys (underscores or hyphens) plus ``[[task]]`` tables (``q0``, ``target``, optional
``duration`` and ``move_time``) for explicit tasks.
"""

from __future__ import annotations

import argparse
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from pidga.cli.options import Problem, option, parse_int, parse_list, parse_number
from pidga.exceptions import ConfigError
from pidga.sim.reference import QuinticMove, Sinusoid
from pidga.sim.task import Task, retarget
from pidga.tuning.constraints import Constraints
from pidga.tuning.robust import AGGREGATES, RobustConfig
from pidga.tuning.scenarios import RANGES, ModelVariant, ScenarioSpace

SCENARIO_DEFAULTS: dict[str, Any] = {
    "scenarios": None,
    "payload": None,
    "payload_frame": None,
    "payload_com": None,
    "payload_inertia": None,
    "mass_scale": None,
    "damping_scale": None,
    "friction_scale": None,
    "armature_scale": None,
    "scenarios_from": None,
    "moves": "0",
    "trajectory": None,
    "samples": None,
    "scenario_seed": "0",
    "aggregate": "mean",
    "max_overshoot": None,
    "max_torque": None,
    "max_velocity": None,
    "max_settling": None,
    "max_ss_error": None,
    "holdout": "0",
    "compare_nominal": False,
    "every_scenario": False,
    "margins_on": "nominal",
}


def add_scenario_options(p: argparse.ArgumentParser, tune: bool = True) -> None:
    """The scenario and constraint options; ``tune`` adds the ones only a search uses
    (``--holdout``, ``--compare-nominal``)."""
    g = p.add_argument_group("scenarios and constraints (robust tuning; default: the one task, nominal model)")
    g.add_argument("--scenarios", help="TOML file describing the scenarios (keys as these options, plus [[task]])")
    g.add_argument("--payload", help="payload mass range LOW:HIGH [kg] on the last link (or --payload-frame)")
    g.add_argument("--payload-frame", help="link the payload is fixed to (default: the last controlled link)")
    g.add_argument("--payload-com", help="the payload's centre of mass X,Y,Z in that link's frame [m] (default 0,0,0)")
    g.add_argument(
        "--payload-inertia", help="the payload's principal moments IXX,IYY,IZZ [kg*m^2] (default 0: a point)"
    )
    g.add_argument("--mass-scale", help="range LOW:HIGH of each link's mass and inertia factor")
    g.add_argument("--damping-scale", help="range LOW:HIGH of the joints' damping factor")
    g.add_argument("--friction-scale", help="range LOW:HIGH of the joints' friction factor")
    g.add_argument("--armature-scale", help="range LOW:HIGH of the joints' armature factor")
    g.add_argument(
        "--scenarios-from",
        help="folder of `pidga identify`: model ranges centred on the identified values, +-2 standard errors",
    )
    g.add_argument("--moves", help="random reachable point-to-point moves added to the tasks (seeded)")
    g.add_argument("--trajectory", help="CSV reference to follow: header t,<joint>,... (every controlled joint)")
    g.add_argument("--samples", help="model variants drawn from the ranges (Latin hypercube; default 8 with a range)")
    g.add_argument("--scenario-seed", help="seed of the scenario draws (default 0; the held-out set uses another)")
    g.add_argument("--aggregate", help="how scenario costs combine: mean (default), worst, cvar[:ALPHA] (default 0.2)")
    g.add_argument("--max-overshoot", help="constraint: overshoot of every joint [%%]")
    g.add_argument("--max-torque", help="constraint: peak |tau| [N*m], or auto (the URDF effort limits)")
    g.add_argument("--max-velocity", help="constraint: peak |v| [rad/s], or auto (the URDF velocity limits)")
    g.add_argument("--max-settling", help="constraint: 2 %% settling time of every joint [s]")
    g.add_argument("--max-ss-error", help="constraint: final |error| of every joint [rad]")
    if not tune:
        return
    g.add_argument("--holdout", help="model variants of the held-out check after tuning (default 0: none)")
    g.add_argument(
        "--compare-nominal",
        action="store_true",
        default=None,
        help="also tune on the nominal scenario alone (same budget and seed) and compare on every scenario",
    )
    g.add_argument(
        "--every-scenario",
        action="store_true",
        default=None,
        help="simulate every individual on every scenario (default: race them on an active set; the kept "
        "individuals and their costs are the same)",
    )
    g.add_argument(
        "--margins-on",
        choices=("nominal", "every"),
        help="where --stability margins requires the phase and gain margins: nominal (default: on the nominal "
        "model, every scenario model stable) or every scenario model",
    )


def _flag(value: Any, field: str) -> bool:
    """A yes/no option (a TOML boolean, or the flag given)."""
    if isinstance(value, bool):
        return value
    raise ConfigError(field, f"must be true or false, got {value!r}")


def _span(text: Any, field: str) -> tuple[float, float] | None:
    if text is None:
        return None
    if isinstance(text, (list, tuple)):
        values = [float(x) for x in text]
    else:
        parts = str(text).split(":")
        if len(parts) != 2:
            raise ConfigError(field, f"'{text}' must be LOW:HIGH")
        values = [parse_number(x, field) for x in parts]
    if len(values) != 2:
        raise ConfigError(field, f"'{text}' must be LOW:HIGH")
    return values[0], values[1]


def _file(path: str) -> dict[str, Any]:
    p = Path(path)
    if not p.is_file():
        raise ConfigError("--scenarios", f"{p}: no such file")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError("--scenarios", f"{p} is not valid TOML ({exc})") from None
    out = {k.replace("-", "_"): v for k, v in data.items()}
    unknown = sorted(set(out) - set(SCENARIO_DEFAULTS) - {"task", "model", "seed"})
    if unknown:
        valid = ", ".join(sorted(k.replace("_", "-") for k in SCENARIO_DEFAULTS if k != "scenarios"))
        raise ConfigError(f"{p}: key '{unknown[0]}'", f"unknown (valid: {valid}, task, model)")
    return out


def _triple(value: Any, field: str) -> tuple[float, float, float]:
    if value is None:
        return (0.0, 0.0, 0.0)
    numbers = [float(x) for x in value] if isinstance(value, (list, tuple)) else parse_list(value, field)
    if len(numbers) != 3:
        raise ConfigError(field, f"needs 3 values (x, y, z), got {len(numbers)}")
    return (numbers[0], numbers[1], numbers[2])


#: Keys of a ``[[model]]`` table of a scenario file.
MODEL_KEYS = (
    "payload",
    "payload_com",
    "payload_inertia",
    "payload_frame",
    "mass_scale",
    "damping_scale",
    "friction_scale",
    "armature",
    "armature_scale",
)


def _models(entries: Any, path: str, joints: tuple[str, ...]) -> tuple[ModelVariant, ...]:
    """Model variants listed in ``[[model]]`` tables."""
    out = []
    for i, entry in enumerate(entries or []):
        where = f"{path}: model {i + 1}"
        if not isinstance(entry, dict):
            raise ConfigError(where, f"must be a table of {', '.join(MODEL_KEYS)}")
        entry = {k.replace("-", "_"): v for k, v in entry.items()}
        bad = [k for k in entry if k not in MODEL_KEYS]
        if bad:
            raise ConfigError(f"{where} key '{bad[0]}'", f"unknown (valid: {', '.join(MODEL_KEYS)})")
        if "armature" in entry:
            entry["armature"] = _armature(entry["armature"], f"{where} armature", joints)
        for key in ("payload", "mass_scale", "damping_scale", "friction_scale", "armature_scale"):
            value = entry.get(key)
            if value is not None and not (
                isinstance(value, (int, float)) and not isinstance(value, bool) and value >= 0
            ):
                raise ConfigError(f"{where} {key}", f"must be a number >= 0, got {value!r}")
        if "payload_com" in entry:
            entry["payload_com"] = _triple(entry["payload_com"], f"{where} payload_com")
        if "payload_inertia" in entry:
            entry["payload_inertia"] = _triple(entry["payload_inertia"], f"{where} payload_inertia")
        out.append(ModelVariant(**entry))
    return tuple(out)


def _armature(value: Any, field: str, joints: tuple[str, ...]) -> float | tuple[float, ...]:
    values = value if isinstance(value, (list, tuple)) else [value]
    if not values or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0 for v in values
    ):
        raise ConfigError(field, f"must be a number >= 0 or a list of them (one per joint), got {value!r}")
    if len(values) not in (1, len(joints)):
        raise ConfigError(
            field, f"has {len(values)} values: give 1 or {len(joints)} (one per joint: {', '.join(joints)})"
        )
    return float(values[0]) if not isinstance(value, (list, tuple)) else tuple(float(v) for v in values)


#: Keys of a ``[[task]]`` table: a move, or a sinusoid about ``q0``.
MOVE_KEYS = ("q0", "target", "duration", "move_time")
SINE_KEYS = ("q0", "amplitude", "frequency", "phase", "duration")


def _numbers(value: Any, field: str, n: int | None = None) -> np.ndarray:
    """A number or a list of numbers from a TOML value (``n``: how many), else one clear error."""
    values = value if isinstance(value, list) else [value]
    if not values or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        raise ConfigError(field, f"must be {'a list of numbers' if n else 'a number'}, got {value!r}")
    arr = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ConfigError(field, f"must be finite, got {value!r}")
    if n is not None and arr.size != n:
        raise ConfigError(field, f"needs {n} values, got {arr.size}")
    return arr


def _tasks(entries: Any, problem: Problem, path: str) -> tuple[Task, ...]:
    robot = problem.preset.robot
    tasks = []
    if entries is not None and not isinstance(entries, list):
        raise ConfigError(f"{path}: task", "must be [[task]] tables")
    for i, entry in enumerate(entries or []):
        where = f"{path}: task {i + 1}"
        if isinstance(entry, dict):
            keys = SINE_KEYS if "amplitude" in entry else MOVE_KEYS
            bad = [k for k in entry if k not in keys]
            if bad:
                raise ConfigError(f"{where} key '{bad[0]}'", f"unknown (valid: {', '.join(keys)})")
            for key in ("duration", "move_time", "frequency", "phase"):
                if key in entry:
                    _numbers(entry[key], f"{where} {key}")
            for key in ("q0", "target"):
                if key in entry:
                    _numbers(entry[key], f"{where} {key}", robot.n)
        if isinstance(entry, dict) and "amplitude" in entry:  # a sinusoid about q0
            tasks.append(_sinusoid(entry, problem, where))
            continue
        if not isinstance(entry, dict) or "target" not in entry:
            raise ConfigError(
                where,
                "needs a target (and optionally q0, duration, move_time), or amplitude and frequency (a sinusoid)",
            )
        q0 = np.asarray(entry.get("q0", problem.task.q0), dtype=float)
        target = np.asarray(entry["target"], dtype=float)
        for name, values in (("q0", q0), ("target", target)):
            if values.shape != (robot.n,):
                raise ConfigError(f"{path}: task {i + 1} {name}", f"needs {robot.n} values, got {values.size}")
        task = retarget(robot, problem.task, q0, target, entry.get("duration"))
        if "move_time" in entry:
            move = float(entry["move_time"])
            if not 0 < move <= task.duration:
                raise ConfigError(
                    f"{where} move_time", f"{move:g} s must be > 0 and within the duration {task.duration:g} s"
                )
            task = Task(q0, QuinticMove(q0, target, move), task.duration)
        task.check(robot)
        tasks.append(task)
    return tuple(tasks)


def _sinusoid(entry: dict[str, Any], problem: Problem, where: str) -> Task:
    """``q0 + amplitude sin(2 pi frequency t + phase)`` from rest at ``q0`` (phase 0: starts at q0)."""
    robot = problem.preset.robot
    q0 = np.asarray(entry.get("q0", problem.task.q0), dtype=float)
    try:
        reference = Sinusoid(q0, entry["amplitude"], entry.get("frequency", 0.5), entry.get("phase", 0.0))
    except (ValueError, TypeError, ConfigError) as exc:
        raise ConfigError(where, f"is not a valid sinusoid ({exc})") from None
    task = Task(q0=q0, reference=reference, duration=float(entry.get("duration", problem.task.duration)))
    task.check(robot)
    return task


def robust_config_from(args: argparse.Namespace, problem: Problem) -> RobustConfig | None:
    """The :class:`RobustConfig` the options ask for, or ``None`` for a plain (nominal) run.
    A mistake in a value the ``--scenarios`` file gave names the file and its key."""
    from_file: dict[str, str] = {}
    try:
        return _robust_config(args, problem, from_file)
    except ConfigError as exc:
        key = exc.field.lstrip("-").replace("-", "_")
        key = "seed" if key == "scenario_seed" and "seed" in from_file else key
        if key in from_file:
            raise ConfigError(f"{from_file[key]}: key '{key}'", exc.problem) from None
        raise


def _robust_config(args: argparse.Namespace, problem: Problem, from_file: dict[str, str]) -> RobustConfig | None:
    values = {k: option(args, k, SCENARIO_DEFAULTS) for k in SCENARIO_DEFAULTS}
    tasks: tuple[Task, ...] = ()
    models: tuple[ModelVariant, ...] = ()
    if values["scenarios"] is not None:
        data = _file(str(values["scenarios"]))
        for key, value in data.items():  # the command line wins over the file
            if key in values and getattr(args, key, None) is None and key != "scenarios":
                values[key] = value
                from_file[key] = str(values["scenarios"])
        if "seed" in data and getattr(args, "scenario_seed", None) is None:
            values["scenario_seed"] = data["seed"]
            from_file["seed"] = str(values["scenarios"])
        tasks = _tasks(data.get("task"), problem, str(values["scenarios"]))
        models = _models(data.get("model"), str(values["scenarios"]), problem.preset.robot.joint_names)
    ranges = {k: _span(values[k], "--" + k.replace("_", "-")) for k in RANGES}
    if values["scenarios_from"] is not None:
        from pidga.ident.store import scenario_ranges

        for key, span in scenario_ranges(str(values["scenarios_from"]), problem.preset.robot).items():
            if key in ("payload_com", "payload_frame"):
                values[key] = values[key] or span
            elif ranges.get(key) is None:
                ranges[key] = span
    varied = any(r is not None for r in ranges.values())
    samples = values["samples"]
    samples = (8 if varied else 0) if samples is None else parse_int(samples, "--samples")
    aggregate, alpha = str(values["aggregate"]), 0.2
    if aggregate.startswith("cvar:"):
        aggregate, alpha = "cvar", parse_number(aggregate.split(":", 1)[1], "--aggregate")
    if aggregate not in AGGREGATES:
        raise ConfigError("--aggregate", f"must be mean, worst or cvar[:ALPHA], got '{values['aggregate']}'")

    def bound(key: str, auto: bool = False) -> float | str | None:
        value = values[key]
        if value is None:
            return None
        if auto and str(value).strip().lower() == "auto":
            return "auto"
        return parse_number(value, "--" + key.replace("_", "-"))

    seed = parse_int(values["scenario_seed"], "--scenario-seed")
    moves = parse_int(values["moves"], "--moves")
    space = ScenarioSpace(
        tasks=tasks, moves=moves, trajectory=values["trajectory"], payload_frame=values["payload_frame"],
        payload_com=_triple(values["payload_com"], "--payload-com"),
        payload_inertia=_triple(values["payload_inertia"], "--payload-inertia"), models=models,
        samples=samples, seed=seed, **ranges,
    )  # fmt: skip
    constraints = Constraints(
        max_overshoot=bound("max_overshoot"), max_torque=bound("max_torque", True),
        max_velocity=bound("max_velocity", True), max_settling=bound("max_settling"),
        max_ss_error=bound("max_ss_error"),
    )  # fmt: skip
    racing = not _flag(values["every_scenario"], "--every-scenario")
    config = RobustConfig(space, aggregate, alpha, constraints, parse_int(values["holdout"], "--holdout"), racing,
                          str(values["margins_on"]))  # fmt: skip
    if config.holdout and not config.active:
        raise ConfigError("--holdout", "checks gains on fresh scenarios: give scenarios (--payload, --moves, ...)")
    return config if config.active else None


__all__ = ["SCENARIO_DEFAULTS", "add_scenario_options", "parse_list", "robust_config_from"]
