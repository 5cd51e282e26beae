"""``pidga excite``: a trajectory to run on the real arm so its log identifies it.

Writes ``FILE`` as CSV (``t,<joint>...``, positions; what ``--trajectory`` reads) and, beside
it, ``FILE`` with a ``.yaml`` suffix: a ``trajectory_msgs/JointTrajectory`` (joint names;
points with positions, velocities, accelerations and ``time_from_start``) that a ros2
joint_trajectory_controller plays (:mod:`pidga.ident.excite`).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from pidga.cli.identify import add_robot_options, robot_from
from pidga.cli.options import parse_int, parse_number
from pidga.exceptions import ConfigError


def trajectory_yaml(joint_names: tuple[str, ...], t: np.ndarray, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> str:
    """A ``trajectory_msgs/JointTrajectory`` as YAML (names quoted, numbers that round-trip)."""
    import json

    def row(x: np.ndarray) -> str:
        return "[" + ", ".join(repr(float(c)) for c in x) + "]"

    lines = ["# pidga excite: band-limited excitation, from rest at home back to rest at home",
             "joint_names: [" + ", ".join(json.dumps(n) for n in joint_names) + "]", "points:"]  # fmt: skip
    for k in range(t.size):
        sec = int(np.floor(t[k] + 1e-12))
        nanosec = min(int(round((t[k] - sec) * 1e9)), 999_999_999)
        lines += [
            f"  - positions: {row(q[k])}",
            f"    velocities: {row(v[k])}",
            f"    accelerations: {row(a[k])}",
            f"    time_from_start: {{sec: {sec}, nanosec: {nanosec}}}",
        ]
    return "\n".join(lines) + "\n"


#: The most samples a written excitation may have (a 10 s period at 100 Hz has 1000 a period).
MAX_SAMPLES = 1e7


def run(args: argparse.Namespace) -> int:
    from pidga.ident.excite import ExciteConfig, excite
    from pidga.outputs.results import atomic_write_text

    out = Path(args.out)
    if out.suffix.lower() != ".csv":
        raise ConfigError("--out", f"{out}: give a .csv file (the JointTrajectory YAML is written beside it)")
    folder = out.parent if str(out.parent) else Path(".")
    if folder.exists() and not folder.is_dir():
        raise ConfigError("--out", f"{folder} is a file, not a folder to write {out.name} into")
    if folder.is_dir() and not os.access(folder, os.W_OK | os.X_OK):
        raise ConfigError("--out", f"{folder}: permission denied (cannot write {out.name} there)")
    for path in (out, out.with_suffix(".yaml")):
        if path.exists() and not args.force:
            raise ConfigError("--out", f"{path} exists (add --force to overwrite it)")
    config = ExciteConfig(
        period=parse_number(args.period, "--period"),
        harmonics=parse_int(args.harmonics, "--harmonics", 2),
        periods=parse_int(args.periods, "--periods", 1),
        margin=parse_number(args.margin, "--margin"),
        rate=parse_number(args.rate, "--rate"),
        evaluations=parse_int(args.evaluations, "--evaluations", 10),
        seed=parse_int(args.seed, "--seed"),
    )
    samples = config.period * config.periods * config.rate
    if samples > MAX_SAMPLES:
        raise ConfigError("--rate", f"{config.periods} x {config.period:g} s at {config.rate:g} Hz is {samples:.3g} "
                          f"samples, more than {MAX_SAMPLES:.0e}: lower --period, --periods or --rate")  # fmt: skip
    robot = robot_from(args)
    ex = excite(robot, config)
    if not ex.within_limits and not args.force:
        print("pidga: error: the search did not bring the trajectory inside every limit with its margin, so it was "
              "not written (raise --evaluations or --period; --force writes it anyway)", file=sys.stderr)  # fmt: skip
        return 1
    header = ",".join(["t", *robot.joint_names])
    body = "\n".join(",".join(repr(float(x)) for x in (t, *row)) for t, row in zip(ex.t, ex.q, strict=True))
    atomic_write_text(out, header + "\n" + body + "\n")
    atomic_write_text(out.with_suffix(".yaml"), trajectory_yaml(robot.joint_names, ex.t, ex.q, ex.v, ex.a))
    print(f"excitation of {robot.n} joints: {config.periods} x {config.period:g} s, {config.harmonics} harmonics, "
          f"regressor condition number {ex.condition:.3g}")  # fmt: skip
    for j, name in enumerate(robot.joint_names):
        span = f"[{ex.q[:, j].min():.3f}, {ex.q[:, j].max():.3f}]"
        print(f"  {name:<22} range {span}  |v| <= {np.abs(ex.v[:, j]).max():.3f}"
              f"  |a| <= {np.abs(ex.a[:, j]).max():.3f}")  # fmt: skip
    if not ex.within_limits:
        print("pidga: warning: the trajectory leaves a limit's margin; written because of --force", file=sys.stderr)
    print(f"wrote {out} and {out.with_suffix('.yaml')}")
    return 0


def add_parser(sub: Any) -> None:
    p = sub.add_parser("excite", help="write an excitation trajectory to log the real arm for `pidga identify`")
    add_robot_options(p)
    p.add_argument("--out", required=True, help="CSV file to write (and the JointTrajectory YAML beside it)")
    p.add_argument("--period", default="10", help="period of the fundamental [s] (default 10)")
    p.add_argument("--harmonics", default="5", help="harmonics of the Fourier series (default 5)")
    p.add_argument("--periods", default="2", help="periods to run (default 2)")
    p.add_argument("--margin", default="0.1", help="fraction of each limit kept free (default 0.1)")
    p.add_argument("--rate", default="100", help="sample rate of the written trajectory [Hz] (default 100)")
    p.add_argument("--evaluations", default="3000", help="budget of the coefficient search (default 3000)")
    p.add_argument("--seed", default="0", help="seed of the search (default 0)")
    p.add_argument(
        "--force", action="store_true", help="overwrite an existing --out; write a trajectory that leaves the limits"
    )
    p.set_defaults(func=run)
