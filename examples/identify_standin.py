"""Identify a stand-in real robot from its own log, then tune on what was identified.

The stand-in (:mod:`pidga.deploy.standin`) is the UR5 (or the Panda) of example-robot-data as
it may really be: armature, joint damping and dry friction on every joint and a payload off the
flange axis, none of which the URDF pidga is given holds. It runs in MuJoCo (dry friction as MuJoCo's
frictionloss). This script

1. writes pidga's excitation trajectory (``pidga excite``),
2. drives the stand-in along it under a PID at 1 kHz and logs it (encoder quantization, effort
   noise) as CSV,
3. identifies it (``pidga identify``) and prints the estimates against the truth, per joint,
4. tunes three gain sets with the same budget and seed: on the plain URDF, on the identified
   model, on the stand-in's true model; and runs each in the stand-in (MuJoCo) on the UR5's
   default task, printing the ISE there.

Run:  python examples/identify_standin.py [--robot ur5|panda] [--generations N] [--out standin_out]
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np

import pidga
from pidga.deploy.mujoco_run import run_mujoco
from pidga.deploy.standin import StandIn, record, standin_robot
from pidga.ident.excite import ExciteConfig, excite
from pidga.ident.fit import identify
from pidga.ident.log import read_log, write_csv
from pidga.ident.store import write_folder

#: What the stand-ins really are. The Panda's armature and damping are MuJoCo Menagerie's
#: (0.1 kg m^2 and 1 N m s/rad on every joint); its dry friction and payload are made up.
TRUTHS = {
    "ur5": StandIn(
        armature=(0.30, 0.30, 0.15, 0.04, 0.04, 0.04),
        damping=(4.0, 4.0, 2.0, 0.8, 0.8, 0.8),
        friction=(2.0, 2.0, 1.5, 0.5, 0.5, 0.5),
        payload=1.5,
        payload_com=(0.0, 0.03, 0.05),
    ),
    "panda": StandIn(
        armature=(0.1,) * 7,
        damping=(1.0,) * 7,
        friction=(0.5, 0.5, 0.5, 0.5, 0.2, 0.2, 0.2),
        payload=1.0,
        payload_com=(0.0, 0.0, 0.08),
    ),
}


def tuned(robot: pidga.Robot, generations: int | None, seed: int) -> tuple[pidga.Gains, pidga.Task, pidga.Preset]:
    preset = pidga.robot_preset(robot)
    ga = pidga.GAConfig() if generations is None else pidga.GAConfig(max_generations=generations)
    config = pidga.TuneConfig(
        lower=preset.lower, upper=preset.upper, ga=ga, optimizer=None,  # the GA: the figures in docs/
        sim=pidga.SimConfig(dt=preset.dt), seed=seed,
    )  # fmt: skip
    result = pidga.tune(preset, config)
    return result.gains, preset.task, preset


def main() -> None:
    warnings.simplefilter("ignore", pidga.PidgaWarning)
    p = argparse.ArgumentParser()
    p.add_argument("--robot", choices=sorted(TRUTHS), default="ur5")
    p.add_argument("--generations", type=int, default=None, help="default: the GA's own stopping rule")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="standin_out")
    args = p.parse_args()
    out = Path(args.out)
    out.mkdir(exist_ok=True)
    TRUTH = TRUTHS[args.robot]
    urdf = pidga.load_robot(args.robot)
    truth = standin_robot(urdf, TRUTH)

    t0 = time.perf_counter()
    ex = excite(urdf, ExciteConfig())
    print(f"excitation: condition number {ex.condition:.3g}, within limits {ex.within_limits} "
          f"({time.perf_counter() - t0:.1f} s)")  # fmt: skip
    drive = pidga.default_gains(truth, bandwidth=30.0)
    log = record(truth, ex.t, ex.q, ex.v, drive)
    write_csv(log, out / "log.csv")
    result = identify(urdf, read_log(out / "log.csv", urdf.joint_names))
    write_folder(out / "identified", urdf, result, str(out / "log.csv"))
    print(f"{'joint':<22}{'armature':>22}{'damping':>22}{'friction':>22}")
    for j, name in enumerate(urdf.joint_names):
        cells = ""
        for kind in ("armature", "damping", "friction"):
            est, true = getattr(result, kind)[j], getattr(TRUTH, kind)[j]
            cells += f"{est:>9.4g} ({100 * (est - true) / true:+5.1f} %)".rjust(22)
        print(f"{name:<22}{cells}")
    mass = float(result.payload["mass"])  # type: ignore[index]
    print(f"payload {mass:.4g} kg ({100 * (mass - TRUTH.payload) / TRUTH.payload:+.1f} %), "
          f"com {np.round(result.payload['com'], 4)} (true {TRUTH.payload_com})")  # type: ignore[index]  # fmt: skip

    identified = pidga.load_robot(out / "identified")
    rows = []
    for label, model in (("plain URDF", urdf), ("identified", identified), ("true model", truth)):
        t0 = time.perf_counter()
        gains, task, preset = tuned(model, args.generations, args.seed)
        pidga_ise = float(
            pidga.simulate(model, gains, task, config=pidga.SimConfig(dt=preset.dt)).integrals["ise"].sum()
        )
        res, _, _ = run_mujoco(truth, gains, task, pidga.PIDConfig(), pidga.SimConfig(dt=preset.dt))
        ise = float("inf") if res.diverged[0] else float(res.integrals["ise"].sum())
        rows.append((label, pidga_ise, ise, time.perf_counter() - t0))
    print(f"{'tuned on':<12}{'ISE predicted':>16}{'ISE in the stand-in':>22}{'tune s':>9}")
    for label, predicted, ise, secs in rows:
        print(f"{label:<12}{predicted:>16.4g}{ise:>22.4g}{secs:>9.1f}")
    ratio = rows[1][2] / rows[2][2]
    print(
        f"identified / true-model ISE in the stand-in: {ratio:.3f}; "
        f"plain URDF / true model: {rows[0][2] / rows[2][2]:.3g}"
    )


if __name__ == "__main__":
    main()
