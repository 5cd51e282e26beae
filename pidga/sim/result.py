"""What a batched simulation gives: :class:`SimResult`, plain arrays, batch first.

Plots, the viewer, metrics and JSON only read it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, repr=False)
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

    def __repr__(self) -> str:
        """One line: batch, samples, joints, step, ISE range and how many diverged."""
        ise = [float(x) for x in self.ise]
        return (f"SimResult({self.batch} x {self.t.size} samples x {len(self.joint_names)} joints, dt {self.dt:g} s, "
                f"ISE {min(ise):.4g}..{max(ise):.4g}, {int(self.diverged.sum())} diverged)")  # fmt: skip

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
