"""The arrays of one batched simulation, allocated once and named, that the integrators advance.

A :class:`Rollout` composes the concepts of the simulator, each from its own module:

- the plant (:mod:`pidga.sim.dynamics`): Pinocchio's batched ABA and gravity, joint friction, and
  the per-joint parameters (:data:`pidga.sim.dynamics.JOINT`);
- the controller (:mod:`pidga.control.controller`): gains and controller state per individual and
  joint (:data:`pidga.control.controller.STATE`) and its options (:data:`pidga.control.controller.SETTINGS`);
- the accumulators (:mod:`pidga.sim.accumulators`): running costs, peaks and divergence.

Their records are nested into the few arrays the compiled step takes (:data:`STATE`,
:data:`JOINT`, :data:`SETTINGS`, :data:`REFERENCE`, :data:`SAMPLE`), next to the contiguous
``(B, nq)`` and ``(B, nv)`` arrays that Pinocchio reads and writes in place.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from pidga.control import actuators, controller, sensors
from pidga.exceptions import ConfigError
from pidga.sim import accumulators, dynamics
from pidga.sim.resources import check_memory

if TYPE_CHECKING:
    from pidga.control.controller import Gains, PIDConfig
    from pidga.model.robot import Robot
    from pidga.sim.config import SimConfig
    from pidga.sim.task import Task

#: Everything that evolves per individual and joint: position, controller, costs.
STATE = np.dtype(
    [
        ("q", np.float64),  # joint position [rad or m]
        ("controller", controller.STATE),
        ("sensor", sensors.STATE),
        ("command", np.float64),  # torque sent to the actuator (after the delay) [N*m or N]
        ("applied", np.float64),  # torque the actuator applies, before joint friction [N*m or N]
        ("costs", accumulators.COSTS),
    ]
)
#: Everything fixed per joint: plant, encoder, and the goal overshoot is measured against.
JOINT = np.dtype([("plant", dynamics.JOINT), ("sensor", sensors.JOINT), ("goal", accumulators.GOAL)])
#: Everything fixed for the run (one record).
SETTINGS = np.dtype(
    [
        ("dt", np.float64),  # physics step [s]
        ("record", np.uint8),  # store trajectories
        ("controller", controller.SETTINGS),
        ("sensor", sensors.SETTINGS),
        ("actuator", actuators.SETTINGS),
        ("plant", dynamics.PLANT),
        ("costs", accumulators.SETTINGS),
    ]
)
#: What changes with time but not with the individual, at one sample and joint: the reference
#: (position, and the velocity the D term uses) and the measurement noise every individual sees.
REFERENCE = np.dtype(
    [("q", np.float64), ("v", np.float64), ("position_noise", np.float64), ("velocity_noise", np.float64)]
)
#: One recorded sample of one individual and joint: true position, velocity and error, the
#: torque applied (before friction) and the controller's command ``u`` (after saturation).
SAMPLE = np.dtype([("q", np.float64), ("v", np.float64), ("tau", np.float64), ("e", np.float64), ("u", np.float64)])
#: Per-joint scratch of the RK4 stages.
RK4_STAGE = np.dtype(
    [
        ("q", np.float64),  # stage position
        ("integral", np.float64),  # stage integral state
        ("filtered", np.float64),  # stage filter state
        ("dq", np.float64, (4,)),  # slopes of q, of the integral and of the filter at each stage
        ("dz", np.float64, (4,)),
        ("df", np.float64, (4,)),
        ("q_prev", np.float64),  # state before the step, restored for a diverged individual
    ]
)


def _reference(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    ref = np.zeros(q.shape, dtype=REFERENCE)
    ref["q"], ref["v"] = q, v
    return ref


class Rollout:
    """The state, parameters and buffers of one batched simulation.

    Attributes (besides the arguments): ``steps`` time steps of ``dt`` [s]; ``t (T,)`` sample
    times; ``state (B, n)`` :data:`STATE`; ``individuals (B,)`` fates; ``joints (n,)``
    :data:`JOINT`; ``settings (1,)`` :data:`SETTINGS`; ``reference (T, n)`` and, for RK4's
    half steps, ``midpoint (T-1, n)`` :data:`REFERENCE`; ``samples (B, T, n)`` :data:`SAMPLE`
    when recording; Pinocchio's ``q_pin (B, nq)``, ``v``, ``a``, ``tau`` and ``gravity (B, n)``.
    """

    def __init__(self, robot: Robot, gains: Gains, task: Task, pid: PIDConfig, config: SimConfig) -> None:
        dt = float(config.dt)
        steps = int(round(task.duration / dt))
        if steps < 1:
            raise ConfigError("dt", f"{dt} s is longer than the duration {task.duration} s")
        if abs(steps * dt - task.duration) > 1e-6 * task.duration:
            raise ConfigError("dt", f"duration {task.duration} s is not a whole number of steps of {dt} s")
        B, n = gains.batch, robot.n
        # Per sample and joint: the reference records (twice with RK4's half steps) and the
        # sampled reference; per individual and joint: the state; recorded trajectories.
        per_sample = (2 * REFERENCE.itemsize + 16) * n + 8
        recorded = B * n * SAMPLE.itemsize if config.record else 0
        check_memory(
            (steps + 1) * (per_sample + recorded) + B * n * (STATE.itemsize + 64),
            f"{task.duration:g} s at dt = {dt:g} s ({steps + 1:.3g} samples) x {B:,} individuals"
            + (" with recorded trajectories" if config.record else ""),
            "dt" if steps > 10**7 else "population",
        )
        self.robot, self.task, self.pid, self.config = robot, task, pid, config
        self.dt, self.steps = dt, steps
        self.B, self.n = B, n
        self.t = np.arange(steps + 1) * dt
        self.integrator = config.integrator
        #: The controller runs on the integrator's stages (RK4 with no control period) rather than
        #: sampled; one with a period (even of one step), behind sensor or actuator models, or of
        #: a digital controller's law is sampled and holds its torque over the period.
        ideal = pid.sensors.ideal and pid.actuator.ideal
        self.continuous_law = (
            config.integrator == "rk4" and pid.control_period is None and ideal and not pid.sampled_law
        )

        q_ref, v_ref = task.reference.sample(self.t)
        self.q_ref = np.ascontiguousarray(q_ref, dtype=float)
        self.v_ref = np.ascontiguousarray(v_ref, dtype=float)
        # A position actuator damps the joint's own velocity: its D term sees no reference.
        measured = pid.derivative == "measurement" or pid.law == "mjcf-position"
        self.reference = _reference(self.q_ref, np.zeros_like(self.v_ref) if measured else self.v_ref)
        self.reference["position_noise"], self.reference["velocity_noise"] = sensors.noise(
            pid.sensors, steps + 1, robot.n
        )
        if self.continuous_law:
            q_mid, v_mid = task.reference.sample(self.t[:-1] + 0.5 * dt)
            self.midpoint = _reference(q_mid, np.zeros_like(q_mid) if measured else v_mid)
        else:
            self.midpoint = self.reference[:1]

        self.dynamics = dynamics.BatchDynamics(robot.model, B, threads=config.threads)
        friction = np.asarray(robot.friction, dtype=float)
        cv = np.full(n, config.coulomb_velocity)
        if np.any(friction != 0):
            minv = robot.inverse_mass_matrix(task.q0)
            cv = dynamics.coulomb_velocities(friction, robot.damping, minv, dt, config.coulomb_velocity)
        plant_joints, plant = dynamics.joint_table(robot, cv)
        self.joints = np.zeros(n, dtype=JOINT)
        self.joints["plant"] = plant_joints
        self.joints["sensor"] = sensors.joints(pid.sensors, robot.joint_types)
        self.step_vector = self.q_ref[-1] - task.q0
        self.joints["goal"] = accumulators.goal(task.q0, self.q_ref[-1])

        self.settings = np.zeros(1, dtype=SETTINGS)
        self.settings["dt"] = dt
        self.settings["record"] = config.record
        self.settings["controller"] = controller.settings(pid, dt)
        self.settings["sensor"] = sensors.settings(pid.sensors)
        self.settings["actuator"] = actuators.settings(pid.actuator, dt)
        if not np.isfinite(robot.effort_limit).any():
            # Nothing to saturate at: the controller output is never clipped.
            self.settings["controller"]["saturate"] = 0
            self.settings["controller"]["anti_windup"] = 0
            self.settings["controller"]["conditional"] = 0
        self.settings["plant"] = plant
        self.settings["costs"] = accumulators.settings(config.integrals, config.max_velocity)
        self.costs_settings = self.settings["costs"]

        self.reset(gains)

    def reset(self, gains: Gains) -> None:
        """Start over from the task's initial state with these gains (the same batch size):
        everything that evolves is made anew; the reference, joints, settings and Pinocchio's
        models are kept. Tuning runs the same task every generation and reuses its rollouts."""
        if gains.batch != self.B or gains.n != self.n:
            shape = f"{gains.batch} x {gains.n}"
            raise ConfigError("gains", f"a rollout of {self.B} x {self.n} cannot take gains of {shape}")
        B, n, robot, task, pid = self.B, self.n, self.robot, self.task, self.pid
        self.state = np.zeros((B, n), dtype=STATE)
        self.state["q"] = task.q0
        self.state["controller"] = controller.initial_state(gains, pid, robot.effort_limit)
        costs, self.individuals = accumulators.initial(B, n, float(self.t[-1]))
        self.state["costs"] = costs

        # Pinocchio's arrays: C-ordered (B, .), whose transposes it reads and writes in place.
        self.q_pin = np.ascontiguousarray(robot.to_pin_q(np.tile(task.q0, (B, 1))))
        self.v = np.tile(np.asarray(task.v0, dtype=float), (B, 1))
        self.a = np.zeros((B, n))
        self.tau = np.zeros((B, n))
        self.gravity = np.zeros((B, n))
        self.samples = np.zeros((B, self.steps + 1, n) if self.config.record else (1, 1, 1), dtype=SAMPLE)
        #: Commands waiting out the sensor delay: a ring buffer of ``delay`` control instants.
        self.history = np.zeros((B, n, max(1, pid.sensors.delay)))
        #: The native loops' per-step scratch, kept between the pieces of a raced run.
        self.scratch: dict[str, np.ndarray] = {}
        #: Rows stopped before the horizon by :mod:`pidga.sim.early_stop` (their costs are bounds).
        self.stopped = np.zeros(B, dtype=bool)
