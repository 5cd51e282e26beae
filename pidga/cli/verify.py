"""``pidga verify``: run the same task with the same gains and law in MuJoCo, and compare.

Exit code 0 when the two engines agree on ISE within ``--tolerance``, the engine's run over four
times the horizon neither grows nor sustains an oscillation and the gains meet the margins
(``--min-phase-margin``, ...); 1 when any of that fails (each reason said); 2 for a user mistake.
With ``--results DIR`` the robot, task and controller options of that run are
used (any given on the command line win) and its tuned gains are checked; with
``--gains-from FILE`` as well, the gains of the deployed file are run, and each one that differs
from the run's is a failure (a hand edit, or the file of another run).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from pidga.cli.options import PROBLEM_DEFAULTS, Problem, parse_gains, parse_number, resolve_problem
from pidga.cli.problem_options import add_problem_options
from pidga.exceptions import ConfigError
from pidga.outputs.results import jsonable, read_results


def options_from_results(args: argparse.Namespace, path: str) -> dict[str, Any]:
    """Fill the robot, task and controller options not given from the run in ``path``;
    returns that ``results.json``."""
    p, data = read_results(path)
    stored = data.get("config")
    if not isinstance(stored, dict):
        raise ConfigError("--results", f"{p} holds no run configuration ('config')")
    if "type" in stored:
        raise ConfigError(
            "--results", f"{p} was written by the library, not the CLI: give the robot and task options too"
        )
    for key in PROBLEM_DEFAULTS:
        value = stored.get(key.replace("_", "-"))
        if getattr(args, key, None) is None and value is not None and value != PROBLEM_DEFAULTS[key]:
            setattr(args, key, value if isinstance(value, bool) else str(value))
    return data


def gains_to_check(args: argparse.Namespace, problem: Problem, data: dict[str, Any] | None) -> tuple[str, Any]:
    """The gains a check runs on: --gains-from, --gains, the run's tuned gains, or the baseline."""
    robot = problem.preset.robot
    if args.gains_from is not None:
        from pidga.deploy.importer import read_gains

        return Path(args.gains_from).name, read_gains(args.gains_from, robot.joint_names, "gains_from")
    if args.gains is not None or data is None:
        label = "given gains" if args.gains is not None else problem.preset.baseline_label
        return label, parse_gains(args.gains, problem)
    from pidga.control.controller import Gains

    vector = data["best"].get("vector") or []
    if len(vector) != 3 * robot.n:
        raise ConfigError("--results", f"has gains for {len(vector) // 3} joints, the robot has {robot.n}")
    return "tuned", Gains.from_vector(vector, robot.n)


def _fmt(x: float | None) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.6g}"


def report(v: Any, label: str, robot: str) -> str:
    """The side-by-side table of a :class:`pidga.deploy.verify.Verification`."""
    from pidga.analysis.verdict import radius_text

    rows = [f"{robot}: {label}, law {v.law}; pidga against {v.engine}"]
    rows.append(f"{'joint':<22} {'metric':<14} {'pidga':>12} {v.engine:>12} {'rel diff':>10}")
    units = {"ise": "rad^2*s", "overshoot": "%", "settling_time": "s", "peak_torque": "N*m"}
    for j, name in enumerate(v.joint_names):
        for key, unit in units.items():
            a, b = v.pidga[key][j], v.other[key][j]
            rel = abs(b - a) / abs(a) if a not in (None, 0) and b is not None else None
            rows.append(f"{name:<22} {key + ' [' + unit + ']':<14} {_fmt(a):>12} {_fmt(b):>12} {_fmt(rel):>10}")
    rows.append(f"{'total':<22} {'ISE':<14} {_fmt(v.pidga['ise_total']):>12} {_fmt(v.other['ise_total']):>12}")
    if v.model_check:
        check = ", ".join(f"{k} {x:.1e}" for k, x in v.model_check.items())
        rows.append(f"models at the start pose (largest relative difference): {check}")
    rows += [f"note: {n}" for n in v.notes]
    if v.growth is not None:
        rows.append(f"over {v.growth['horizon']:g} s in {v.engine}: torque oscillation {v.growth['verdict']}")
    if v.stability is not None:
        s = v.stability
        rows.append(f"pidga's linear analysis: {s['verdict']} (|z|max {radius_text(s['spectral_radius'], 5)})")
    if v.ok:
        rows.append(f"PASS: ISE differs by {100 * v.rel_diff:.3f} % (tolerance {100 * v.tolerance:g} %)")
    else:
        rows += [f"FAIL: {f}" for f in v.failures]
    return "\n".join(rows)


