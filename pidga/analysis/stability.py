"""Stability of a gain set over a task: the loop linearized at the poses it passes through.

:func:`analyze` linearizes the closed loop (:mod:`pidga.analysis.linear`) at poses along the
task's reference (from the start to the target) and at the held target, and keeps the worst:
the largest spectral radius and least damping ratio with the mode they belong to, and per
joint the smallest gain, phase and delay margins. :class:`Requirements` says what a gain set
must meet; the verdict is ``"unstable"`` (a pole outside the unit circle), ``"marginal"``
(stable, but a requirement is not met) or ``"ok"``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pidga.analysis.linear import linearize
from pidga.analysis.margins import joint_margins, poles
from pidga.control.controller import PIDConfig
from pidga.control.gains import Gains
from pidga.exceptions import ConfigError, real
from pidga.model.robot import Robot
from pidga.sim.config import SimConfig
from pidga.sim.task import Task

#: Fractions of the way from the start to the target at which the loop is linearized.
POSE_FRACTIONS = (0.0, 0.5, 1.0)
#: Margins (a frequency sweep per joint, cubic in the loop's size) are computed for robots of
#: at most this many joints; beyond, the poles and the long horizon judge the loop alone.
MAX_MARGIN_JOINTS = 16


@dataclass(frozen=True)
class Requirements:
    """What a gain set's loop must meet (MATLAB's PID Tuner designs for 60 degrees of phase
    margin; 45 degrees and 6 dB are a common floor for a drive).

    Attributes:
        min_phase_margin: Phase margin of every joint's loop [deg].
        min_gain_margin: Upper gain margin of every joint's loop [dB].
        min_damping: Damping ratio of every closed-loop pole (0: just stable).
    """

    min_phase_margin: float = 45.0
    min_gain_margin: float = 6.0
    min_damping: float = 0.0

    def __post_init__(self) -> None:
        real(self, "min_phase_margin", low=0.0, high=180.0, unit="deg")
        real(self, "min_gain_margin", low=0.0, unit="dB")
        real(self, "min_damping", low=0.0, high=1.0)


@dataclass(frozen=True)
class Stability:
    """The worst over the analysed poses of one gain set's loop.

    Attributes:
        label: The gain set's name.
        joint_names: Joints, in order.
        spectral_radius: Largest pole modulus of the step matrix (< 1: stable).
        growth_rate: Largest real part of the poles' continuous equivalents [1/s].
        least_damping: Smallest damping ratio of any pole.
        least_damped_hz: Natural frequency of that pole [Hz].
        mode_joints: The joints that pole's mode moves most.
        worst_pose: The pose where the spectral radius is largest ``(n,)``.
        gain_margin_db, phase_margin_deg, delay_margin_s: Per joint ``(n,)``, the smallest over
            the poses (``inf``: no crossing).
        crossover_hz: Per joint, the gain crossover at the pose of the smallest phase margin.
        poses: How many poses were analysed (on each model).
        models: How many models (the nominal one, and a robust run's scenario models).
        margin_models: On how many of them (the first) the margins were judged.
        margins_computed: Whether the margins were computed (see :data:`MAX_MARGIN_JOINTS`).
        verdict: ``"ok"``, ``"marginal"`` or ``"unstable"``.
        failures: What fails, one line each (empty when ``ok``).
        requirements: What was asked for.
    """

    label: str
    joint_names: tuple[str, ...]
    spectral_radius: float
    growth_rate: float
    least_damping: float
    least_damped_hz: float
    mode_joints: tuple[str, ...]
    worst_pose: np.ndarray
    gain_margin_db: np.ndarray
    phase_margin_deg: np.ndarray
    delay_margin_s: np.ndarray
    crossover_hz: np.ndarray
    poses: int
    verdict: str
    margins_computed: bool = True
    failures: tuple[str, ...] = ()
    requirements: Requirements = field(default_factory=Requirements)
    models: int = 1
    margin_models: int = 1

    @property
    def ok(self) -> bool:
        return self.verdict == "ok"

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (non-finite margins as ``None``: no crossing)."""

        def num(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        per_joint = {
            name: {
                "gain_margin_db": num(self.gain_margin_db[j]),
                "phase_margin_deg": num(self.phase_margin_deg[j]),
                "delay_margin_s": num(self.delay_margin_s[j]),
                "crossover_hz": num(self.crossover_hz[j]),
            }
            for j, name in enumerate(self.joint_names)
        }
        return {
            "label": self.label,
            "verdict": self.verdict,
            "failures": list(self.failures),
            "spectral_radius": self.spectral_radius,
            "growth_rate": self.growth_rate,
            "least_damping": self.least_damping,
            "least_damped_hz": self.least_damped_hz,
            "mode_joints": list(self.mode_joints),
            "worst_pose": self.worst_pose.tolist(),
            "poses": self.poses,
            "models": self.models,
            "margin_models": self.margin_models,
            "margins_computed": self.margins_computed,
            "joints": per_joint,
            "requirements": {
                "min_phase_margin_deg": self.requirements.min_phase_margin,
                "min_gain_margin_db": self.requirements.min_gain_margin,
                "min_damping": self.requirements.min_damping,
            },
        }


def task_poses(task: Task, fractions: tuple[float, ...] = POSE_FRACTIONS) -> np.ndarray:
    """Poses ``(P, n)`` along the task: from the start to the final target, and the reference
    itself at evenly spaced times (a moving reference that is not a straight line)."""
    times = np.linspace(0.0, task.duration, len(fractions))
    q_ref, _ = task.reference.sample(times)
    target = q_ref[-1]
    line = task.q0[None, :] + np.asarray(fractions)[:, None] * (target - task.q0)[None, :]
    poses = np.vstack([line, q_ref])
    _, keep = np.unique(np.round(poses, 9), axis=0, return_index=True)
    return poses[np.sort(keep)]


def analyze(
    robot: Robot,
    gains: Gains,
    task: Task,
    controller: PIDConfig | None = None,
    sim: SimConfig | None = None,
    requirements: Requirements | None = None,
    label: str = "gains",
    margins: bool | None = None,
    models: Sequence[Robot] | None = None,
    margin_models: int | None = None,
) -> Stability:
    """The stability and margins of one gain set over the poses of ``task``, on ``robot`` and
    on every model of ``models`` (a robust run's scenario models; the worst over all stands),
    the margins on the first ``margin_models`` of them only when given (the nominal model: a
    robust run's default, :attr:`pidga.tuning.robust.RobustConfig.margins_on`).

    With ``margins=False`` only the poles are computed (a cheap stability test: margins are
    reported as ``nan`` and not judged); the default computes them up to
    :data:`MAX_MARGIN_JOINTS` joints.
    """
    if margins is None:
        margins = robot.n <= MAX_MARGIN_JOINTS
    controller = controller or PIDConfig()
    sim = sim or SimConfig()
    requirements = requirements or Requirements()
    if gains.batch != 1:
        raise ConfigError("gains", f"analyze takes one gain set, got a batch of {gains.batch}")
    n = robot.n
    worst = None
    gm = np.full(n, math.inf)
    pm = np.full(n, math.inf)
    dm = np.full(n, math.inf)
    wc = np.full(n, math.nan)
    all_poses = task_poses(task)
    damping = math.inf
    every = list(models or [robot])
    cases = [(i, model, pose) for i, model in enumerate(every) for pose in all_poses]
    judged = len(every) if margin_models is None else margin_models
    for i, model, pose in cases:
        loop = linearize(model, gains, pose, controller, sim, task)
        p = poles(loop)
        damping = min(damping, p.least_damping)
        if worst is None or p.spectral_radius > worst[0].spectral_radius:
            worst = (p, pose)
        if not margins or i >= judged:
            continue
        for j in range(n):
            m = joint_margins(loop, j)
            gm[j] = min(gm[j], m.gain_margin_db)
            dm[j] = min(dm[j], m.delay_margin_s)
            if m.phase_margin_deg < pm[j]:
                pm[j] = m.phase_margin_deg
                wc[j] = math.nan if m.crossover_hz is None else m.crossover_hz
    assert worst is not None
    p, pose = worst
    if not margins:
        gm[:] = pm[:] = dm[:] = math.nan
    failures = []
    if not p.stable:
        joints = ", ".join(p.mode_joints)
        failures.append(f"unstable: a pole at |z| = {p.spectral_radius:.4f} > 1 (mode of {joints})")
    if damping < requirements.min_damping:
        failures.append(f"least damping ratio {damping:.3f} < {requirements.min_damping:g}")
    for j, name in enumerate(robot.joint_names):
        if margins and pm[j] < requirements.min_phase_margin:
            failures.append(f"{name}: phase margin {pm[j]:.1f} deg < {requirements.min_phase_margin:g}")
        if margins and gm[j] < requirements.min_gain_margin:
            failures.append(f"{name}: gain margin {gm[j]:.1f} dB < {requirements.min_gain_margin:g}")
    verdict = "unstable" if not p.stable else ("marginal" if failures else "ok")
    return Stability(
        label=label,
        joint_names=robot.joint_names,
        spectral_radius=p.spectral_radius,
        growth_rate=p.growth_rate,
        least_damping=damping,
        least_damped_hz=p.least_damped_hz,
        mode_joints=p.mode_joints,
        worst_pose=np.asarray(pose, dtype=float),
        gain_margin_db=gm,
        phase_margin_deg=pm,
        delay_margin_s=dm,
        crossover_hz=wc,
        poses=len(all_poses),
        models=len(every),
        margin_models=judged,
        verdict=verdict,
        margins_computed=bool(margins),
        failures=tuple(failures),
        requirements=requirements,
    )
