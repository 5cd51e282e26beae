"""The task a controller is judged on: start state, reference motion and horizon."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pidga.control.controller import PIDConfig
from pidga.exceptions import ConfigError, real
from pidga.model.robot import Robot
from pidga.sim.reference import Reference, Setpoint

#: Default step of each controlled joint for robots without a preset [rad] and [m].
DEFAULT_STEP_ROTATION = 0.5
DEFAULT_STEP_TRANSLATION = 0.05
#: Default horizon for robots without a preset [s] (at least; see :func:`default_task`).
DEFAULT_DURATION = 3.0
#: Fraction of each joint's range the default target keeps from its limits.
POSITION_MARGIN = 0.05
#: Fraction of the velocity and (estimated) acceleration limits the default move may use.
LIMIT_MARGIN = 0.5
#: The joint speed a default move is timed for where the model gives none (an MJCF file has no
#: velocity limits; a URDF may leave them out) [rad/s] and [m/s]: about a collaborative arm's
#: (Panda 2.2-2.6 rad/s, UR5 3.1 rad/s).
DEFAULT_VELOCITY_ROTATION = 2.0
DEFAULT_VELOCITY_TRANSLATION = 0.2
#: Shortest default move [s], and the time given after it to settle [s].
MIN_MOVE_TIME = 0.5
SETTLE_TIME = 1.5
#: Peak velocity and acceleration of the quintic ``10 s^3 - 15 s^4 + 6 s^5`` per unit distance
#: and move time: ``15/8 d/T`` at mid-move, ``10/sqrt(3) d/T^2`` at ``s = (3 - sqrt(3))/6``.
QUINTIC_PEAK_VELOCITY = 15.0 / 8.0
QUINTIC_PEAK_ACCELERATION = 10.0 / math.sqrt(3.0)


@dataclass(frozen=True)
class Task:
    """Start state, reference and horizon of a closed-loop run.

    Attributes:
        q0: Initial joint positions ``(n,)`` [rad or m].
        reference: The motion to follow (e.g. :class:`~pidga.sim.reference.Setpoint`).
        duration: Horizon [s]; the paper's eq. (5) integrates to infinity, 5 s stands in.
        v0: Initial joint velocities ``(n,)`` [rad/s or m/s]; default at rest.
    """

    q0: np.ndarray
    reference: Reference
    duration: float
    v0: np.ndarray | None = None

    def __post_init__(self) -> None:
        q0 = np.atleast_1d(np.asarray(self.q0, dtype=float)).copy()
        if q0.ndim != 1 or not np.all(np.isfinite(q0)):
            raise ConfigError("q0", "must be finite numbers, one per joint")
        object.__setattr__(self, "q0", q0)
        if not isinstance(self.reference, Reference):
            raise ConfigError("reference", f"must have .n and .sample(t), got {type(self.reference).__name__}")
        if self.reference.n != q0.size:
            raise ConfigError("target", f"has {self.reference.n} values but q0 has {q0.size}")
        real(self, "duration", low=0.0, open_low=True, unit="s")
        v0 = np.zeros_like(q0) if self.v0 is None else np.atleast_1d(np.asarray(self.v0, dtype=float)).copy()
        if v0.shape != q0.shape or not np.all(np.isfinite(v0)):
            raise ConfigError("v0", f"must be {q0.size} finite numbers")
        object.__setattr__(self, "v0", v0)

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q0.size)

    @classmethod
    def step(cls, q0: Sequence[float] | np.ndarray, target: Sequence[float] | np.ndarray, duration: float) -> Task:
        """A held setpoint from rest: the paper's kind of task."""
        return cls(
            q0=np.asarray(q0, dtype=float), reference=Setpoint(np.asarray(target, dtype=float)), duration=duration
        )

    def describe(self) -> str:
        """One line saying what the task is (for tables and reports)."""
        ref = self.reference
        kind = type(ref).__name__
        if kind == "Setpoint":
            what = "step to the target, held"
        elif kind == "QuinticMove":
            what = f"quintic move to the target over {ref.move_time:g} s, then held"  # type: ignore[attr-defined]
        else:
            what = f"{kind} reference"
        return f"{what}; {self.duration:g} s"

    def check(self, robot: Robot) -> None:
        """Refuse a task that does not fit the robot: wrong sizes, or outside the joint limits."""
        if self.n != robot.n:
            raise ConfigError("q0", f"needs {robot.n} values for joints {', '.join(robot.joint_names)}, got {self.n}")
        check_within_limits(robot, self.q0, "q0")
        target = getattr(self.reference, "target", None)
        if target is not None:
            check_within_limits(robot, np.asarray(target), "target")


