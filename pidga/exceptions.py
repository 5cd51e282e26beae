"""Exceptions raised by pidga: one root, one subclass per kind of mistake; and the checks of
configuration values that raise them.

Every layer may import this module (it imports nothing of pidga). Numbers from numpy
(``np.float32(1.0)``, ``np.int64(20)``) are accepted by :func:`real` and :func:`whole` and
stored as Python numbers; text, booleans, complex numbers and NaN are refused with a
:class:`ConfigError` that names the field and says what it accepts.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable
from typing import Any


class PidgaError(Exception):
    """Root of every error pidga raises on purpose.

    The CLI turns any ``PidgaError`` into a one-line message and exit code 2; anything else
    is a bug in pidga.
    """


class RobotError(PidgaError):
    """A robot description (URDF file, XML text or example-robot-data name) is unusable.

    Attributes:
        source: The file, robot name or ``"<urdf string>"`` the problem is in.
        problem: What is wrong with it.
    """

    def __init__(self, source: str, problem: str) -> None:
        self.source = source
        self.problem = problem
        super().__init__(f"{source}: {problem}")


class JointError(PidgaError):
    """A joint name is not in the model, or a joint cannot be controlled.

    Attributes:
        joint: The offending joint name.
        valid: The names that would have been accepted.
    """

    def __init__(self, joint: str, problem: str, valid: Iterable[str] = ()) -> None:
        self.joint = joint
        self.valid = tuple(valid)
        message = f"joint '{joint}': {problem}"
        if self.valid:
            message += f" (valid: {', '.join(self.valid)})"
        super().__init__(message)


class ConfigError(PidgaError):
    """A configuration value is out of range or of the wrong form.

    Attributes:
        field: The name of the option, as the user wrote it.
        problem: What is wrong, including the allowed form.
    """

    def __init__(self, field: str, problem: str) -> None:
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}")


class ResumeError(PidgaError):
    """A checkpoint cannot be resumed (missing, corrupt, or for another robot or config)."""


class WorkerError(PidgaError):
    """A worker process or the cluster evaluating a generation failed (died, or was lost).

    The run's last checkpoint is still valid: resume from it.
    """


class PidgaWarning(UserWarning):
    """Something pidga did differently from what the input describes (the CLI prints each one
    as ``pidga: warning: ...``)."""


def real(
    obj: Any,
    name: str,
    *,
    low: float | None = None,
    high: float | None = None,
    open_low: bool = False,
    allow_none: bool = False,
    unit: str = "",
) -> None:
    """Check ``obj.<name>`` is a finite real number in range and store it as a ``float``."""
    value = getattr(obj, name)
    if value is None and allow_none:
        return
    bound = _range_text(low, high, open_low) + (f" [{unit}]" if unit else "")
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(float(value)):
        raise ConfigError(name, f"must be a finite number{bound}, got {value!r}")
    f = float(value)
    if low is not None and (f < low or (open_low and f == low)) or high is not None and f > high:
        raise ConfigError(name, f"must be{bound}, got {f:g}")
    object.__setattr__(obj, name, f)


def whole(obj: Any, name: str, *, low: int | None = None, high: int | None = None, allow_none: bool = False) -> None:
    """Check ``obj.<name>`` is an integer in range and store it as an ``int``."""
    value = getattr(obj, name)
    if value is None and allow_none:
        return
    bound = _range_text(low, high, False)
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ConfigError(name, f"must be a whole number{bound}, got {value!r}")
    i = int(value)
    if (low is not None and i < low) or (high is not None and i > high):
        raise ConfigError(name, f"must be a whole number{bound}, got {i}")
    object.__setattr__(obj, name, i)


def _range_text(low: float | None, high: float | None, open_low: bool) -> str:
    if low is not None and high is not None:
        return f" in {'(' if open_low else '['}{low:g}, {high:g}]"
    if low is not None:
        return f" {'>' if open_low else '>='} {low:g}"
    if high is not None:
        return f" <= {high:g}"
    return ""
