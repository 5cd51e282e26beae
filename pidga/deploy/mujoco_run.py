"""A task run in MuJoCo as pidga runs it: the same URDF, gains, law and step.

The robot's URDF is loaded into MuJoCo (geometry stripped, locked joints made fixed: see
:func:`pidga.deploy.mjcf.dynamics_urdf`) and set to pidga's physics where the two engines'
defaults differ (joint limits, contacts and implicit damping off, pidga's gravity). The
controller, by law: MuJoCo's own ``<position>`` actuators as ``pidga export --format mjcf``
writes them (``"mjcf-position"``); pidga's continuous PID at every RK4 stage
(:mod:`pidga.deploy.mujoco_stages`: the ``"paper"`` law under RK4); else pidga's controller once
per control period (:func:`pidga.control.controller.control_step`), its torque held by MuJoCo.
:func:`run_mujoco` returns the run as a :class:`~pidga.sim.result.SimResult`, a check of the
two models, and notes saying how MuJoCo was set.
"""

from __future__ import annotations

from contextlib import nullcontext
from pathlib import Path
from typing import Any

import numpy as np

from pidga.control import controller as control
from pidga.control.controller import Gains, PIDConfig
from pidga.deploy import mujoco_stages as stages
from pidga.deploy.mjcf import actuator_xml, dynamics_urdf, import_mujoco
from pidga.exceptions import PidgaError
from pidga.model.robot import Robot
from pidga.sim.config import SimConfig
from pidga.sim.metrics import ise
from pidga.sim.result import SimResult
from pidga.sim.task import Task


def run_mujoco(
    robot: Robot, gains: Gains, task: Task, controller: PIDConfig, sim: SimConfig, actuators: str | None = None
) -> tuple[SimResult, dict[str, float], list[str]]:
    """The task in MuJoCo: the trajectories as a :class:`SimResult`, the model check, notes.

    ``actuators``: under the ``"mjcf-position"`` law, the text of a deployed MJCF file whose
    actuators on the controlled joints are used as they are (gains, force ranges, classes
    resolved by MuJoCo's own parser); default: the file ``pidga export --format mjcf`` writes."""
    mujoco = import_mujoco()
    spec, notes = _spec(mujoco, robot)
    position = controller.law == "mjcf-position"
    if position:
        # The actuators exactly as `pidga export --format mjcf` writes them, read by MuJoCo's parser.
        limit = robot.effort_limit if controller.saturate else None
        text = actuators or actuator_xml(robot.joint_names, gains.kp[0], gains.kd[0], limit)
        wanted = set(robot.joint_names)
        for parsed in mujoco.MjSpec.from_string(text).actuators:
            if parsed.target not in wanted:
                continue
            added = spec.add_actuator()
            for name in ("name", "target", "trntype", "gaintype", "gainprm", "biastype", "biasprm"):
                setattr(added, name, getattr(parsed, name))
            added.forcerange, added.forcelimited = parsed.forcerange, parsed.forcelimited
        origin = "the deployed MJCF file" if actuators else "pidga's MJCF export"
        notes.append(f"control by MuJoCo's own position actuators, parsed from {origin}")
    per_stage = stages.supports(controller, sim.integrator)
    if per_stage:
        stages.add_state_actuators(mujoco, spec, robot.joint_names, controller.derivative_filter > 0)
        notes.append(
            "RK4: pidga's continuous PID runs at every stage of MuJoCo's RK4 (mjcb_control), its integral "
            "and filter integrated by MuJoCo as actuator activations"
        )
    try:
        model = spec.compile()
    except ValueError as exc:  # MuJoCo's compiler refuses the model (e.g. a massless moving body)
        raise PidgaError(f"MuJoCo cannot compile {robot.name}'s URDF: {str(exc).strip().splitlines()[0]}") from None
    if not robot.mjcf_xml:
        notes.append(
            "MuJoCo keeps the URDF's inertias as given (balanceinertia and fusestatic off, no inertia from geometry)"
        )
    if np.any(robot.armature):
        notes.append("each joint's armature set to pidga's: " + ", ".join(
            f"{n} {a:g}" for n, a in zip(robot.joint_names, robot.armature, strict=True)))  # fmt: skip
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
    law = stages.StageLaw(robot, gains, task, controller, qadr, dadr, model.nu, sim.dt) if per_stage else None
    with stages.installed(mujoco, law) if law is not None else nullcontext():
        diverged_at = _loop(mujoco, model, data, robot, controller, sim, rec, law, position, state, settings, per,
                            limit, zeros, tau, q_ref, v_ref, steps, qadr, dadr)  # fmt: skip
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


def _spec(mujoco: Any, robot: Robot) -> tuple[Any, list[str]]:
    """MuJoCo's model of ``robot`` before compiling, and what was done to it: an MJCF robot's own
    file (its actuators and keyframes removed: pidga's controller drives it), else the URDF."""
    if robot.mjcf_xml and not robot.locked:
        path = Path(robot.source)
        spec = mujoco.MjSpec.from_file(str(path)) if path.is_file() else mujoco.MjSpec.from_string(robot.mjcf_xml)
        for element in list(spec.actuators) + list(spec.keys):
            spec.delete(element)
        notes = ["the robot's own MJCF file, its actuators and keyframes removed; contacts off"]
    else:
        spec = mujoco.MjSpec.from_string(dynamics_urdf(robot))
        notes = ["geometry stripped from the URDF (only the inertias matter); contacts off"]
        if robot.mjcf_xml:
            notes.append("locked joints need the URDF form of the MJCF robot (pidga's reading of it)")
        if robot.locked:
            notes.append(f"locked joints made fixed at their positions: {', '.join(robot.locked)}")
    for name, value in zip(robot.joint_names, robot.armature, strict=True):
        spec.joint(name).armature = float(value)
    return spec, notes


def _loop(mujoco, model, data, robot, controller, sim, rec, law, position, state, settings, per, limit, zeros, tau,
          q_ref, v_ref, steps, qadr, dadr):  # type: ignore[no-untyped-def]  # fmt: skip
    """The engine's time steps, recording into ``rec``; the step it diverged at, else ``None``."""
    for k in range(steps + 1):
        q, v = data.qpos[qadr].copy(), data.qvel[dadr].copy()
        e = control.tracking_errors(q_ref[k], q, robot.continuous, controller)
        if law is not None:
            mujoco.mj_forward(model, data)  # the callback sets the torque at t_k
            tau[0] = law.tau
        elif position:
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
        if not (np.isfinite(data.qpos).all() and (np.abs(v_next) <= sim.max_velocity).all()):
            return k
    return None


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
