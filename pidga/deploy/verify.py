"""Check pidga's simulation in a second, independent physics engine (MuJoCo or Drake).

The same URDF is loaded into the engine, the same task is run with the same gains and control
law, and the metrics of both runs are set side by side. MuJoCo (:mod:`pidga.deploy.mujoco_run`)
computes its own dynamics from the URDF's inertias (its own parser, recursive algorithms and
integrator); the controller is MuJoCo's own ``<position>`` actuators under the
``"mjcf-position"`` law, pidga's continuous PID at every RK4 stage under the ``"paper"`` law
with RK4 (:mod:`pidga.deploy.mujoco_stages`), else pidga's controller once per control period.
Drake (:mod:`pidga.deploy.drake_run`) runs the exported Drake file itself. Where the engines'
defaults differ, they are set to pidga's physics and the output says so
(:attr:`Verification.notes`). Beyond the ISE, a verification FAILs on a growing or sustained
oscillation over a longer horizon, on a missed margin and on a joint leaving its limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from pidga.analysis.growth import encoder_count, growth_of, long_task, move_end
from pidga.analysis.stability import Requirements, analyze
from pidga.control.controller import Gains, PIDConfig
from pidga.deploy import mujoco_stages as stages
from pidga.deploy.mujoco_run import run_mujoco
from pidga.exceptions import ConfigError
from pidga.model.robot import Robot
from pidga.sim.config import SimConfig
from pidga.sim.metrics import Metrics, compute_metrics
from pidga.sim.result import SimResult
from pidga.sim.simulate import simulate
from pidga.sim.task import Task

ENGINES = ("mujoco", "drake")
#: Default pass/fail tolerance on the relative ISE difference: under RK4 the two engines run the
#: same discrete loop (agreement to round-off on the paper's arm and the UR5), so 0.1 %; under
#: semi-implicit Euler pidga's staggered first half step differs from MuJoCo's full one (a
#: first-order difference, about 0.3 % at 1 ms), so 2 %.
TOLERANCE = {"rk4": 1e-3, "euler": 0.02}
DEFAULT_TOLERANCE = TOLERANCE["euler"]
#: Metrics compared per joint.
COMPARED = ("ise", "overshoot", "settling_time", "peak_torque")


@dataclass(frozen=True)
class Verification:
    """pidga's run and the engine's, side by side.

    Attributes:
        engine: The second engine (``"mujoco"``).
        law: The control law both ran.
        joint_names: The controlled joints.
        pidga, other: Per joint metrics ``{metric: [value per joint]}`` and ``"ise_total"``.
        rel_diff: ``|other - pidga| / |pidga|`` of the total ISE.
        tolerance: The pass/fail bound on ``rel_diff``.
        model_check: Largest relative difference of the mass matrix and of gravity between
            the two models at the start pose (equal models give about 1e-15).
        notes: How the engine was set to pidga's physics, and what still differs.
        pidga_result, engine_result: Both runs' trajectories (for plots).
        growth: The engine's run over :data:`pidga.analysis.growth.HORIZON_FACTOR` times the
            horizon, checked for a growing or sustained oscillation (JSON-ready), or ``None``.
        stability: pidga's linear analysis of the gains (poles, margins) against
            ``requirements`` (JSON-ready), or ``None``.
        outside: Each joint that leaves its URDF position limits in the engine's run (the
            tuned horizon and the long one), one line each: on the robot it would hit a stop.
    """

    engine: str
    law: str
    joint_names: tuple[str, ...]
    pidga: dict[str, Any]
    other: dict[str, Any]
    rel_diff: float
    tolerance: float
    model_check: dict[str, float]
    notes: tuple[str, ...]
    pidga_result: SimResult
    engine_result: SimResult
    growth: dict[str, Any] | None = None
    stability: dict[str, Any] | None = None
    outside: tuple[str, ...] = ()

    @property
    def agree(self) -> bool:
        """Both runs agree on ISE within the tolerance."""
        return math.isfinite(self.rel_diff) and self.rel_diff <= self.tolerance

    @property
    def ok(self) -> bool:
        """The engines agree, the engine's long run does not grow or sustain an oscillation, and
        the gains meet the margins asked for."""
        grows = self.growth is not None and self.growth["verdict"] != "ok"
        marginal = self.stability is not None and self.stability["verdict"] != "ok"
        return self.agree and not grows and not marginal and not self.outside

    @property
    def failures(self) -> list[str]:
        """Why it fails, one line each (empty when ``ok``)."""
        out = []
        if not self.agree:
            out.append(f"ISE differs by {100 * self.rel_diff:.3f} % (tolerance {100 * self.tolerance:g} %)")
        if self.growth is not None and self.growth["verdict"] != "ok":
            g = self.growth
            what = "diverged" if g["diverged"] else ("grows" if g["verdict"] == "unstable" else "is sustained")
            out.append(f"over {g['horizon']:g} s in {self.engine} the torque oscillation {what}"
                       + (f" ({', '.join(g['failing'])})" if g["failing"] else ""))  # fmt: skip
        if self.stability is not None and self.stability["verdict"] != "ok":
            out += [f"margins: {f}" for f in self.stability["failures"]]
        return out + list(self.outside)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary (``pidga_ise``, ``engine_ise``, ``rel_diff``, ``ok``, per joint)."""
        return {
            "engine": self.engine,
            "law": self.law,
            "pidga_ise": self.pidga["ise_total"],
            "engine_ise": self.other["ise_total"],
            "rel_diff": self.rel_diff,
            "tolerance": self.tolerance,
            "ok": self.ok,
            "agree": self.agree,
            "failures": self.failures,
            "growth": self.growth,
            "stability": self.stability,
            "outside_limits": list(self.outside),
            "joints": {
                name: {key: {"pidga": self.pidga[key][j], "engine": self.other[key][j]} for key in COMPARED}
                for j, name in enumerate(self.joint_names)
            },
            "model_check": self.model_check,
            "notes": list(self.notes),
        }


