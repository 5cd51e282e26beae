"""The closed loop linearized about a pose, exactly as :func:`pidga.sim.simulate.simulate` runs it.

About a pose ``q*`` held at rest (``v = 0``, the torque that holds it, ``G(q*)``), the plant
is Pinocchio's ABA linearized with its analytical derivatives (``computeABADerivatives``), with
the joints' viscous damping and the slope at rest of their smoothed Coulomb friction. The
controller is the law the simulator runs, with the parameters it reads (a :class:`Rollout` of
the same gains, task and settings is built to read them): PID with its integral, the
derivative filter, gravity feed-forward, the difference velocity, whole-period delays and the
actuator lag. What is not linear is left out, as in any small-signal analysis: saturation and
anti-windup (inactive in the linear region), the torque rate limit, encoder quantization and
noise.

Two kinds of loop, as in the simulator:

- **sampled** (semi-implicit Euler; RK4 with a control period, sensors, an actuator or a
  digital law): a discrete system at the control period ``T``: the controller acts at each
  control instant and its command is held over the ``T / dt`` physics steps, each the
  integrator's own step linearized (semi-implicit Euler, or RK4 with the torque held);
- **continuous** (RK4 with the ideal PID evaluated on its stages): the continuous closed loop,
  integrator state and derivative filter included (RK4 is its fourth-order discretization).

Either way a :class:`LinearLoop` is ``x+ = M x + G u`` (``dx/dt = M x + G u``) with the
commands reaching the actuators ``u = K x``: closed, ``x+ = (M + G K) x``; broken at joint
``j``'s actuator, its command is the output and the input is injected there instead.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from pidga.control.controller import PIDConfig
from pidga.control.gains import Gains
from pidga.control.laws import ROS2
from pidga.exceptions import ConfigError
from pidga.model.pinmodel import scratch_data
from pidga.model.robot import Robot
from pidga.sim.config import SimConfig
from pidga.sim.reference import Setpoint
from pidga.sim.rollout import Rollout
from pidga.sim.task import Task


@dataclass(frozen=True)
class LinearLoop:
    """One gain set's closed loop linearized about one pose.

    Attributes:
        M: Free transition of the state (plant with no actuator input, controller states
            driven by the measurement) ``(nx, nx)``: over one control period (sampled), or the
            continuous-time matrix (``period == 0``).
        G: Effect of the actuator inputs ``(nx, n)``.
        K: Commands reaching the actuators from the state ``(n, nx)``.
        period: Control period [s]; 0 for a continuous-time loop.
        dt: Physics step [s] (the continuous loop's RK4 step).
        pose: The pose ``q*`` ``(n,)``.
        joint_names: Joints, in order.
        states: A name per state entry (``"q:joint1"``, ``"v:joint1"``, ``"z:joint1"``, ...).
    """

    M: np.ndarray
    G: np.ndarray
    K: np.ndarray
    period: float
    dt: float
    pose: np.ndarray
    joint_names: tuple[str, ...]
    states: tuple[str, ...]

    @property
    def continuous(self) -> bool:
        return self.period == 0.0

    @property
    def closed(self) -> np.ndarray:
        """The closed loop's matrix ``M + G K``."""
        return self.M + self.G @ self.K

    def broken_at(self, j: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C)`` of the loop broken at joint ``j``'s actuator: the other joints closed,
        input injected at joint ``j``'s actuator, output joint ``j``'s command. The loop
        transfer function is ``L = -C (zI - A)^-1 B`` (``sI`` for a continuous loop)."""
        open_j = np.eye(self.K.shape[0])
        open_j[j, j] = 0.0
        return self.M + self.G @ open_j @ self.K, self.G[:, [j]], self.K[[j], :]

    def step_matrix(self) -> np.ndarray:
        """The closed loop's transition over one step of the simulator: one control period
        (sampled), or one RK4 step of ``dt`` (continuous)."""
        if not self.continuous:
            return self.closed
        return rk4_transition(self.closed, self.dt)


@dataclass(frozen=True)
class LoopFamily:
    """The loop about one pose for *any* gains: the gains enter only through the controller's
    output ``u = diag(kp) E + diag(ki) Z + diag(kd) D + Gq`` (rows ``(n, nx)`` of the state), so
    a whole population's loops are built from one family (:meth:`closed_batch`).

    Attributes:
        M0: The free transition without the controller's output ``(nx, nx)``.
        G: Effect of the actuator inputs ``(nx, n)``.
        E, Z, D, Gq: The error, integral, derivative and feed-forward rows ``(n, nx)``.
        delayed: The commands reach the actuators ``delay`` instants late: the output enters
            the delay line (rows ``line``) and the actuators read ``K_fixed``.
        line: Rows of the state receiving ``u`` (the first delay slot), or ``None``.
        K_fixed: The actuators' read-out with a delay, else ``None`` (then ``K = u``).
        period, dt, pose, joint_names, states: As in :class:`LinearLoop`.
    """

    M0: np.ndarray
    G: np.ndarray
    E: np.ndarray
    Z: np.ndarray
    D: np.ndarray
    Gq: np.ndarray
    line: slice | None
    K_fixed: np.ndarray | None
    period: float
    dt: float
    pose: np.ndarray
    joint_names: tuple[str, ...]
    states: tuple[str, ...]

    def output(self, kp: np.ndarray, ki: np.ndarray, kd: np.ndarray) -> np.ndarray:
        """The controller's output rows ``u`` ``(..., n, nx)`` for gains ``(..., n)``."""
        kp, ki, kd = (np.asarray(g, dtype=float)[..., :, None] for g in (kp, ki, kd))
        return kp * self.E + ki * self.Z + kd * self.D + self.Gq

    def loop(self, kp: np.ndarray, ki: np.ndarray, kd: np.ndarray) -> LinearLoop:
        """The :class:`LinearLoop` of one gain set ``(n,)`` each."""
        u = self.output(kp, ki, kd)
        M = self.M0.copy()
        if self.line is not None:
            M[self.line] = u
        K = u if self.K_fixed is None else self.K_fixed
        return LinearLoop(M, self.G, K, self.period, self.dt, self.pose, self.joint_names, self.states)

    def matrices(self, kp: np.ndarray, ki: np.ndarray, kd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(closed, K)`` of gains ``(P, n)`` each: the closed loops' matrices ``M + G K``
        ``(P, nx, nx)`` (per control period, or continuous) and their actuator read-outs
        ``(P, n, nx)``."""
        u = self.output(kp, ki, kd)
        M = np.broadcast_to(self.M0, u.shape[:1] + self.M0.shape).copy()
        if self.line is not None:
            M[:, self.line] = u
        K = u if self.K_fixed is None else np.broadcast_to(self.K_fixed, u.shape)
        return M + self.G[None] @ K, K

    def closed_batch(self, kp: np.ndarray, ki: np.ndarray, kd: np.ndarray) -> np.ndarray:
        """The closed loops' step matrices ``(P, nx, nx)`` of gains ``(P, n)`` each (one
        control period; one RK4 step of ``dt`` for a continuous loop)."""
        closed, _ = self.matrices(kp, ki, kd)
        if self.period:
            return closed
        return rk4_transition(closed, self.dt)


def _rk4_sum(A: np.ndarray, h: float) -> np.ndarray:
    """``S = sum_{k<4} (hA)^k / (k+1)!`` for ``A`` ``(..., nx, nx)``: classic RK4 on
    ``dx/dt = A x + B u`` with ``u`` held steps ``x+ = (I + hA S) x + h S B u``."""
    hA = h * A
    term = np.broadcast_to(np.eye(A.shape[-1]), A.shape)
    total = term.copy()
    for k in range(2, 5):
        term = term @ hA / k
        total = total + term
    return total


def rk4_transition(A: np.ndarray, h: float) -> np.ndarray:
    """Classic RK4's one-step matrix for ``dx/dt = A x`` (``A`` may be a stack)."""
    return np.eye(A.shape[-1]) + h * A @ _rk4_sum(A, h)


def plant_derivatives(robot: Robot, pose: np.ndarray, damping: np.ndarray) -> tuple[np.ndarray, ...]:
    """``(da/dq, da/dv, M^-1)`` at rest at ``pose`` holding it (``tau = G``), joint damping
    (viscous plus the friction's slope at rest) ``(n,)`` included in ``da/dv``."""
    model = robot.model
    data = scratch_data(model)
    q_pin = robot.to_pin_q(np.asarray(pose, dtype=float))
    v = np.zeros(model.nv)
    tau = pin.computeGeneralizedGravity(model, data, q_pin)
    pin.computeABADerivatives(model, data, q_pin, v, tau)
    minv = np.array(data.Minv)
    minv = np.triu(minv) + np.triu(minv, 1).T
    da_dq = np.array(data.ddq_dq)
    da_dv = np.array(data.ddq_dv) - minv * damping[None, :]
    return da_dq, da_dv, minv


def gravity_jacobian(robot: Robot, pose: np.ndarray) -> np.ndarray:
    """``dG/dq`` ``(n, n)`` at ``pose``: what gravity feed-forward adds to the loop."""
    model = robot.model
    data = scratch_data(model)
    q_pin = robot.to_pin_q(np.asarray(pose, dtype=float))
    return np.array(pin.computeGeneralizedGravityDerivatives(model, data, q_pin))


def linearize(
    robot: Robot,
    gains: Gains,
    pose: np.ndarray | None = None,
    controller: PIDConfig | None = None,
    sim: SimConfig | None = None,
    task: Task | None = None,
) -> LinearLoop:
    """The closed loop of one gain set linearized about ``pose`` (default: the task's target).

    Args:
        robot: The robot.
        gains: One gain set (a batch of one).
        pose: Joint positions ``q*`` ``(n,)`` [rad or m], held at rest.
        controller: PID options (default: the paper's plain PID).
        sim: Simulation settings (step, integrator).
        task: The task whose target is the default pose.
    """
    if gains.batch != 1:
        raise ConfigError("gains", f"linearize takes one gain set, got a batch of {gains.batch}")
    fam = family(robot, pose, controller, sim, task)
    ki = gains.ki[0] if (controller or PIDConfig()).law != "mjcf-position" else np.zeros(robot.n)
    return fam.loop(gains.kp[0], ki, gains.kd[0])


def family(
    robot: Robot,
    pose: np.ndarray | None = None,
    controller: PIDConfig | None = None,
    sim: SimConfig | None = None,
    task: Task | None = None,
) -> LoopFamily:
    """The loop about ``pose`` for any gains (see :func:`linearize` for the arguments). Under
    the ``"mjcf-position"`` law the caller zeroes Ki (MuJoCo's position actuator has none)."""
    n = robot.n
    if pose is None:
        pose = task.reference.sample(np.array([task.duration]))[0][0] if task is not None else robot.home
    pose = np.asarray(pose, dtype=float).reshape(n)
    controller = controller or PIDConfig()
    r, damping = _as_simulated(robot, pose, controller, sim or SimConfig())
    da_dq, da_dv, minv = plant_derivatives(robot, pose, damping)
    gq = gravity_jacobian(robot, pose) if controller.gravity_feedforward else np.zeros((n, n))
    return _build(r, da_dq, da_dv, minv, gq, pose, robot.joint_names)


def decoupled(
    robot: Robot, inertia: np.ndarray, controller: PIDConfig | None = None, sim: SimConfig | None = None
) -> LoopFamily:
    """Each joint alone, a pure inertia ``inertia[j]`` [kg*m^2 or kg] with its own damping and
    friction slope, run by the same controller, sensors, actuator and step as the simulator:
    the loops of :func:`family` without the coupling or gravity. Its joints' blocks are
    independent (the states of joint ``j`` are those labelled ``...:j``)."""
    controller = controller or PIDConfig()
    pose = robot.home
    r, damping = _as_simulated(robot, pose, controller, sim or SimConfig())
    minv = np.diag(1.0 / np.asarray(inertia, dtype=float))
    n = robot.n
    return _build(r, np.zeros((n, n)), -minv * damping[None, :], minv, np.zeros((n, n)), pose, robot.joint_names)


def _as_simulated(robot: Robot, pose: np.ndarray, controller: PIDConfig, sim: SimConfig) -> tuple[Rollout, np.ndarray]:
    """A rollout of these settings holding ``pose`` (its parameters: steps, filter and lag gains,
    Coulomb scales; the gains there do not matter) and the joints' damping as the loop sees it
    (viscous plus the smoothed friction's slope at rest) ``(n,)``."""
    n = robot.n
    hold = Task(pose, Setpoint(pose), duration=max(10 * sim.dt, 10 * (controller.control_period or 0.0)))
    ones = Gains.from_vector(np.ones(3 * n), n)
    r = Rollout(robot, ones, hold, controller, replace(sim, record=False))
    joints, cfg = r.joints["plant"], r.settings[0]
    plant = cfg["plant"]
    slope = np.where(plant["friction"] != 0, joints["friction"] / joints["coulomb_velocity"], 0.0)
    return r, np.where(plant["damping"] != 0, joints["damping"], 0.0) + slope


def _build(r, da_dq, da_dv, minv, gq, pose, names) -> LoopFamily:  # type: ignore[no-untyped-def]
    if r.continuous_law:
        return _continuous(r, da_dq, da_dv, minv, gq, pose, names)
    return _sampled(r, da_dq, da_dv, minv, gq, pose, names)


def _continuous(r, da_dq, da_dv, minv, gq, pose, names) -> LoopFamily:  # type: ignore[no-untyped-def]
    """``[q, v, z, (f)]`` in continuous time: ``dz/dt = e``, ``df/dt = (de - f) / T``."""
    n = len(names)
    ccfg = r.settings[0]["controller"]
    filt = bool(ccfg["filter"])
    nx = (4 if filt else 3) * n
    Q, V, Z, F = (slice(i * n, (i + 1) * n) for i in range(4))
    M = np.zeros((nx, nx))
    eye = np.eye(n)
    M[Q, V] = eye
    M[V, Q] = da_dq
    M[V, V] = da_dv
    M[Z, Q] = -eye  # dz/dt = e = -dq
    G = np.zeros((nx, n))
    G[V, :] = minv
    E, Zs, D, Gq = (np.zeros((n, nx)) for _ in range(4))
    E[:, Q] = -eye
    Zs[:, Z] = eye
    Gq[:, Q] = gq
    if filt:
        T = float(ccfg["filter_time_constant"])
        M[F, V] = -eye / T
        M[F, F] = -eye / T
        D[:, F] = eye
    else:
        D[:, V] = -eye
    labels = [f"{k}:{j}" for k in ("q", "v", "z", "f")[: nx // n] for j in names]
    return LoopFamily(M, G, E, Zs, D, Gq, None, None, 0.0, r.dt, pose, tuple(names), tuple(labels))


def _sampled(r, da_dq, da_dv, minv, gq, pose, names) -> LoopFamily:  # type: ignore[no-untyped-def]
    """At the control instants: ``[q, v, (applied), z, (f), (previous q), (delayed commands)]``."""
    n = len(names)
    cfg = r.settings[0]
    ccfg, scfg, acfg = cfg["controller"], cfg["sensor"], cfg["actuator"]
    dt, N, T = r.dt, int(ccfg["period_steps"]), float(ccfg["period"])
    eye, zero = np.eye(n), np.zeros((n, n))
    # One physics step of the plant [q, v] with the applied torque held.
    Ac = np.block([[zero, eye], [da_dq, da_dv]])
    Bc = np.vstack([zero, minv])
    if r.integrator == "euler":
        # v+ = v + dt a(q, v, tau); q+ = q + dt v+
        Sv = np.hstack([dt * da_dq, eye + dt * da_dv])
        Su_v = dt * minv
        Sx = np.vstack([np.hstack([eye, zero]) + dt * Sv, Sv])
        Su = np.vstack([dt * Su_v, Su_v])
    else:
        Sx, Su = rk4_transition(Ac, dt), dt * _rk4_sum(Ac, dt) @ Bc
    actuator = bool(acfg["on"])
    g = float(acfg["lag_gain"]) if actuator else 1.0
    # Plant with the actuator's state: applied = (1 - g) a_prev + g c, then the step.
    npl = 3 * n if actuator else 2 * n
    F = np.zeros((npl, npl))
    Gc = np.zeros((npl, n))
    F[: 2 * n, : 2 * n] = Sx
    Gc[: 2 * n] = Su * g
    if actuator:
        F[: 2 * n, 2 * n :] = Su * (1.0 - g)
        F[2 * n :, 2 * n :] = (1.0 - g) * eye
        Gc[2 * n :] = g * eye
    # Over one control period, the command held: Phi = F^N, Gamma = sum F^i Gc.
    Phi, Gam = np.eye(npl), np.zeros((npl, n))
    for _ in range(N):
        Gam = F @ Gam + Gc
        Phi = F @ Phi
    filt = bool(ccfg["filter"])
    diff = bool(scfg["on"]) and bool(scfg["difference"])
    delay = int(scfg["delay"]) if scfg["on"] else 0
    legacy = int(ccfg["law"]) == ROS2 and bool(ccfg["legacy"])  # Humble's ros2 PID: integral first
    blocks = ["q", "v"] + (["a"] if actuator else []) + ["z"] + (["f"] if filt else []) + (["p"] if diff else [])
    blocks += [f"d{i + 1}" for i in range(delay)]
    at = {name: slice(i * n, (i + 1) * n) for i, name in enumerate(blocks)}
    nx = len(blocks) * n
    # Measurement and controller, as linear maps of the state at a control instant.
    e = np.zeros((n, nx))
    e[:, at["q"]] = -eye  # e = q_ref - q_measured
    de = np.zeros((n, nx))
    if diff:
        de[:, at["q"]] = -eye / T  # v_measured = (q - previous) / T
        de[:, at["p"]] = eye / T
    else:
        de[:, at["v"]] = -eye
    M = np.zeros((nx, nx))
    if filt:
        alpha = float(ccfg["filter_alpha"])
        f_new = (1.0 - alpha) * _pick(at["f"], nx, n) + alpha * de
        M[at["f"]] = f_new
        d_used = f_new
    else:
        d_used = de
    z = _pick(at["z"], nx, n)
    z_new = z + T * e
    M[at["z"]] = z_new
    Gq = np.zeros((n, nx))
    Gq[:, at["q"]] = gq  # gravity feed-forward reads the true position
    if diff:
        M[at["p"], at["q"]] = eye
    line, K = None, None
    if delay:
        K = _pick(at[f"d{delay}"], nx, n)  # the command computed `delay` instants ago
        line = at["d1"]
        for i in range(1, delay):
            M[at[f"d{i + 1}"], at[f"d{i}"]] = eye
    # The plant over the period from the free state, and its input.
    P = slice(0, npl)
    M[P, P] = Phi
    G = np.zeros((nx, n))
    G[P] = Gam
    labels = [f"{b}:{j}" for b in blocks for j in names]
    return LoopFamily(M, G, e, z_new if legacy else z, d_used, Gq, line, K, T, dt, pose, tuple(names), tuple(labels))


def _pick(block: slice, nx: int, n: int) -> np.ndarray:
    """The ``(n, nx)`` selector of a block of the state."""
    out = np.zeros((n, nx))
    out[:, block] = np.eye(n)
    return out
