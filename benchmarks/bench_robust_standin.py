"""Robust gains against plain-URDF gains on a stand-in Panda whose payload lies in the robust range.

Stand-in: erd's Panda URDF + 1.3 kg at the flange, armature 0.1, damping 0.5 and dry friction
0.3 N*m on every joint, run in MuJoCo (:mod:`pidga.deploy.standin`). Each variant is ``pidga
tune --robot panda ARGS`` built by the CLI's own parser (``true``: the same, tuned on the
stand-in's own model); its gains are run on the stand-in in MuJoCo on the nominal task.

Keys (ISE on the stand-in over that of the true-model gains):
  standin_ratio_<name>: one per variant; ``plain`` (no scenarios), ``robust`` (``--payload
      0:2 --samples 4``, every default) and ``robust_every`` (``--margins-on every``, the rule
      before issue 34) by default.

Usage: python benchmarks/bench_robust_standin.py [--json] [--variant NAME=ARGS ...]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from typing import Any

VARIANTS = {
    "plain": "",
    "robust": "--payload 0:2 --samples 4",
    "robust_every": "--payload 0:2 --samples 4 --margins-on every",
}


def standin() -> tuple[Any, Any]:
    """(the problem of ``pidga tune --robot panda``, the stand-in robot)."""
    from pidga.cli import build_parser
    from pidga.cli.options import resolve_problem
    from pidga.deploy.standin import StandIn, standin_robot

    prob = resolve_problem(build_parser().parse_args(["tune", "--robot", "panda"]))
    n = prob.preset.robot.n
    truth = StandIn(armature=(0.1,) * n, damping=(0.5,) * n, friction=(0.3,) * n, payload=1.3)
    return prob, standin_robot(prob.preset.robot, truth)


def tuned(extra: str, real: Any = None) -> dict[str, Any]:
    """``pidga tune --robot panda EXTRA`` (on ``real``'s model when given): gains and figures."""
    import pidga
    from pidga.cli import build_parser
    from pidga.cli.options import resolve_problem
    from pidga.cli.search import tune_config_from

    args = build_parser().parse_args(["tune", "--robot", "panda", *extra.split()])
    prob = resolve_problem(args)
    preset = replace(prob.preset, robot=real) if real is not None else prob.preset
    t0 = time.perf_counter()
    result = pidga.tune(preset, tune_config_from(args, prob), task=prob.task)
    return {"gains": result.best.gains, "seconds": time.perf_counter() - t0, "generations": result.ga.generations,
            "optimizer": result.optimizer, "stop_reason": result.ga.stop_reason}  # fmt: skip


def on_standin(prob: Any, real: Any, gains: Any) -> float:
    from pidga.deploy.mujoco_run import run_mujoco
    from pidga.sim.metrics import compute_metrics

    result, _, _ = run_mujoco(real, gains, prob.task, prob.controller, prob.sim)
    return float(compute_metrics(result).ise.sum())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--variant", action="append", default=[], help="NAME=ARGS (default: plain, robust, robust_every)")
    args = ap.parse_args(argv)
    variants = dict(v.split("=", 1) for v in args.variant) if args.variant else VARIANTS
    prob, real = standin()
    truth = tuned("", real)
    reference = on_standin(prob, real, truth["gains"])
    out: dict[str, Any] = {"standin_ise_true_gains": reference}
    for name, extra in variants.items():
        run = tuned(extra)
        ise = on_standin(prob, real, run["gains"])
        out[f"standin_ratio_{name}"] = ise / reference
        out[f"run_{name}"] = {"args": extra, "ise": ise, **{k: v for k, v in run.items() if k != "gains"},
                              "gains": run["gains"].to_vector()[0].tolist()}  # fmt: skip
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