def verify(
    robot: Robot,
    gains: Gains,
    task: Task,
    controller: PIDConfig | None = None,
    sim: SimConfig | None = None,
    *,
    engine: str = "mujoco",
    tolerance: float | None = None,
    requirements: Requirements | None = None,
    long_horizon: bool = True,
    exported: str | None = None,
) -> Verification:
    """Run one gain set in pidga and in ``engine`` and compare (``tolerance``: the pass/fail
    bound on the relative ISE difference, default :data:`TOLERANCE` of the integrator).

    ``exported``: the deployed file's text, run as it is. With ``engine="drake"`` a
    ``drake_pid.py`` on a Drake plant (:func:`pidga.deploy.drake_run.run_exported`; default: the
    one ``pidga export --format drake`` writes for these gains); under the ``"mjcf-position"``
    law in MuJoCo, an MJCF file whose actuators on the controlled joints are used as written.

    Raises:
        ConfigError: More than one gain set, an unknown engine, or options the check does not
            cover (sensor and actuator models, gravity feed-forward).
        PidgaError: MuJoCo is not installed.
    """
    controller = controller or PIDConfig()
    sim = sim or SimConfig()
    tolerance = TOLERANCE.get(sim.integrator, DEFAULT_TOLERANCE) if tolerance is None else float(tolerance)
    if engine not in ENGINES:
        raise ConfigError("engine", f"must be one of {', '.join(ENGINES)}, got '{engine}'")
    if gains.batch != 1:
        raise ConfigError("gains", f"verify checks one gain set at a time, got {gains.batch}")
    if not (controller.sensors.ideal and controller.actuator.ideal):
        raise ConfigError("sensors", "verify compares the plants: run it with ideal sensors and actuator")
    if controller.gravity_feedforward:
        raise ConfigError("gravity_feedforward", "verify does not cover gravity feed-forward (MuJoCo has no RNEA term)")
    if engine == "drake":
        return _verify_drake(robot, gains, task, controller, sim, tolerance, requirements, long_horizon, exported)
    notes: list[str] = []
    if (
        sim.integrator == "rk4"
        and controller.law != "mjcf-position"
        and controller.control_period is None
        and not stages.supports(controller, sim.integrator)
    ):
        controller = replace(controller, control_period=sim.dt)
        notes.append("RK4: MuJoCo holds the torque over a step, so pidga's controller ran sampled once per step")
    ours = simulate(robot, gains, task, controller, replace(sim, record=True))
    theirs, model_check, more = run_mujoco(robot, gains, task, controller, sim, exported)
    notes += more
    a, b = _summary(compute_metrics(ours), ours), _summary(compute_metrics(theirs), theirs)
    rel = abs(b["ise_total"] - a["ise_total"]) / abs(a["ise_total"]) if a["ise_total"] else math.inf
    growth = stability = None
    if long_horizon and move_end(task) is not None:
        # The same gains in the engine for longer: a loop on its stability boundary settles
        # over the tuned horizon and then grows.
        longer, _, _ = run_mujoco(robot, gains, long_task(task), controller, sim, exported)
        assert longer.tau is not None
        grown = growth_of(longer.t, longer.tau[0], move_end(task) or 0.0, "gains", robot.joint_names,
                          bool(longer.diverged[0]), _q(longer), encoder_count(robot, controller))  # fmt: skip
        growth = grown.as_dict(robot.joint_names)
        outside = _outside(robot, longer, engine)
    else:
        outside = _outside(robot, theirs, engine)
    if long_horizon:
        stability = analyze(robot, gains, task, controller, sim, requirements, label="gains").as_dict()
    return Verification(
        engine, controller.law, robot.joint_names, a, b, rel, tolerance, model_check, tuple(notes), ours, theirs,
        growth, stability, tuple(outside),
    )  # fmt: skip


