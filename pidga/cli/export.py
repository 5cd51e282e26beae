"""``pidga export``: tuned gains in the format of the controller that runs them.

``pidga export --results DIR --format ros2-jtc`` reads a run's ``results.json`` (its gains,
the law they were tuned for, the URDF effort limits); ``--gains`` with the robot and
controller options exports gains given on the command line. The writing itself is the
library's :mod:`pidga.deploy.export`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from pidga.cli.options import PROBLEM_DEFAULTS, parse_gains, resolve_problem
from pidga.cli.problem_options import add_problem_options
from pidga.deploy.export import FILENAME, FORMATS, GainSet, export_gains, gain_set, gain_set_from_results, law_check
from pidga.exceptions import ConfigError
from pidga.outputs.results import atomic_write_text


def write_export(fmt: str, source: GainSet, out: Path, distro: str | None, force: bool, dt: float | None) -> Path:
    """Write one export file (atomically), printing its warnings; returns the path."""
    text, notes = export_gains(fmt, source, distro=distro, force=force, dt=dt)
    for note in notes:
        print(f"pidga: warning: {fmt}: {note}", file=sys.stderr)
    return atomic_write_text(out, text)


def parse_formats(text: str, field: str = "--export") -> list[str]:
    """Comma-separated export formats, each one of :data:`pidga.deploy.export.FORMATS`."""
    names = [t.strip() for t in str(text).split(",") if t.strip()]
    bad = [n for n in names if n not in FORMATS]
    if bad or not names:
        raise ConfigError(field, f"unknown format '{bad[0] if bad else text}' (valid: {', '.join(FORMATS)})")
    return names


def run(args: argparse.Namespace) -> int:
    if args.format is None and args.into is None:
        raise ConfigError("--format", "give the format to write (or --into FILE, an existing file to update)")
    fmt = parse_formats(args.format, "--format") if args.format is not None else ["ros2-jtc"]
    if len(fmt) != 1:
        raise ConfigError("--format", "give one format (pidga tune --export takes several)")
    dt = None
    if args.results is not None:
        # --distro names the keys written; every other robot, task or controller option is the run's.
        given = [k for k in PROBLEM_DEFAULTS if k != "distro" and getattr(args, k, None) is not None]
        if given or args.gains is not None:
            shown = ["--" + k.replace("_", "-") for k in given] + (["--gains"] if args.gains is not None else [])
            raise ConfigError(
                "--results", f"takes the robot, task and controller from the run; drop {', '.join(shown)}"
            )
        source = gain_set_from_results(args.results, args.label)  # its step comes with it
    else:
        if args.gains is None:
            raise ConfigError("--results", "give a run's results (--results DIR) or gains (--gains ...) to export")
        problem = resolve_problem(args)
        source = gain_set(
            problem.preset.robot, parse_gains(args.gains, problem), problem.controller, "given", problem.sim.integrator
        )
        dt = problem.sim.dt
    if args.into is not None:
        return _into(args, source, None if args.format is None else fmt[0], dt)
    text, notes = export_gains(fmt[0], source, distro=args.distro, force=bool(args.force), name=args.name, dt=dt)
    for note in notes:
        print(f"pidga: warning: {note}", file=sys.stderr)
    if args.out is None:
        sys.stdout.write(text)
    else:
        out = Path(args.out)
        if out.is_dir():
            out = out / FILENAME[fmt[0]]
        if out.exists() and not args.force:
            raise ConfigError("--out", f"{out} exists: pass --force to overwrite it (or --into to update it)")
        print(f"wrote {atomic_write_text(out, text)}")
    return 0


def _into(args: argparse.Namespace, source: GainSet, fmt: str | None, dt: float | None) -> int:
    """``--into FILE``: the gains of controller ``--name`` updated in an existing ros2_control
    file, everything else kept (:mod:`pidga.deploy.into`); written back in place, or to --out."""
    from dataclasses import replace

    from pidga.deploy.into import merge_mjcf
    from pidga.deploy.ros2_into import merge_ros2
    from pidga.deploy.splice import user_file_target, write_user_file

    if dt is not None and source.dt is None:
        source = replace(source, dt=dt)
    into = Path(args.into)
    if into.is_dir():
        raise ConfigError("--into", f"{into} is a folder: give the controllers file to update")
    if not into.exists():
        raise ConfigError("--into", f"{into}: no such file")
    if args.out is None:
        user_file_target(into)  # a file pidga may not replace is refused before any work

    def write(text: str) -> Path:
        if args.out is not None:
            return atomic_write_text(Path(args.out), text)
        return write_user_file(into, text)

    if _is_mjcf(into):
        if fmt not in (None, "mjcf"):
            raise ConfigError("--format", f"{args.into} is an MJCF file: --format mjcf, or leave --format out")
        notes = law_check("mjcf", source, source.distro, bool(args.force))
        text, more = merge_mjcf(args.into, source)
        notes += more
        for note in notes:
            print(f"pidga: warning: {note}", file=sys.stderr)
        print(f"wrote {write(text)} (position actuators of {len(source.joint_names)} joints)")
        return 0
    distro = args.distro or source.distro
    text, kind, name, notes = merge_ros2(args.into, source, args.name, distro)
    if fmt is not None and kind != fmt:
        raise ConfigError("--format", f"'{name}' in {args.into} is a {kind} controller, not {fmt}")
    notes = law_check(kind, source, distro, bool(args.force)) + notes  # the file's controller runs the tuned law
    for note in notes:
        print(f"pidga: warning: {note}", file=sys.stderr)
    chosen = "" if args.name else ", the one controller of the file that commands these joints by effort"
    print(f"wrote {write(text)} (gains of '{name}'{chosen}, {len(source.joint_names)} joints)")
    return 0


def _is_mjcf(path: Path) -> bool:
    """An MJCF file: by its suffix, else by its root element ``<mujoco>``."""
    if path.suffix.lower() in (".xml", ".mjcf"):
        return True
    try:
        head = path.read_text(encoding="utf-8", errors="replace")[:2000]
    except OSError:
        return False
    return "<mujoco" in head


def add_parser(sub: Any) -> None:
    p = sub.add_parser("export", help="write gains as a ros2_control YAML, MuJoCo actuators or a Drake snippet")
    e = p.add_argument_group("export")
    e.add_argument("--format", help=f"one of {', '.join(FORMATS)} (with --into: that of the file's controller)")
    e.add_argument(
        "--into",
        help="an existing ros2_control YAML (update the gains of controller --name) or MJCF file (the position "
        "actuators of the tuned joints), in place or into --out, keeping everything else",
    )
    e.add_argument("--results", help="results.json (or its folder) of a tuning run; its law and limits are used")
    e.add_argument("--label", default="tuned", help="which gains of the results: tuned (default) or a baseline's label")
    e.add_argument("--gains", help="or gains Kp1,Ki1,Kd1,... with the robot and controller options below")
    e.add_argument(
        "--name",
        help="controller name in a ROS 2 file (default: its type's name; with --into, the one controller of the file "
        "that commands the tuned joints by effort)",
    )
    e.add_argument(
        "--force", action="store_true", help="write even if the format runs another law than the gains', or over --out"
    )
    e.add_argument("--out", help="file to write (or a folder: the format's file name); default: standard output")
    add_problem_options(p, task=False, sensors=False, threads=False)
    for action in p._actions:
        if action.dest == "distro":
            action.help = "ROS 2 distribution of the keys written (default: the one the gains were tuned for)"
    p.set_defaults(func=run)
