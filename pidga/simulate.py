"""The batched closed-loop simulator: B PID controllers on one robot, advanced together.

One call integrates the rigid-body dynamics of B copies of the robot, each under its own gains,
with a fixed step. At each step the controller acts, Pinocchio's ABA gives the accelerations of
the whole batch in one call, and the state is advanced (semi-implicit Euler by default, RK4 as
an option). An individual whose state stops being finite or whose speed exceeds
``max_velocity`` is frozen where it was and flagged; the others go on, and no result holds NaN.

Integral costs are accumulated while the loop runs (trapezoidal rule), so a tuner can ask for
them without storing trajectories (``record=False``).

:func:`simulate` composes the parts, each in its own module: the arrays of the run
(:mod:`pidga.rollout`), the time stepping (:mod:`pidga.integrators`), and through them the
plant (:mod:`pidga.dynamics`), the control law (:mod:`pidga.controller`) and the running costs
(:mod:`pidga.accumulators`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import accumulators
from .checks import real, whole
from .controller import Gains, PIDConfig
from .exceptions import ConfigError
from .integrators import INTEGRATORS, RUNNERS
from .metrics import INTEGRALS
from .native_rollout import RUNNERS as NATIVE_RUNNERS
from .robot import Robot, load_robot
from .rollout import Rollout
from .task import Task

__all__ = ["INTEGRALS", "INTEGRATORS", "SimConfig", "SimResult", "simulate"]


@dataclass(frozen=True)
class SimConfig:
    """Numerical settings of a simulation.

    Attributes:
        dt: Physics time step [s].
        integrator: ``"euler"`` (semi-implicit: v then q) or ``"rk4"`` (classic Runge-Kutta
            with the torque held over the step).
        max_velocity: A joint faster than this [rad/s or m/s] marks its individual as diverged.
        coulomb_velocity: Velocity scale [rad/s or m/s] of the smoothed Coulomb friction
            ``friction * tanh(v / coulomb_velocity)``; raised on a joint whose inertia is too
            small for the step to follow it (see :func:`pidga.dynamics.coulomb_velocities`).
        threads: Threads for Pinocchio's per-step parallel ABA. Default 1, unless one step's
            work is long enough to be worth a barrier between threads every step (see
            :func:`pidga.dynamics.default_threads`); the cores are better used by spreading
            whole rollouts over processes (``pidga tune --workers``). Results are bit-identical
            for any thread count.
        record: Store the trajectories ``q, v, tau, e``; off, only the integral costs are kept.
        integrals: Which integral costs to accumulate (a subset of ``INTEGRALS``).
    """

    dt: float = 1e-3
    integrator: str = "euler"
    max_velocity: float = 1e3
    coulomb_velocity: float = 1e-2
    threads: int | None = None
    record: bool = True
    integrals: tuple[str, ...] = INTEGRALS

    def __post_init__(self) -> None:
        real(self, "dt", low=0.0, open_low=True, unit="s")
        if self.integrator not in INTEGRATORS:
            raise ConfigError("integrator", f"must be one of {', '.join(INTEGRATORS)}, got '{self.integrator}'")
        real(self, "max_velocity", low=0.0, open_low=True)
        real(self, "coulomb_velocity", low=0.0, open_low=True)
        whole(self, "threads", low=1, allow_none=True)
        unknown = [k for k in self.integrals if k not in INTEGRALS]
        if unknown:
            raise ConfigError("integrals", f"unknown {unknown}; valid: {', '.join(INTEGRALS)}")


@dataclass(frozen=True)
class SimResult:
    """What a batched simulation gives: plain arrays, batch first.

    Attributes:
        t: Sample times ``(T,)`` [s], ``T = steps + 1``.
        q_ref: Reference positions ``(T, n)``.
        v_ref: Reference velocities ``(T, n)``.
        q: Joint positions ``(B, T, n)``, or ``None`` when not recorded.
        v: Joint velocities ``(B, T, n)``, or ``None``.
        tau: Torques applied to the joints (after saturation, delay and actuator; before joint
            friction) ``(B, T, n)``, or ``None``.
        e: Tracking errors ``q_ref - q`` (wrapped to (-pi, pi] on continuous joints), or ``None``.
        diverged: ``(B,)`` True where the individual was stopped.
        diverged_time: ``(B,)`` time of the last good state [s]; the horizon where not diverged.
        integrals: Accumulated costs, each ``(B, n)`` per joint: ``ise`` = int e^2 dt,
            ``iae`` = int |e| dt, ``itae`` = int t|e| dt, ``itse`` = int t e^2 dt,
            ``effort`` = int tau^2 dt. For a diverged individual they stop at divergence.
        peak_tau: ``(B, n)`` largest |tau| [N*m or N].
        final_error: ``(B, n)`` error at the end of the horizon.
        peak_excursion: ``(B, n)`` largest ``(q - q_ref[-1]) * sign(step)``: how far past the
            final reference the joint went in the direction of the step (overshoot, un-normalised).
        step: ``(n,)`` final reference minus initial position.
        joint_names: Names of the joints, in array order.
        dt: Physics step [s].
        command: The controller's output (after saturation, before delay and actuator)
            ``(B, T, n)``, or ``None``; equal to ``tau`` in the ideal loop.
        peak_velocity: ``(B, n)`` largest |v| [rad/s or m/s] (``None`` where not tracked).
        velocity_limit, effort_limit: The robot's limits ``(n,)`` (``inf``: none), or ``None``.
    """

    t: np.ndarray
    q_ref: np.ndarray
    v_ref: np.ndarray
    q: np.ndarray | None
    v: np.ndarray | None
    tau: np.ndarray | None
    e: np.ndarray | None
    diverged: np.ndarray
    diverged_time: np.ndarray
    integrals: dict[str, np.ndarray]
    peak_tau: np.ndarray
    final_error: np.ndarray
    peak_excursion: np.ndarray
    step: np.ndarray
    joint_names: tuple[str, ...]
    dt: float
    command: np.ndarray | None = None
    peak_velocity: np.ndarray | None = None
    velocity_limit: np.ndarray | None = None
    effort_limit: np.ndarray | None = None

    @property
    def batch(self) -> int:
        """Number of individuals B."""
        return int(self.diverged.shape[0])

    @property
    def duration(self) -> float:
        """Horizon [s]."""
        return float(self.t[-1])

    @property
    def ise(self) -> np.ndarray:
        """Total ISE per individual ``(B,)`` (the paper's fitness, eq. 5)."""
        return self.integrals["ise"].sum(axis=1)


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
    return finish(advance(prepare(robot, gains, task, controller, config)))


def prepare(
    robot: Robot, gains: Gains, task: Task, controller: PIDConfig | None = None, config: SimConfig | None = None
) -> Rollout:
    """:func:`simulate`'s first phase: the checks and the :class:`~pidga.rollout.Rollout`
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


class Rollouts:
    """Prepared rollouts of one robot, task, controller and configuration, kept for the next
    batch: tuning simulates the same task every generation, and reusing a rollout
    (:meth:`~pidga.rollout.Rollout.reset`) skips building its reference, joint tables and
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


def advance(r: Rollout) -> Rollout:
    """Run ``r`` over its horizon with its integrator (the native loop where it has one)."""
    (NATIVE_RUNNERS if r.dynamics.native is not None else RUNNERS)[r.config.integrator](r)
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