def _verify_drake(
    robot: Robot,
    gains: Gains,
    task: Task,
    controller: PIDConfig,
    sim: SimConfig,
    tolerance: float,
    requirements: Requirements | None,
    long_horizon: bool,
    exported: str | None,
) -> Verification:
    """:func:`verify` against the exported Drake file on a Drake plant."""
    from pidga.deploy.drake_run import run_exported
    from pidga.deploy.export import export_gains, gain_set

    if exported is None:
        exported, _ = export_gains("drake", gain_set(robot, gains, controller, integrator=sim.integrator))
    notes = [
        "Drake runs the exported file: its PidController and Saturation on a continuous MultibodyPlant "
        "of the URDF (geometry dropped), fixed-step fifth-order Runge-Kutta at pidga's step (pydrake has no RK4)"
    ]
    if sim.integrator != "rk4":
        notes.append("pidga ran semi-implicit Euler: expect a first-order difference (0.3 % on the paper arm at 1 ms)")
    ours = simulate(robot, gains, task, controller, replace(sim, record=True))
    theirs = run_exported(robot, exported, task, sim.dt)
    a, b = _summary(compute_metrics(ours), ours), _summary(compute_metrics(theirs), theirs)
    rel = abs(b["ise_total"] - a["ise_total"]) / abs(a["ise_total"]) if a["ise_total"] else math.inf
    growth = stability = None
    outside = _outside(robot, theirs, "drake")
    if long_horizon and move_end(task) is not None:
        longer = run_exported(robot, exported, long_task(task), sim.dt)
        assert longer.tau is not None
        count = encoder_count(robot, controller)
        grown = growth_of(longer.t, longer.tau[0], move_end(task) or 0.0, "gains", robot.joint_names, False,
                          _q(longer), count)  # fmt: skip
        growth = grown.as_dict(robot.joint_names)
        outside = _outside(robot, longer, "drake")
    if long_horizon:
        stability = analyze(robot, gains, task, controller, sim, requirements, label="gains").as_dict()
    return Verification(
        "drake", controller.law, robot.joint_names, a, b, rel, tolerance, {}, tuple(notes), ours, theirs,
        growth, stability, tuple(outside),
    )  # fmt: skip


def _q(run: SimResult) -> np.ndarray | None:
    """The first gain set's recorded positions ``(T, n)``, for the chatter rule of the growth check."""
    return None if run.q is None else np.asarray(run.q[0])


def _outside(robot: Robot, run: SimResult, engine: str) -> list[str]:
    """The joints of ``run`` past their URDF position limits, one line each."""
    out = []
    assert run.q is not None
    q = run.q[0]
    for j, name in enumerate(robot.joint_names):
        lo, hi = float(robot.lower[j]), float(robot.upper[j])
        below = np.flatnonzero(q[:, j] < lo - 1e-9) if math.isfinite(lo) else np.zeros(0, int)
        above = np.flatnonzero(q[:, j] > hi + 1e-9) if math.isfinite(hi) else np.zeros(0, int)
        hits = np.union1d(below, above)
        if hits.size:
            k = int(hits[0])
            out.append(f"{name} leaves its limits [{lo:.4g}, {hi:.4g}] in {engine}: {q[k, j]:.4g} at {run.t[k]:.3g} s")
    return out


def _summary(m: Metrics, result: SimResult) -> dict[str, Any]:
    def clean(values: np.ndarray | None) -> list[float | None]:
        if values is None:
            return [None] * len(m.joint_names)
        return [float(x) if math.isfinite(float(x)) else None for x in values[0]]

    out: dict[str, Any] = {key: clean(getattr(m, key)) for key in COMPARED}
    out["ise_total"] = float(result.ise[0]) if not result.diverged[0] else math.inf
    out["diverged"] = bool(result.diverged[0])
    return out
