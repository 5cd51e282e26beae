"""``pidga view``: watch gains move the robot in Meshcat, or export an HTML replay."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from pidga.cli.options import Problem, parse_gains, parse_int, parse_number, resolve_problem
from pidga.cli.problem_options import add_problem_options
from pidga.control.controller import Gains
from pidga.exceptions import ConfigError
from pidga.sim.simulate import simulate


def parse_port(text: str) -> int:
    """A TCP port, 1-65535."""
    port = parse_int(text, "--port", 1)
    if port > 65535:
        raise ConfigError("--port", f"must be in 1-65535, got {port}")
    return port


def check_html_path(path: str, field: str = "--html") -> Path:
    """An HTML output file that can be written, checked before any work is done."""
    from pidga.tuning.run import check_out_dir

    p = Path(path)
    if p.is_dir() or str(path).endswith(("/", "\\")):
        raise ConfigError(field, f"{p} is a folder; give a file name such as replay.html")
    check_out_dir(p.parent if str(p.parent) else ".", field)
    return p


def gains_from_results(path: str, problem: Problem) -> Gains:
    """The tuned gains of a ``results.json`` written by ``pidga tune --out``."""
    from pidga.outputs.results import read_results

    p, data = read_results(path)
    vector = data["best"].get("vector") if isinstance(data["best"], dict) else None
    if not isinstance(vector, list):
        raise ConfigError("--results", f"{p}: not a pidga results.json (needs best.vector)")
    n = problem.preset.robot.n
    if len(vector) != 3 * n:
        raise ConfigError("--results", f"{p}: has gains for {len(vector) // 3} joints, the robot has {n}")
    return Gains.from_vector(vector, n)


def show(
    args: argparse.Namespace, problem: Problem, labelled: list[tuple[str, Gains]], html: str | None, serve_live: bool
) -> list[Path]:
    """Simulate the labelled gain sets and show them (live server) or export them (HTML)."""
    from pidga.outputs.viewer import Rollout, ViewConfig, export_html, serve

    robot = problem.preset.robot
    gains = Gains.stack([g for _, g in labelled])
    result = simulate(robot, gains, problem.task, problem.controller, problem.sim)
    rollouts = [Rollout(label, result, i) for i, (label, _) in enumerate(labelled)]
    target = np.asarray(problem.task.reference.target)  # type: ignore[attr-defined]
    scale = parse_number(getattr(args, "time_scale", None) or "1", "--time-scale")
    if scale <= 0:
        raise ConfigError("--time-scale", f"must be > 0, got {scale}")
    view = ViewConfig(
        time_scale=scale,
        geometry=getattr(args, "geometry", None) or "auto",
        layout="overlay" if getattr(args, "overlay", None) else "side",
    )
    written: list[Path] = []
    if html:
        written.append(export_html(html, robot, rollouts, target, view))
        print(f"wrote {written[-1]}")
    if serve_live:
        port = getattr(args, "port", None)

        def ready(url: str) -> None:
            where = "overlaid, the first solid" if view.layout == "overlay" else "left to right"
            names = ", ".join(label for label, _ in labelled)
            print(f"meshcat: {url}  ({names}, {where}; labelled in the scene; Ctrl-C to stop)", flush=True)

        serve(
            robot,
            rollouts,
            target,
            view,
            port=None if port is None else parse_port(port),
            on_ready=ready,
            host=str(getattr(args, "host", None) or "127.0.0.1"),
        )
    return written


def add_view_options(p: argparse.ArgumentParser, standalone: bool) -> None:
    v = p.add_argument_group("viewer")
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
        "--overlay", action="store_true", default=None, help="draw the robots at one place, the others as ghosts"
    )
    v.add_argument(
        "--geometry", choices=("auto", "visual", "collision"), help="which URDF geometry to draw (default auto)"
    )
    v.add_argument("--port", help="web port of the Meshcat server (default: first free from 7000)")
    v.add_argument(
        "--host",
        help="interface the viewer's web page listens on (default 127.0.0.1; 0.0.0.0 shares it; "
        "its command port stays on 127.0.0.1)",
    )


def run(args: argparse.Namespace) -> int:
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
    if args.html:
        check_html_path(args.html)
    from pidga.cli.scenario_options import robust_config_from

    robust = robust_config_from(args, problem)
    if robust is not None:
        return show_spread(args, problem, robust, labelled[0])
    show(args, problem, labelled, args.html, serve_live=not args.html)
    return 0


def show_spread(args: argparse.Namespace, problem: Problem, robust: Any, labelled: tuple[str, Gains]) -> int:
    """One gain set on the nominal scenario beside its worst scenario (highest cost)."""
    from pidga.outputs.viewer import Rollout, ViewConfig, export_html
    from pidga.tuning.objective import Objective
    from pidga.tuning.robust import scenario_table
    from pidga.tuning.scenarios import draw, variant_robot

    label, gains = labelled
    scenarios = draw(problem.preset.robot, problem.task, robust.space)
    table = scenario_table(
        problem.preset.robot, scenarios, robust, problem.controller, problem.sim, Objective(), [labelled]
    )
    costs = [row["cost"] for row in table["per_scenario"][label]]
    worst = max(range(len(costs)), key=costs.__getitem__)
    print(
        f"{label}: nominal cost {costs[0]:.4g}; worst of {len(costs)} scenarios {costs[worst]:.4g}"
        f" ({scenarios[worst].name})"
    )
    rollouts = []
    for name, s in (("nominal", scenarios[0]), (f"worst: {scenarios[worst].name}", scenarios[worst])):
        res = simulate(variant_robot(problem.preset.robot, s.variant), gains, s.task, problem.controller, problem.sim)
        rollouts.append(Rollout(name, res))
    view = ViewConfig(geometry=getattr(args, "geometry", None) or "auto")
    target = getattr(problem.task.reference, "target", None)
    if args.html:
        print(f"wrote {export_html(args.html, problem.preset.robot, rollouts, target, view)}")
        return 0
    from pidga.outputs.viewer import serve

    serve(problem.preset.robot, rollouts, target, view, on_ready=lambda url: print(f"meshcat: {url}", flush=True))
    return 0


def add_parser(sub: Any) -> None:
    p = sub.add_parser("view", help="watch gains move the robot in Meshcat, or export an HTML replay")
    add_problem_options(p)
    add_view_options(p, standalone=True)
    from pidga.cli.scenario_options import add_scenario_options

    add_scenario_options(p, tune=False)
    p.set_defaults(func=run)