def run(args: argparse.Namespace) -> int:
    from pidga.cli.margin_options import requirements_from
    from pidga.deploy.verify import verify

    data = options_from_results(args, args.results) if args.results is not None else None
    tolerance = None if args.tolerance is None else parse_number(args.tolerance, "--tolerance")
    if tolerance is not None and tolerance < 0:
        raise ConfigError("--tolerance", f"must be >= 0 (a fraction: 0.02 is 2 %), got {tolerance:g}")
    problem = resolve_problem(args)
    label, gains = gains_to_check(args, problem, data)
    result = verify(
        problem.preset.robot,
        gains,
        problem.task,
        problem.controller,
        problem.sim,
        engine=args.engine,
        tolerance=tolerance,
        requirements=requirements_from(args),
        exported=_deployed_file(args, problem),
    )
    edited = deployed_differences(data, gains, problem, args) if data is not None and args.gains_from else []
    scenarios, failed = scenario_checks(data, problem, gains, tolerance) if data is not None else ([], [])
    edited += failed
    if args.json:
        summary = result.as_dict()
        if edited:
            summary["ok"] = False
            summary["failures"] = summary["failures"] + edited
        extra = {"deployed_differences": edited, "scenarios": scenarios}
        print(json.dumps(jsonable({"gains": label, **summary, **extra}), indent=2))
    else:
        text = report(result, label, problem.preset.robot.name)
        if scenarios:
            text += "\n" + "\n".join(scenarios)
        if edited:
            text = text.replace("\nPASS: ", "\nagree: ") + "\n" + "\n".join(f"FAIL: {line}" for line in edited)
        print(text)
    return 0 if result.ok and not edited else 1


def _deployed_file(args: argparse.Namespace, problem: Problem) -> str | None:
    """The deployed file's text when the engine runs it as it is: ``--gains-from drake_pid.py``
    for ``--engine drake``, an MJCF file under the ``mjcf-position`` law in MuJoCo (``None``: the
    file pidga would write)."""
    if args.gains_from is None:
        return None
    name = str(args.gains_from).lower()
    drake = args.engine == "drake" and name.endswith(".py")
    mjcf = args.engine == "mujoco" and problem.controller.law == "mjcf-position" and name.endswith((".xml", ".mjcf"))
    return Path(args.gains_from).read_text(encoding="utf-8") if drake or mjcf else None


def scenario_checks(
    data: dict[str, Any], problem: Problem, gains: Any, tolerance: float | None
) -> tuple[list[str], list[str]]:
    """A robust run's gains in MuJoCo on every other scenario of the run (each model variant
    and task, over the tuned horizon): a line per scenario, and what fails (the engines
    disagree, or a joint leaves its limits). Both empty for a run without scenarios."""
    from pidga.cli.scenario_options import SCENARIO_DEFAULTS, robust_config_from
    from pidga.deploy.verify import verify
    from pidga.tuning.scenarios import draw, variant_robot

    stored = data.get("config") or {}
    values = {k: stored.get(k.replace("_", "-")) for k in SCENARIO_DEFAULTS}
    robust = robust_config_from(argparse.Namespace(**values), problem)
    if robust is None or not robust.space.active:
        return [], []
    robot = problem.preset.robot
    lines, failed = [], []
    for scenario in draw(robot, problem.task, robust.space)[1:]:  # the first is the check above
        model = variant_robot(robot, scenario.variant)
        v = verify(model, gains, scenario.task, problem.controller, problem.sim, tolerance=tolerance,
                   long_horizon=False)  # fmt: skip
        lines.append(f"scenario {scenario.name}: ISE differs by {100 * v.rel_diff:.3f} %")
        failed += [f"scenario {scenario.name}: {f}" for f in v.failures]
    return lines, failed


