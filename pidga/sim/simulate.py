"""The batched closed-loop simulator: B PID controllers on one robot, advanced together.

One call integrates the rigid-body dynamics of B copies of the robot, each under its own gains,
with a fixed step. At each step the controller acts, Pinocchio's ABA gives the accelerations of
the whole batch in one call, and the state is advanced (semi-implicit Euler by default, RK4 as
an option). An individual whose state stops being finite or whose speed exceeds
``max_velocity`` is frozen where it was and flagged; the others go on, and no result holds NaN.

Integral costs are accumulated while the loop runs (trapezoidal rule), so a tuner can ask for
them without storing trajectories (``record=False``).

:func:`simulate` composes the parts, each in its own module: the arrays of the run
(:mod:`pidga.sim.rollout`), the time stepping (:mod:`pidga.sim.integrators`), and through them the
plant (:mod:`pidga.sim.dynamics`), the control law (:mod:`pidga.control.controller`) and the running costs
(:mod:`pidga.sim.accumulators`).
"""

from __future__ import annotations

import warnings

import numpy as np

from pidga.control.controller import Gains, PIDConfig
from pidga.exceptions import ConfigError, PidgaWarning
from pidga.model.robot import Robot, load_robot
from pidga.sim import accumulators, early_stop
from pidga.sim.config import INTEGRALS, INTEGRATORS, SimConfig
from pidga.sim.early_stop import Race
from pidga.sim.integrators import RUNNERS
from pidga.sim.native_rollout import RUNNERS as NATIVE_RUNNERS
from pidga.sim.result import SimResult
from pidga.sim.rollout import Rollout
from pidga.sim.task import Task, wrap_notes

__all__ = ["INTEGRALS", "INTEGRATORS", "SimConfig", "SimResult", "simulate"]


def simulate(
    robot: Robot,
    gains: Gains,
    task: Task,
    controller: PIDConfig | None = None,
    config: SimConfig | None = None,
) -> SimResult:
    """Simulate B gain sets on one robot and task, all advanced together.

    Args:
        robot: The robot, or anything :func:`pidga.load_robot` takes (a ``pinocchio.Model``, ...).
        gains: Gains ``(B, n)``; B may be 1.
        task: Start state, reference and horizon.
        controller: PID options (saturation, anti-windup, filter, feed-forward, period).
        config: Numerical settings (step, integrator, recording).

    Returns:
        A :class:`SimResult` with finite arrays for every individual.
    """
    r = prepare(robot, gains, task, controller, config)
    warn_wraps(r.robot, task, r.pid, r.dt)
    return finish(advance(r))


def prepare(
    robot: Robot, gains: Gains, task: Task, controller: PIDConfig | None = None, config: SimConfig | None = None
) -> Rollout:
    """:func:`simulate`'s first phase: the checks and the :class:`~pidga.sim.rollout.Rollout`
    (interpreter work). :func:`advance` then runs it (compiled, and natively without the
    interpreter's lock) and :func:`finish` reads the result: a caller running chunks on threads
    prepares and finishes them on one thread and advances them in parallel."""
    controller = controller or PIDConfig()
    config = config or SimConfig()
    if not isinstance(robot, Robot):  # a pinocchio.Model, RobotWrapper, URDF path or name
        robot = load_robot(robot)
    if not isinstance(gains, Gains):
        raise ConfigError("gains", f"must be pidga.Gains, got {type(gains).__name__}")
    if gains.n != robot.n:
        raise ConfigError(
            "gains", f"have {gains.n} joints but {robot.name} controls {robot.n}: {', '.join(robot.joint_names)}"
        )
    task.check(robot)
    return Rollout(robot, gains, task, controller, config)


def warn_wraps(robot: Robot, task: Task, controller: PIDConfig, dt: float) -> None:
    """A :class:`~pidga.exceptions.PidgaWarning` per continuous joint whose move turns one way
    under this law's target and the other way under a target that wraps otherwise
    (:func:`pidga.sim.task.wrap_notes`)."""
    for note in wrap_notes(robot, task, controller, dt):
        warnings.warn(note, PidgaWarning, stacklevel=3)


class Rollouts:
    """Prepared rollouts of one robot, task, controller and configuration, kept for the next
    batch: tuning simulates the same task every generation, and reusing a rollout
    (:meth:`~pidga.sim.rollout.Rollout.reset`) skips building its reference, joint tables and
    Pinocchio models again. ``slot`` tells the chunks of one generation apart. With recorded
    trajectories every batch gets a new rollout (a result's arrays stay its own)."""

    def __init__(self, robot: Robot, task: Task, controller: PIDConfig, config: SimConfig) -> None:
        self.robot, self.task, self.controller, self.config = robot, task, controller, config
        self._kept: dict[int, Rollout] = {}

    def prepare(self, gains: Gains, slot: int = 0) -> Rollout:
        """A rollout of ``gains``, ready to :func:`advance`."""
        kept = self._kept.get(slot)
        if kept is not None and kept.B == gains.batch and not self.config.record:
            kept.reset(gains)
            return kept
        r = prepare(self.robot, gains, self.task, self.controller, self.config)
        if not self.config.record:
            self._kept[slot] = r
        return r


def advance(r: Rollout, race: Race | None = None) -> Rollout:
    """Run ``r`` over its horizon with its integrator (the native loop where it has one).

    With ``race``, rows whose cost so far passes their limit stop early (:mod:`pidga.sim.early_stop`;
    on the native loops without recorded trajectories, else every row runs to the end)."""
    native = r.dynamics.native is not None
    if race is not None and native and not r.config.record:
        early_stop.run(r, race, NATIVE_RUNNERS[r.config.integrator])
    else:
        (NATIVE_RUNNERS if native else RUNNERS)[r.config.integrator](r)
    return r


def finish(r: Rollout) -> SimResult:
    """The :class:`SimResult` of a finished rollout."""
    error = np.ascontiguousarray(r.state["controller"]["error"])
    torque = np.ascontiguousarray(r.state["applied"])
    integrals = accumulators.integrals(
        r.state["costs"], r.individuals, r.costs_settings, r.dt, float(r.t[-1]), error, torque
    )
    recorded = {key: r.samples[key] for key in ("q", "v", "tau", "e", "u")} if r.config.record else {}
    costs = r.state["costs"]
    return SimResult(
        t=r.t,
        q_ref=r.q_ref,
        v_ref=r.v_ref,
        q=recorded.get("q"),
        v=recorded.get("v"),
        tau=recorded.get("tau"),
        e=recorded.get("e"),
        command=recorded.get("u"),
        diverged=r.individuals["alive"] == 0,
        diverged_time=r.individuals["diverged_time"].copy(),
        integrals=integrals,
        peak_tau=costs["peak_torque"].copy(),
        peak_velocity=costs["peak_velocity"].copy(),
        velocity_limit=np.asarray(r.robot.velocity_limit, dtype=float),
        effort_limit=np.asarray(r.robot.effort_limit, dtype=float),
        final_error=error,
        peak_excursion=np.maximum(costs["excursion"], 0.0),
        step=r.step_vector,
        joint_names=r.robot.joint_names,
        dt=r.dt,
    )
