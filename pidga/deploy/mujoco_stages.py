"""pidga's continuous-time PID inside MuJoCo's RK4, evaluated at every stage as pidga does.

MuJoCo holds ``ctrl`` and ``qfrc_applied`` over a step, so a controller written in from outside
once per step is a sampled one, not the continuous law pidga tunes under RK4. MuJoCo does call
``mjcb_control`` at every stage of its RK4, with that stage's time and state: there this module
evaluates pidga's own law (:func:`pidga.control.controller.pid_law`, and the derivative filter's
:func:`~pidga.control.controller.filter_rate`) and sets the torque. The PID's integral (and the
filter's state) are integrated by MuJoCo's RK4 itself, as actuator activations: one
``dyntype="integrator"`` actuator per joint (and per filtered joint) with no force
(``gainprm = 0``), whose ``ctrl`` the callback sets to the state's rate. The two engines then
integrate the same ODE with the same scheme: the ISE agrees to round-off (8e-16 on the paper's
arm with the paper's GA gains).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from pidga.control.controller import Gains, PIDConfig, filter_rate, pid_laws, tracking_errors
from pidga.model.robot import Robot
from pidga.sim.task import Task


def supports(controller: PIDConfig, integrator: str) -> bool:
    """Whether the run is pidga's continuous law under RK4 (what this module reproduces)."""
    return (
        integrator == "rk4"
        and controller.law == "paper"
        and controller.control_period is None
        and controller.sensors.ideal
        and controller.actuator.ideal
        and not controller.gravity_feedforward
    )


def add_state_actuators(mujoco: Any, spec: Any, joint_names: tuple[str, ...], filtered: bool) -> None:
    """The force-free integrator actuators holding the integral (and the filter's state) of each
    joint, after any others (their activations are the last ``n`` or ``2n``)."""
    kinds = ["integral"] + (["filter"] if filtered else [])
    for kind in kinds:
        for name in joint_names:
            a = spec.add_actuator()
            a.name = f"pidga_{kind}_{name}"
            a.target = name
            a.trntype = mujoco.mjtTrn.mjTRN_JOINT
            a.dyntype = mujoco.mjtDyn.mjDYN_INTEGRATOR
            a.gainprm[0] = 0.0
            a.biastype = mujoco.mjtBias.mjBIAS_NONE
            a.ctrllimited = False


class StageLaw:
    """``mjcb_control``: pidga's PID at a stage (see the module docstring). The reference is
    sampled once on the grid of RK4 stage times (every half step ``dt / 2``) and looked up at
    each call; a time off that grid samples it there."""

    def __init__(
        self, robot: Robot, gains: Gains, task: Task, controller: PIDConfig,
        qadr: np.ndarray, dadr: np.ndarray, nu: int, dt: float,
    ) -> None:  # fmt: skip
        self.task, self.qadr, self.dadr = task, qadr, dadr
        self.half = 0.5 * float(dt)
        self.times = np.arange(int(round(task.duration / self.half)) + 3) * self.half
        self.q_grid, self.v_grid = task.reference.sample(self.times)
        self.kp, self.ki, self.kd = gains.kp[0], gains.ki[0], gains.kd[0]
        self.limit = np.asarray(robot.effort_limit, dtype=float)
        self.continuous, self.controller = np.asarray(robot.continuous, dtype=bool), controller
        self.saturate = bool(controller.saturate) and bool(np.isfinite(self.limit).any())
        self.anti_windup = bool(controller.anti_windup)
        self.measured = controller.derivative == "measurement"
        self.time_constant = float(controller.derivative_filter)
        n = robot.n
        filtered = self.time_constant > 0
        first = nu - n * (2 if filtered else 1)
        self.z = slice(first, first + n)
        self.f = slice(first + n, first + 2 * n) if filtered else None
        self.tau, self.dz = np.zeros(n), np.zeros(n)

    def _reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        k = int(round(t / self.half))
        if 0 <= k < self.times.size and abs(t - self.times[k]) <= 1e-9 * self.half:
            return self.q_grid[k], self.v_grid[k]
        q_ref, v_ref = self.task.reference.sample(np.array([t]))
        return q_ref[0], v_ref[0]

    def __call__(self, model: Any, data: Any) -> None:
        q_ref, v_ref = self._reference(float(data.time))
        q, v = data.qpos[self.qadr], data.qvel[self.dadr]
        e = tracking_errors(q_ref, q, self.continuous, self.controller)
        de = -v if self.measured else v_ref - v
        z = data.act[self.z]
        if self.f is not None:
            f = data.act[self.f]
            data.ctrl[self.f] = [filter_rate(f[j], de[j], self.time_constant) for j in range(len(e))]
            de = f
        pid_laws(self.kp, self.ki, self.kd, e, z, de, self.saturate, self.limit, self.anti_windup, self.tau, self.dz)
        data.ctrl[self.z] = self.dz
        data.qfrc_applied[self.dadr] = self.tau


@contextmanager
def installed(mujoco: Any, law: StageLaw) -> Iterator[None]:
    """``law`` as MuJoCo's control callback for the ``with`` block (always removed after)."""
    mujoco.set_mjcb_control(law)
    try:
        yield
    finally:
        mujoco.set_mjcb_control(None)
