"""Check pidga's simulation in a second, independent physics engine (MuJoCo).

The same URDF is loaded into MuJoCo (geometry stripped, locked joints made fixed: see
:func:`pidga.deploy.mjcf.dynamics_urdf`), the same task is run with the same gains and control law,
and the metrics of both runs are set side by side. MuJoCo computes its own dynamics from the
URDF's inertias (its own parser, its own recursive algorithms and integrator); pidga's
controller runs in MuJoCo's loop (:func:`pidga.control.controller.control_step`), except under the
``"mjcf-position"`` law, where MuJoCo's own ``<position>`` actuators, parsed from the file
``pidga export --format mjcf`` writes, do the control.

Where the two engines' defaults differ, MuJoCo is set to pidga's physics and the output says
so (:attr:`Verification.notes`): joint limits are not constraints in pidga (a joint past its
range only stops the run), contacts are off (no geometry), joint damping is integrated
explicitly (MuJoCo's Euler integrates it implicitly by default), gravity is pidga's, and under
RK4 the torque is held over the step as MuJoCo holds ``ctrl``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from pidga.analysis.growth import growth_of, long_task, move_end
from pidga.analysis.stability import Requirements, analyze
from pidga.control import controller as control
from pidga.control.controller import Gains, PIDConfig
from pidga.deploy.mjcf import actuator_xml, dynamics_urdf, import_mujoco
from pidga.exceptions import ConfigError, PidgaError
from pidga.model.robot import Robot
from pidga.sim.config import SimConfig
from pidga.sim.metrics import Metrics, compute_metrics, ise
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

    With ``engine="drake"`` the exported Drake file runs on a Drake plant
    (:func:`pidga.deploy.drake_run.run_exported`): ``exported``, the text of a ``drake_pid.py``
    (default: the one ``pidga export --format drake`` writes for these gains).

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
    if sim.integrator == "rk4" and controller.law != "mjcf-position" and controller.control_period is None:
        controller = replace(controller, control_period=sim.dt)
        notes.append("RK4: MuJoCo holds the torque over a step, so pidga's controller ran sampled once per step")
    ours = simulate(robot, gains, task, controller, replace(sim, record=True))
    theirs, model_check, more = _run_mujoco(robot, gains, task, controller, sim)
    notes += more
    a, b = _summary(compute_metrics(ours), ours), _summary(compute_metrics(theirs), theirs)
    rel = abs(b["ise_total"] - a["ise_total"]) / abs(a["ise_total"]) if a["ise_total"] else math.inf
    growth = stability = None
    if long_horizon and move_end(task) is not None:
        # The same gains in the engine for longer: a loop on its stability boundary settles
        # over the tuned horizon and then grows.
        longer, _, _ = _run_mujoco(robot, gains, long_task(task), controller, sim)
        assert longer.tau is not None
        grown = growth_of(longer.t, longer.tau[0], move_end(task) or 0.0, "gains", robot.joint_names,
                          bool(longer.diverged[0]))  # fmt: skip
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
        grown = growth_of(longer.t, longer.tau[0], move_end(task) or 0.0, "gains", robot.joint_names, False)
        growth = grown.as_dict(robot.joint_names)
        outside = _outside(robot, longer, "drake")
    if long_horizon:
        stability = analyze(robot, gains, task, controller, sim, requirements, label="gains").as_dict()
    return Verification(
        "drake", controller.law, robot.joint_names, a, b, rel, tolerance, {}, tuple(notes), ours, theirs,
        growth, stability, tuple(outside),
    )  # fmt: skip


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


def _run_mujoco(
    robot: Robot, gains: Gains, task: Task, controller: PIDConfig, sim: SimConfig
) -> tuple[SimResult, dict[str, float], list[str]]:
    """The task in MuJoCo: the trajectories as a :class:`SimResult`, the model check, notes."""
    mujoco = import_mujoco()
    spec = mujoco.MjSpec.from_string(dynamics_urdf(robot))
    notes = ["geometry stripped from the URDF (only the inertias matter); contacts off"]
    if robot.locked:
        notes.append(f"locked joints made fixed at their positions: {', '.join(robot.locked)}")
    position = controller.law == "mjcf-position"
    if position:
        # The actuators exactly as `pidga export --format mjcf` writes them, read by MuJoCo's parser.
        limit = robot.effort_limit if controller.saturate else None
        text = actuator_xml(robot.joint_names, gains.kp[0], gains.kd[0], limit)
        for parsed in mujoco.MjSpec.from_string(text).actuators:
            added = spec.add_actuator()
            for name in ("name", "target", "trntype", "gaintype", "gainprm", "biastype", "biasprm"):
                setattr(added, name, getattr(parsed, name))
            added.forcerange, added.forcelimited = parsed.forcerange, parsed.forcelimited
        notes.append("control by MuJoCo's own <position> actuators, parsed from pidga's MJCF export")
    try:
        model = spec.compile()
    except ValueError as exc:  # MuJoCo's compiler refuses the model (e.g. a massless moving body)
        raise PidgaError(f"MuJoCo cannot compile {robot.name}'s URDF: {str(exc).strip().splitlines()[0]}") from None
    notes.append(
        "MuJoCo keeps the URDF's inertias as given (balanceinertia and fusestatic off, no inertia "
        "from geometry) and adds no armature, as pidga"
    )
    model.opt.timestep = sim.dt
    model.opt.integrator = (
        mujoco.mjtIntegrator.mjINT_RK4 if sim.integrator == "rk4" else mujoco.mjtIntegrator.mjINT_EULER
    )
    model.opt.gravity[:] = robot.model.gravity.linear
    bits = mujoco.mjtDisableBit
    model.opt.disableflags |= int(bits.mjDSBL_LIMIT) | int(bits.mjDSBL_CONTACT) | int(bits.mjDSBL_EULERDAMP)
    notes.append("MuJoCo's joint limits off: pidga treats a range only as a divergence bound")
    if sim.integrator == "euler":
        notes.append("MuJoCo's implicit Euler damping off: pidga integrates joint damping explicitly")
        notes.append("Euler: pidga's first velocity update is a half step (staggered grid), MuJoCo's a full step")
    if np.any(np.asarray(robot.friction) != 0):
        rough = ", ".join(n for n, f in zip(robot.joint_names, robot.friction, strict=True) if f != 0)
        notes.append(
            f"Coulomb friction on {rough} is NOT made equal: pidga's is smoothed, friction*tanh(v/vs), "
            "MuJoCo's an exact frictionloss constraint; expect a difference where a joint sticks or reverses"
        )
    data = mujoco.MjData(model)
    qadr = np.array([model.joint(name).qposadr[0] for name in robot.joint_names])
    dadr = np.array([model.joint(name).dofadr[0] for name in robot.joint_names])
    data.qpos[qadr], data.qvel[dadr] = task.q0, task.v0
    mujoco.mj_forward(model, data)
    check = _model_check(mujoco, model, data, robot, task.q0, dadr)

    steps = int(round(task.duration / sim.dt))
    t = np.arange(steps + 1) * sim.dt
    q_ref, v_ref = task.reference.sample(t)
    n = robot.n
    rec = {key: np.zeros((1, steps + 1, n)) for key in ("q", "v", "tau", "e")}
    state = control.initial_state(gains, controller, robot.effort_limit)
    settings = control.settings(controller, sim.dt)
    if not np.isfinite(robot.effort_limit).any():
        settings["saturate"] = settings["anti_windup"] = settings["conditional"] = 0
    per = controller.steps_per_update(sim.dt)
    limit = np.ascontiguousarray(robot.effort_limit, dtype=float)
    zeros = np.zeros((1, n))
    tau = np.zeros((1, n))
    diverged_at = None
    for k in range(steps + 1):
        q, v = data.qpos[qadr].copy(), data.qvel[dadr].copy()
        e = q_ref[k] - q
        e = np.where(robot.continuous, (e + math.pi) % (2 * math.pi) - math.pi, e)
        if position:
            data.ctrl[:] = q_ref[k]
            mujoco.mj_forward(model, data)
            tau[0] = data.actuator_force
        elif k % per == 0:
            ahead = v_ref[min(k + per, steps)]
            control.control_step(state, settings, e[None], v_ref[k], v[None], zeros, limit, tau, ahead)
            data.qfrc_applied[dadr] = tau[0]
        for key, value in (("q", q), ("v", v), ("tau", tau[0]), ("e", e)):
            rec[key][0, k] = value
        if k == steps:
            break
        mujoco.mj_step(model, data)
        v_next = data.qvel[dadr]
        if not (np.all(np.isfinite(data.qpos)) and np.all(np.abs(v_next) <= sim.max_velocity)):
            diverged_at = k
            break
    end = steps if diverged_at is None else diverged_at
    sl = slice(0, end + 1)
    result = SimResult(
        t=t[sl],
        q_ref=q_ref[sl],
        v_ref=v_ref[sl],
        q=rec["q"][:, sl],
        v=rec["v"][:, sl],
        tau=rec["tau"][:, sl],
        e=rec["e"][:, sl],
        diverged=np.array([diverged_at is not None]),
        diverged_time=np.array([t[end]]),
        integrals={"ise": ise(t[sl], rec["e"][:, sl])},
        peak_tau=np.abs(rec["tau"][:, sl]).max(axis=1),
        final_error=rec["e"][:, end],
        peak_excursion=np.maximum(((rec["q"][:, sl] - q_ref[-1]) * np.sign(q_ref[-1] - task.q0)).max(axis=1), 0.0),
        step=q_ref[-1] - task.q0,
        joint_names=robot.joint_names,
        dt=sim.dt,
    )
    return result, check, notes


def _model_check(
    mujoco: Any, model: Any, data: Any, robot: Robot, q0: np.ndarray, dadr: np.ndarray
) -> dict[str, float]:
    """Largest relative differences of M(q0) and G(q0) between MuJoCo and Pinocchio."""
    full = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, data, full)
    except TypeError:  # MuJoCo 3.x: mj_fullM(m, dst, qM)
        mujoco.mj_fullM(model, full, data.qM)
    ours_m = robot.mass_matrix(q0)
    ours_g = robot.gravity(q0)
    saved = data.qvel.copy()
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    theirs_g = data.qfrc_bias[dadr].copy()
    data.qvel[:] = saved
    mujoco.mj_forward(model, data)
    m_diff = float(np.abs(full[np.ix_(dadr, dadr)] - ours_m).max() / max(np.abs(ours_m).max(), 1e-300))
    g_scale = np.abs(ours_g).max()
    g_diff = float(np.abs(theirs_g - ours_g).max() / g_scale) if g_scale > 0 else float(np.abs(theirs_g).max())
    return {"mass_matrix": m_diff, "gravity": g_diff}
