"""The task a controller is judged on: start state, reference motion and horizon."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .checks import real
from .exceptions import ConfigError
from .reference import Reference, Setpoint
from .robot import Robot

#: Default step of each controlled joint for robots without a preset [rad] and [m].
DEFAULT_STEP_ROTATION = 0.5
DEFAULT_STEP_TRANSLATION = 0.05
#: Default horizon for robots without a preset [s].
DEFAULT_DURATION = 3.0


@dataclass(frozen=True)
class Task:
    """Start state, reference and horizon of a closed-loop run.

    Attributes:
        q0: Initial joint positions ``(n,)`` [rad or m].
        reference: The motion to follow (e.g. :class:`~pidga.reference.Setpoint`).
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

    def check(self, robot: Robot) -> None:
        """Refuse a task that does not fit the robot: wrong sizes, or outside the joint limits."""
        if self.n != robot.n:
            raise ConfigError("q0", f"needs {robot.n} values for joints {', '.join(robot.joint_names)}, got {self.n}")
        check_within_limits(robot, self.q0, "q0")
        target = getattr(self.reference, "target", None)
        if target is not None:
            check_within_limits(robot, np.asarray(target), "target")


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


def default_task(robot: Robot, duration: float = DEFAULT_DURATION) -> Task:
    """A step of every controlled joint from the home pose that stays inside the limits.

    Each revolute or continuous joint steps by +0.5 rad and each prismatic joint by +0.05 m,
    turned to a negative step where the positive one would leave the range, and shrunk to a
    quarter of the range for joints whose range is smaller than that.
    """
    q0 = robot.clip_to_limits(robot.home.astype(float))
    target = q0.copy()
    for j, kind in enumerate(robot.joint_types):
        step = DEFAULT_STEP_TRANSLATION if kind == "prismatic" else DEFAULT_STEP_ROTATION
        lo, hi = robot.lower[j], robot.upper[j]
        if np.isfinite(lo) and np.isfinite(hi):
            step = min(step, 0.25 * (hi - lo))
        if q0[j] + step <= hi:
            target[j] = q0[j] + step
        else:
            target[j] = max(q0[j] - step, lo)
    return Task.step(q0, target, duration)