def deployed_differences(data: dict[str, Any], gains: Any, problem: Problem, args: argparse.Namespace) -> list[str]:
    """Where the deployed file's gains (``--gains-from``) differ from the run's tuned ones, one
    line each (a hand edit, or the file of another run). MJCF files carry no Ki."""
    from pidga.control.controller import Gains

    robot = problem.preset.robot
    tuned = Gains.from_vector(data["best"].get("vector") or [], robot.n)
    mjcf = str(args.gains_from).lower().endswith((".xml", ".mjcf"))
    out = []
    for j, name in enumerate(robot.joint_names):
        for term in ("kp", "ki", "kd"):
            if term == "ki" and mjcf:
                continue
            mine, theirs = float(getattr(tuned, term)[0, j]), float(getattr(gains, term)[0, j])
            if abs(theirs - mine) > 1e-9 * max(abs(mine), 1.0):
                change = f"{100 * (theirs - mine) / mine:+.3g} %" if mine else "from 0"
                out.append(f"the deployed {name} {term} is {theirs:.6g}, the run's {mine:.6g} ({change})")
    if str(args.gains_from).lower().endswith((".yaml", ".yml")):
        out += _deployed_keys(Path(args.gains_from), args)
    return out


def _deployed_keys(path: Path, args: argparse.Namespace) -> list[str]:
    """Where a deployed ros2_control file's other PID keys (clamps, anti-windup, feed-forward,
    wrap-around) differ from what ``pidga export`` writes for the run and its distro, or are
    missing (a missing clamp defaults to 0 on the robot: no integral)."""
    import yaml

    from pidga.deploy.export import extra_terms, gain_set_from_results, pid_terms
    from pidga.deploy.importer import number

    source = gain_set_from_results(args.results)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, RecursionError):
        return []
    out = []
    for name, entry in (data or {}).items():
        params = (entry or {}).get("ros__parameters") if isinstance(entry, dict) else None
        if not isinstance(params, dict) or not isinstance(params.get("gains"), dict):
            continue
        fmt = "ros2-jtc" if "joints" in params else "ros2-pid"
        distro = args.distro or source.distro
        for j, joint in enumerate(source.joint_names):
            have = next((g for k, g in params["gains"].items() if str(k).endswith(joint)), None)
            if not isinstance(have, dict):
                continue
            terms = pid_terms(source, j, distro, fmt) + extra_terms(source, distro, fmt)
            for key, value in [(k, v) for k, v in terms if k not in ("p", "i", "d")]:  # the gains: above
                if key not in have:
                    out.append(f"{name}: {joint} has no {key} (the run's {value!r})")
                    continue
                mine = number(have[key]) if isinstance(value, float) else have[key]
                same = math.isclose(mine, value) if isinstance(value, float) and mine is not None else mine == value
                if not same:
                    out.append(f"{name}: {joint}'s {key} is {have[key]!r}, the run's {value!r}")
    return out


def add_gain_source_options(g: Any) -> None:
    """Where the gains to check come from (read by :func:`gains_to_check`), and ``--json``."""
    g.add_argument("--results", help="results.json (or its folder) of a run: its robot, task, law and tuned gains")
    g.add_argument("--gains", help="gains Kp1,Ki1,Kd1,... (default: the run's tuned gains, else the baseline)")
    g.add_argument("--gains-from", help="gains from a ros2_control YAML or MJCF file, matched by joint name")
    g.add_argument("--json", action="store_true", help="print one JSON object")


def add_parser(sub: Any) -> None:
    p = sub.add_parser("verify", help="check gains in a second physics engine (MuJoCo, pidga[verify])")
    g = p.add_argument_group("verification")
    g.add_argument(
        "--engine",
        default="mujoco",
        choices=("mujoco", "drake"),
        help="the second engine: mujoco (default), or drake, which runs the Drake export (--gains-from "
        "drake_pid.py, else the file pidga writes for the gains) on a Drake plant",
    )
    g.add_argument(
        "--tolerance", help="pass when the ISEs differ by at most this fraction (default 0.001 under RK4, 0.02 Euler)"
    )
    add_gain_source_options(g)
    from pidga.cli.margin_options import add_margin_options

    add_margin_options(p)
    add_problem_options(p, sensors=False, threads=False)
    p.set_defaults(func=run)
