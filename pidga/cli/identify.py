"""``pidga identify``: fit armature, friction and a payload to a log of the real arm.

``pidga identify --robot R --log FILE --out DIR`` reads the log (:mod:`pidga.ident.log`: CSV
of JointState columns or a rosbag2 folder), fits (:mod:`pidga.ident.fit`), prints every
parameter with its standard error and the held-out residuals, and writes ``DIR`` (
``identified.json``, ``robot.urdf``, ``report.html``, ``torque_fit.png``): a robot folder that
``--robot DIR`` and ``--scenarios-from DIR`` read. A log that cannot identify a parameter is
refused (exit 2), naming it. With ``--params auto`` (the default) every candidate model is fit
and the one with the lowest held-out residual kept (:mod:`pidga.ident.select`, a table of all of
them printed); a result whose held-out residual is above 10 % of a joint's effort is not written
(exit 1, the joints named; ``--force`` writes it).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from pidga.cli.options import parse_number
from pidga.exceptions import ConfigError


def robot_from(args: argparse.Namespace) -> Any:
    """The robot of ``--robot`` and ``--joints`` (the paper's arm by default)."""
    from pidga.model.robot import load_robot
    from pidga.tuning.presets import PAPER_URDF

    joints = None if args.joints is None else [j.strip() for j in args.joints.split(",") if j.strip()]
    source = args.robot or "paper"
    from pidga.cli.options import package_dirs

    dirs = package_dirs(getattr(args, "package_dir", None))
    robot = load_robot(str(PAPER_URDF) if source == "paper" else source, joints=joints, package_dirs=dirs)
    for note in robot.warnings:
        print(f"pidga: warning: {note}", file=sys.stderr)
    return robot


def add_robot_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", help="URDF or MJCF file, an example-robot-data name, or 'paper' (default)")
    p.add_argument("--joints", help="comma-separated joints to identify and control; the others are locked")
    p.add_argument("--package-dir", action="append", metavar="DIR", help="a folder where package:// paths resolve")


def run(args: argparse.Namespace) -> int:
    from pidga.ident.fit import IdentConfig, identify
    from pidga.ident.log import read_log
    from pidga.ident.report import write_report
    from pidga.ident.select import refusal, select, weak
    from pidga.ident.store import write_folder

    auto = args.params.strip() == "auto"
    params = ("armature",) if auto else tuple(p.strip() for p in args.params.split(",") if p.strip())
    config = IdentConfig(
        params=params,
        payload_frame=args.payload_frame,
        cutoff=parse_number(args.cutoff, "--cutoff"),
        holdout=parse_number(args.holdout, "--holdout"),
    )
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ConfigError("--out", f"{out} exists and is not a folder")
    robot = robot_from(args)
    log = read_log(args.log, robot.joint_names, args.topic)
    for note in log.notes:
        print(f"pidga: note: {note}", file=sys.stderr)
    model = None
    if auto:
        chosen = select(robot, log, config)
        result = chosen.chosen
        print(candidates_table(chosen))
        model = {
            "chosen": chosen.label,
            "reason": chosen.reason,
            "candidates": [c.as_dict() for c in chosen.candidates],
        }
    else:
        result = identify(robot, log, config)
    print(summary(result))
    loose = weak(result)
    if loose:
        print(f"pidga: warning: the log hardly excites {', '.join(loose)} (standard error above the estimate): "
              "record an excitation (pidga excite) or larger motions of those joints", file=sys.stderr)  # fmt: skip
    why = refusal(result)
    if why and not args.force:
        print(f"pidga: error: {why}; {out} not written (--force writes it anyway)", file=sys.stderr)
        return 1
    if why:
        print(f"pidga: warning: {why}; written because of --force", file=sys.stderr)
    write_folder(out, robot, result, log.source, model)
    write_report(out, result, robot.source, log.source, model)
    print(f"wrote {out}/identified.json, robot.urdf, report.html; use it as --robot {out} (or --scenarios-from {out})")
    return 0


def candidates_table(chosen: Any) -> str:
    """The candidate models and their held-out residuals, the chosen one marked."""
    lines = [f"{'model':<30}{'held-out residual, mean (worst joint)':>40}"]
    for c in chosen.candidates:
        mark = "* " if c.label == chosen.label else "  "
        if c.result is None:
            cell = f"not fit: {c.why}"
            lines.append(f"{mark}{c.label:<28}  {cell}")
            continue
        lines.append(f"{mark}{c.label:<28}{f'{c.score:.2%} ({max(c.shares):.2%})':>40}")
    lines.append(f"chosen: {chosen.label}: {chosen.reason}")
    return "\n".join(lines)


def summary(result: Any) -> str:
    """The fit as a table: per joint each parameter +- its standard error and the residuals."""
    from pidga.ident.fit import JOINT_KINDS

    value = dict(zip(result.names, result.values, strict=True))
    std = dict(zip(result.names, result.std, strict=True))
    kinds = [k for k in JOINT_KINDS if f"{result.joint_names[0]}.{k}" in value]
    head = f"{'joint':<22}" + "".join(f"{k + ' [' + JOINT_KINDS[k] + ']':>26}" for k in kinds)
    lines = [head + f"{'held-out RMS resid [N m]':>26}"]
    for j, name in enumerate(result.joint_names):
        keys = [name + "." + k for k in kinds]
        cells = "".join(
            ("not identified: bound" if key in result.at_zero else f"{value[key]:.4g} +- {std[key]:.2g}").rjust(26)
            for key in keys
        )
        share = result.rms_holdout[j] / max(result.rms_effort[j], 1e-300)
        resid = f"{result.rms_holdout[j]:.3g} ({share:.1%})"
        lines.append(f"{name:<22}{cells}{resid:>26}")
    if result.payload is not None:
        p = result.payload
        com = ", ".join(f"{c:.4g}" for c in p["com"])
        what = "payload" if p["mass"] >= 0 else "taken off (a removed tool or hand)"
        mass = (
            "not identified: bound"
            if "payload.mass" in result.at_zero
            else f"{p['mass']:.4g} +- {p['mass_std']:.2g} kg"
        )
        lines.append(f"{what} on {p['frame']}: {mass} at ({com}) m")
        if "inertia" in p:
            moments = ", ".join(f"{x:.3g}" for x in np.linalg.eigvalsh(np.asarray(p["inertia"], dtype=float)))
            lines.append(f"  its principal moments about its centre of mass: {moments} kg*m^2 (a rigid body)")
    used = result.samples + result.holdout_samples
    cutoff = result.config.cutoff
    lines.append(f"regressor condition number {result.condition:.3g}; of {result.log_samples} logged samples "
                 f"{used} used at {result.rate:.3g} Hz (decimated to 4 per cutoff period, {cutoff:g} Hz; the "
                 f"filter's edges trimmed): {result.samples} fitted, {result.holdout_samples} held out")  # fmt: skip
    if result.rows_left_out:
        rows = result.samples * len(result.joint_names)
        lines.append(f"{result.rows_left_out} of {rows} joint rows left out of the fit: slower than "
                     f"{result.config.slow:g} rad/s, where dry friction sticks")  # fmt: skip
    if result.inertial is not None:
        fit = result.inertial
        factors = [f"{j} {s:.4g} +- {e:.2g}" for j, s, e in zip(fit.bodies, fit.scale, fit.std, strict=True)
                   if j not in fit.kept]  # fmt: skip
        lines.append("mass and inertia factor of the body each joint moves: " + ", ".join(factors))
        if fit.kept:
            lines.append(f"kept at the URDF (their effort is the armature's): {', '.join(fit.kept)}")
    if result.at_zero:
        lines.append("not identified, held at their bound (negative estimate): " + ", ".join(result.at_zero))
    return "\n".join(lines)


def add_parser(sub: Any) -> None:
    p = sub.add_parser("identify", help="fit armature, friction and a payload to a log of the real arm")
    add_robot_options(p)
    p.add_argument("--log", required=True, help="CSV (t,<joint>.position,...,<joint>.effort,...) or a rosbag2 folder")
    p.add_argument("--out", required=True, help="folder to write (identified.json, robot.urdf, report.html)")
    p.add_argument("--topic", help="rosbag2: the sensor_msgs/JointState topic (default: the first)")
    p.add_argument(
        "--params", default="auto",
        help="what to fit: auto (default: each candidate model, the lowest held-out residual kept) or some of "
        "armature, damping, friction, payload (a point mass), rigid (a payload with its inertia), inertial (each "
        "link's mass factor; not with a payload)",
    )  # fmt: skip
    p.add_argument(
        "--force", action="store_true",
        help="write the robot folder even when the held-out residual of a joint is above 10 %% of its effort",
    )  # fmt: skip
    p.add_argument("--payload-frame", help="link the payload is fixed to (default: the last controlled link)")
    p.add_argument("--cutoff", default="10", help="zero-phase low-pass cutoff [Hz] (default 10)")
    p.add_argument(
        "--holdout", default="0.25", help="fraction of the log, at its end, kept out of the fit (default 0.25)"
    )
    p.set_defaults(func=run)
