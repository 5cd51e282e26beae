"""Stand-in logs with known truth, for identification tests: several arms, pidga's excitation
and foreign motions (small multi-sines, point-to-point moves), a removed hand, a payload, dry
friction, each recorded in MuJoCo (:mod:`pidga.deploy.standin`)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

import pidga
from pidga.deploy.standin import StandIn, record, standin_robot
from pidga.ident.log import JointLog
from pidga.sim.reference import QuinticMove


@dataclass(frozen=True)
class Case:
    name: str
    robot: str
    truth: StandIn
    motion: str  # "multisine", "moves" or "excite"
    seconds: float = 12.0
    seed: int = 0


def multisine(robot: pidga.Robot, seconds: float, seed: int, dt: float = 1e-3) -> tuple[np.ndarray, ...]:
    """Small multi-sines about the home pose (0.05-0.15 rad, 0.1-0.6 Hz), as a user logs them."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds + 0.5 * dt, dt)
    q = np.tile(robot.home, (t.size, 1)).astype(float)
    v = np.zeros_like(q)
    ramp = np.minimum(t / 1.0, 1.0)[:, None]  # from rest
    for j in range(robot.n):
        for _ in range(3):
            amp, f, ph = rng.uniform(0.05, 0.15) / 3 * 2, rng.uniform(0.1, 0.6), rng.uniform(0, 2 * np.pi)
            q[:, j] += amp * (np.sin(2 * np.pi * f * t + ph) - np.sin(ph)) * ramp[:, 0]
            v[:, j] += amp * 2 * np.pi * f * np.cos(2 * np.pi * f * t + ph) * ramp[:, 0]
    return t, q, v


def moves(robot: pidga.Robot, seconds: float, seed: int, dt: float = 1e-3) -> tuple[np.ndarray, ...]:
    """Point-to-point quintic moves of 0.2-0.5 rad per joint, one every 1.5 s, back and forth."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds + 0.5 * dt, dt)
    q, v = np.zeros((t.size, robot.n)), np.zeros((t.size, robot.n))
    start = robot.home.astype(float)
    for k, t0 in enumerate(np.arange(0.0, seconds, 1.5)):
        target = robot.clip_to_limits(robot.home + (-1) ** k * rng.uniform(0.2, 0.5, robot.n))
        move = QuinticMove(start, target, 1.0, t0)
        sel = t >= t0
        qq, vv = move.sample(t[sel])
        q[sel], v[sel] = qq, vv
        start = target
    return t, q, v


def make_log(case: Case) -> tuple[pidga.Robot, pidga.Robot, JointLog]:
    """(the URDF robot pidga is told, the stand-in, its log)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", pidga.PidgaWarning)
        urdf = pidga.load_robot(case.robot)
        truth = standin_robot(urdf, case.truth)
        if case.motion == "excite":
            from pidga.ident.excite import ExciteConfig, excite

            ex = excite(urdf, ExciteConfig(evaluations=300, seed=case.seed))
            t, q, v = ex.t, ex.q, ex.v
        else:
            t, q, v = (multisine if case.motion == "multisine" else moves)(urdf, case.seconds, case.seed)
        log = record(truth, t, q, v, pidga.default_gains(truth, bandwidth=30.0), seed=case.seed)
    return urdf, truth, log


def _uniform(n: int, value: float) -> tuple[float, ...]:
    return (value,) * n


CASES = (
    Case("panda-no-hand-multisine", "panda",
         StandIn(_uniform(7, 0.1), _uniform(7, 1.0), _uniform(7, 0.0), removed=("panda_hand",)), "multisine"),
    Case("ur5-payload-moves", "ur5",
         StandIn((0.3, 0.3, 0.15, 0.04, 0.04, 0.04), (4.0, 4.0, 2.0, 0.8, 0.8, 0.8), _uniform(6, 0.0),
                 payload=1.5, payload_com=(0.0, 0.03, 0.05)), "moves", seed=1),
    Case("ur5-friction-excite", "ur5",
         StandIn((0.3, 0.3, 0.15, 0.04, 0.04, 0.04), (4.0, 4.0, 2.0, 0.8, 0.8, 0.8), (2.0, 2.0, 1.5, 0.5, 0.5, 0.5),
                 payload=1.5, payload_com=(0.0, 0.03, 0.05)), "excite", seed=2),
    Case("ur5-tool-excite", "ur5",
         StandIn((0.3, 0.3, 0.15, 0.04, 0.04, 0.04), (4.0, 4.0, 2.0, 0.8, 0.8, 0.8), _uniform(6, 0.0),
                 payload=3.0, payload_com=(0.0, 0.0, 0.08), payload_inertia=(0.03, 0.03, 0.004)), "excite", seed=4),
    Case("panda-multisine", "panda", StandIn(_uniform(7, 0.1), _uniform(7, 1.0), _uniform(7, 0.0)), "multisine",
         seed=3),
)  # fmt: skip


def coverage(result, case: Case, robot: pidga.Robot) -> list[float]:
    """|estimate - truth| / reported standard error of every identified joint parameter (and
    the payload mass), ``inf`` where none is reported; parameters held at a bound are left out."""
    out = []
    value = dict(zip(result.names, result.values, strict=True))
    std = dict(zip(result.names, result.std, strict=True))
    for kind in ("armature", "damping", "friction"):
        for j, name in enumerate(robot.joint_names):
            key = f"{name}.{kind}"
            if key not in value or key in result.at_zero:
                continue
            truth = getattr(case.truth, kind)[j]
            out.append(abs(value[key] - truth) / std[key] if std[key] > 0 else np.inf)
    if "payload.mass" in value and "payload.mass" not in result.at_zero:
        out.append(abs(value["payload.mass"] - case.truth.payload) / max(std["payload.mass"], 1e-300))
    return out
