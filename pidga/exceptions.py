"""Exceptions raised by pidga: one root, one subclass per kind of mistake."""

from __future__ import annotations

from collections.abc import Iterable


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