#: What each law stands for on the robot, for the words of :func:`wrap_notes`.
TARGETS = {
    "paper": "Drake's PidController (law paper)",
    "mjcf-position": "a MuJoCo position actuator given the target angle",
    "ros2-jtc": "ros2_control (angle_wraparound)",
}


def wrap_notes(robot: Robot, task: Task, controller: PIDConfig, dt: float = 1e-3) -> list[str]:
    """One line per continuous joint whose error is more than pi at some instant (a step, or a
    reference that jumps), where a controller that wraps the error and one that does not turn
    the joint opposite ways: what pidga simulated for ``controller``'s target, and what the
    other kind would do."""
    continuous = np.asarray(robot.continuous, dtype=bool)
    if not continuous.any():
        return []
    steps = max(1, int(round(task.duration / dt)))
    q_ref, _ = task.reference.sample(np.arange(steps + 1) * (task.duration / steps))
    jumps = np.vstack([q_ref[:1] - task.q0, np.diff(q_ref, axis=0)])
    out = []
    for j in np.flatnonzero(continuous):
        k = int(np.argmax(np.abs(jumps[:, j])))
        jump = float(jumps[k, j])
        if abs(jump) <= math.pi:
            continue
        short = (jump + math.pi) % (2 * math.pi) - math.pi
        ways = {True: f"{short:+.3g} rad (the short way)", False: f"{jump:+.3g} rad (the long way)"}
        wrapping = controller.wraps
        other = TARGETS["ros2-jtc"] if not wrapping else f"{TARGETS['mjcf-position']} or Drake's PidController"
        out.append(
            f"joint {robot.joint_names[j]} is continuous and its reference jumps {jump:+.3g} rad at "
            f"t = {k * task.duration / steps:g} s: {TARGETS[controller.law]} "
            f"{'wraps' if wrapping else 'does not wrap'} the error, so the joint turns {ways[wrapping]}, as pidga "
            f"simulates; {other} would turn it {ways[not wrapping]}"
        )
    return out


def check_within_limits(robot: Robot, q: np.ndarray, field: str, tol: float = 1e-9) -> None:
    """Raise :class:`ConfigError` naming the first joint of ``q`` outside its position limits."""
    q = np.asarray(q, dtype=float)
    if q.shape != (robot.n,):
        raise ConfigError(field, f"needs {robot.n} values for joints {', '.join(robot.joint_names)}, got {q.size}")
    for j, name in enumerate(robot.joint_names):
        if q[j] < robot.lower[j] - tol or q[j] > robot.upper[j] + tol:
            raise ConfigError(
                field, f"joint '{name}' = {q[j]:g} is outside its limits [{robot.lower[j]:g}, {robot.upper[j]:g}]"
            )


def _default_target(robot: Robot, q0: np.ndarray) -> np.ndarray:
    """+0.5 rad (+0.05 m) per joint, negative where the limit is closer, at most a quarter of
    the range, and kept :data:`POSITION_MARGIN` of the range inside the limits."""
    target = q0.copy()
    for j, kind in enumerate(robot.joint_types):
        step = DEFAULT_STEP_TRANSLATION if kind == "prismatic" else DEFAULT_STEP_ROTATION
        lo, hi = robot.lower[j], robot.upper[j]
        if np.isfinite(lo) and np.isfinite(hi):
            step = min(step, 0.25 * (hi - lo))
            lo, hi = lo + POSITION_MARGIN * (hi - lo), hi - POSITION_MARGIN * (hi - lo)
        if q0[j] + step <= hi:
            target[j] = q0[j] + step
        else:
            target[j] = min(max(q0[j] - step, lo), q0[j])
    return target


def step_task(robot: Robot, duration: float = DEFAULT_DURATION) -> Task:
    """A held step of every controlled joint from the home pose (pidga 0.1's default task):
    the target of :func:`default_task`, reached at once."""
    q0 = robot.clip_to_limits(robot.home.astype(float))
    return Task.step(q0, _default_target(robot, q0), duration)


def acceleration_limits(robot: Robot, q: Sequence[np.ndarray]) -> np.ndarray:
    """Estimated joint acceleration limits [rad/s^2 or m/s^2]: what the effort limit leaves
    after gravity (at worst over the poses ``q``, at least a tenth of the limit), divided by the
    joint's own inertia ``M_jj``; ``inf`` for a joint without an effort limit. URDFs carry no
    acceleration limits; this is what the drive can give the joint alone."""
    gravity = np.max([np.abs(robot.gravity(x)) for x in q], axis=0)
    inertia = np.min([robot.joint_inertia(x) for x in q], axis=0)
    effort = np.asarray(robot.effort_limit, dtype=float)
    with np.errstate(invalid="ignore"):
        spare = np.where(np.isfinite(effort), np.maximum(effort - gravity, 0.1 * effort), np.inf)
    return spare / np.maximum(inertia, 1e-12)


def move_time(robot: Robot, q0: np.ndarray, target: np.ndarray, margin: float = LIMIT_MARGIN) -> float:
    """Shortest quintic move time [s] from ``q0`` to ``target`` whose peak velocity
    (``15/8 d/T``) and peak acceleration (``10/sqrt(3) d/T^2``) stay within ``margin`` times each
    joint's velocity limit and estimated acceleration limit (:func:`acceleration_limits`); at
    least :data:`MIN_MOVE_TIME`, rounded up to 10 ms. A joint without a velocity limit is timed
    for :data:`DEFAULT_VELOCITY_ROTATION` (or ``_TRANSLATION``), so one arm gets one task whether
    it comes as a URDF with limits or as an MJCF file without."""
    distance = np.abs(np.asarray(target, dtype=float) - np.asarray(q0, dtype=float))
    limit = np.asarray(robot.velocity_limit, dtype=float)
    stated = np.array([DEFAULT_VELOCITY_TRANSLATION if k == "prismatic" else DEFAULT_VELOCITY_ROTATION
                       for k in robot.joint_types])  # fmt: skip
    velocity = margin * np.where(np.isfinite(limit) & (limit > 0), limit, stated)
    accel = margin * acceleration_limits(robot, [np.asarray(q0, float), np.asarray(target, float)])
    with np.errstate(divide="ignore", invalid="ignore"):
        t_v = np.where(distance > 0, QUINTIC_PEAK_VELOCITY * distance / velocity, 0.0)
        t_a = np.where(distance > 0, np.sqrt(QUINTIC_PEAK_ACCELERATION * distance / accel), 0.0)
    needed = max(MIN_MOVE_TIME, float(np.nanmax(np.concatenate([t_v, t_a, [0.0]]))))
    return math.ceil(needed * 100.0 - 1e-9) / 100.0


def default_task(robot: Robot, duration: float | None = None) -> Task:
    """A smooth point-to-point move of every controlled joint from the home pose, then held.

    The target is :func:`step_task`'s (+0.5 rad or +0.05 m per joint, inside the limits by
    :data:`POSITION_MARGIN` of the range); the move is a quintic (zero velocity and
    acceleration at both ends) timed by :func:`move_time` so that the reference uses at most
    half of each joint's velocity limit and estimated acceleration limit. The horizon is the
    move plus :data:`SETTLE_TIME`, at least :data:`DEFAULT_DURATION`, unless ``duration`` is given.
    """
    from pidga.sim.reference import QuinticMove

    q0 = robot.clip_to_limits(robot.home.astype(float))
    target = _default_target(robot, q0)
    t_move = move_time(robot, q0, target)
    horizon = max(DEFAULT_DURATION, t_move + SETTLE_TIME) if duration is None else duration
    return Task(q0=q0, reference=QuinticMove(q0, target, t_move), duration=horizon)


def retarget(robot: Robot, base: Task, q0: np.ndarray, target: np.ndarray, duration: float | None = None) -> Task:
    """``base``'s kind of task from ``q0`` to ``target``: a held step stays a step; a quintic
    move is re-timed for the new distance (:func:`move_time`) and, unless ``duration`` is
    given, its horizon grown to fit the move plus :data:`SETTLE_TIME`."""
    from pidga.sim.reference import QuinticMove

    if not isinstance(base.reference, QuinticMove):
        return Task.step(q0, target, base.duration if duration is None else duration)
    t_move = move_time(robot, q0, target)
    horizon = max(base.duration, t_move + SETTLE_TIME) if duration is None else duration
    return Task(q0=np.asarray(q0, float), reference=QuinticMove(q0, target, t_move), duration=horizon)
