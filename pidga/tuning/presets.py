"""Presets: the paper's study, and documented defaults for any other robot.

A preset bundles what a user would otherwise have to know: the task, the baseline gains to
compare against, and (for tuning) the gain bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from pidga.control.controller import Gains, PIDConfig
from pidga.model.robot import Robot, load_robot
from pidga.sim.config import SimConfig
from pidga.sim.task import Task, default_task


def _shipped_urdf(name: str) -> Path:
    """Path of a URDF from the repository's ``urdf/`` (installed as package data ``pidga.robots``)."""
    beside = Path(__file__).resolve().parents[2] / "urdf" / name
    if beside.is_file():  # a source checkout or an editable install
        return beside
    return Path(str(resources.files("pidga.robots").joinpath(name)))


#: The paper's arm, shipped with pidga.
PAPER_URDF = _shipped_urdf("two_link_arm.urdf")
#: Paper, section 4.1: start hanging (q1 = pi) with the elbow bent, at rest.
PAPER_Q0 = (math.pi, math.pi / 2)
#: Paper, section 4.1: held setpoint.
PAPER_TARGET = (math.pi / 2, math.pi)
#: The paper gives no horizon; 5 s lets both gain sets settle (FACTS.md).
PAPER_DURATION = 5.0
PAPER_DT = 1e-3
#: PID1, the paper's hand-picked gains from its reference [9]: Kp1, Ki1, Kd1, Kp2, Ki2, Kd2.
PAPER_PID1 = (30.0, 20.0, 12.0, 32.0, 30.0, 22.0)
#: The GA gains printed in the text of the paper's section 4.3 (its Table 1 is garbled).
PAPER_GA = (97.47, 98.05, 13.46, 98.52, 70.24, 12.15)
#: What the paper's GA gains are called beside PID1 (``pidga tune`` and ``pidga reproduce``).
PAPER_GA_LABEL = "paper GA"
#: Every gain the paper reports lies in [0, 100].
PAPER_BOUNDS = (0.0, 100.0)
PAPER_WHY = "the paper's box [0, 100]"

#: Smallest default step [s] :func:`default_dt` picks.
MIN_DEFAULT_DT = 1e-6
#: Closed-loop bandwidth [rad/s] of the default gains for robots without a preset.
DEFAULT_BANDWIDTH = 10.0
#: Upper bounds of a joint no gain stabilizes at its lightest pose: this many default gains.
FALLBACK_FACTOR = 5.0


@dataclass(frozen=True)
class Preset:
    """A robot with its task, baseline gains and tuning bounds.

    Attributes:
        name: Short name (``"paper"`` or the robot's source).
        robot: The robot.
        task: The task to simulate or tune on.
        baseline: Gains to compare against (a batch of one).
        baseline_label: What the baseline is called in tables (e.g. ``"PID1"``).
        lower: Lower gain bounds ``(n, 3)`` for ``(Kp, Ki, Kd)`` per joint.
        upper: Upper gain bounds ``(n, 3)``.
        dt: Default physics step [s].
        stability: How a tune treats stability by default (:data:`pidga.tuning.screening.STABILITY`):
            ``"margins"`` for every robot, the paper's arm too (``pidga reproduce`` runs the
            paper's own objective, ``"off"``: ISE alone, the margins only reported).
        why: What set each joint's upper bounds ``(n, 3)`` (:class:`pidga.tuning.bounds.PhysicalBounds`),
            said when a tuned gain ends on one.
    """

    name: str
    robot: Robot
    task: Task
    baseline: Gains
    baseline_label: str
    lower: np.ndarray
    upper: np.ndarray
    dt: float = PAPER_DT
    stability: str = "margins"
    why: tuple[tuple[str, str, str], ...] = ()


def paper_robot() -> Robot:
    """The paper's two-link arm from the URDF that ships with pidga."""
    return load_robot(PAPER_URDF)


def paper_task() -> Task:
    """The paper's task: from ``q0 = [pi, pi/2]`` at rest, hold ``[pi/2, pi]`` for 5 s."""
    return Task.step(PAPER_Q0, PAPER_TARGET, PAPER_DURATION)


def paper_preset() -> Preset:
    """The paper's study: its arm, task, PID1 baseline and the [0, 100] gain box."""
    robot = paper_robot()
    n = robot.n
    return Preset(
        name="paper",
        robot=robot,
        task=paper_task(),
        baseline=Gains.from_vector(PAPER_PID1, n),
        baseline_label="PID1",
        lower=np.full((n, 3), PAPER_BOUNDS[0]),
        upper=np.full((n, 3), PAPER_BOUNDS[1]),
        why=((PAPER_WHY,) * 3,) * n,
    )


def default_gains(robot: Robot, q: np.ndarray | None = None, bandwidth: float = DEFAULT_BANDWIDTH) -> Gains:
    """Baseline PID gains for a robot without a preset: a triple pole at ``-bandwidth``.

    Each joint is treated as a decoupled inertia ``m = M_jj(q)`` (the diagonal of Pinocchio's
    mass matrix at ``q``, default the home pose, which holds the joint's armature). Placing the three
    closed-loop poles of ``m s^3 + Kd s^2 + Kp s + Ki`` at ``-w`` gives
    ``Kp = 3 w^2 m``, ``Ki = w^3 m``, ``Kd = 3 w m``.
    """
    q = robot.home if q is None else np.asarray(q, dtype=float)
    inertia = robot.joint_inertia(q)
    inertia = np.maximum(inertia, 1e-6)
    w = float(bandwidth)
    return Gains(kp=3 * w**2 * inertia, ki=w**3 * inertia, kd=3 * w * inertia)


def default_bounds(
    robot: Robot, controller: PIDConfig | None = None, sim: SimConfig | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Gain bounds ``(lower, upper)``, each ``(n, 3)``, for a robot without a preset: from what
    each joint can bear at the loop's rate (:func:`pidga.tuning.bounds.physical_bounds`: the
    stability limit at its lightest inertia, the effort limit, the friction to hold). A joint
    no gain stabilizes at its lightest pose keeps :data:`FALLBACK_FACTOR` times its
    :func:`default_gains` (the box before bounds came from physics)."""
    b = _physical(robot, controller, sim)
    return b.lower, b.upper


def _physical(robot: Robot, controller: PIDConfig | None, sim: SimConfig | None):  # type: ignore[no-untyped-def]
    from pidga.tuning.bounds import physical_bounds

    base = default_gains(robot)
    old_box = FALLBACK_FACTOR * np.stack([base.kp[0], base.ki[0], base.kd[0]], axis=1)
    return physical_bounds(robot, controller, sim, fallback=old_box)


def default_dt(robot: Robot, gains: Gains, q: np.ndarray) -> float:
    """The default physics step [s]: 1 ms, unless ``gains`` on ``robot`` at ``q`` are unstable
    at 1 ms under semi-implicit Euler (:func:`pidga.tuning.diagnostics.stable_dt`: typically URDF joint
    damping on a light joint, integrated explicitly: xarm7's joint7, 2 N*m*s/rad on
    1.4e-4 kg*m^2), then the round step below half the stable one (at least 1 us)."""
    from pidga.tuning.diagnostics import stable_dt, suggest_dt

    box = np.stack([gains.kp[0], gains.ki[0], gains.kd[0]], axis=1)
    limit = stable_dt(robot, q, box)
    return PAPER_DT if limit >= PAPER_DT else max(suggest_dt(limit), MIN_DEFAULT_DT)


def rebound(preset: Preset, controller: PIDConfig, sim: SimConfig) -> Preset:
    """``preset`` with its bounds from physics recomputed for another controller or step (the
    stability limits depend on the control period, sensors, delay and integrator)."""
    from dataclasses import replace

    bounds = _physical(preset.robot, controller, sim)
    return replace(preset, lower=bounds.lower, upper=bounds.upper, why=bounds.why)


def robot_preset(robot: Robot, task: Task | None = None) -> Preset:
    """Documented defaults for any robot: :func:`default_task`, :func:`default_gains`,
    :func:`default_bounds`, :func:`default_dt`."""
    task = task or default_task(robot)
    baseline = default_gains(robot, task.q0)
    dt = default_dt(robot, baseline, task.q0)
    bounds = _physical(robot, None, SimConfig(dt=dt))
    return Preset(
        name=robot.source,
        robot=robot,
        task=task,
        baseline=baseline,
        baseline_label="default",
        lower=bounds.lower,
        upper=bounds.upper,
        dt=dt,
        why=bounds.why,
    )


#: IPOP restarts of the CMA-ES that ``optimizer="auto"`` gives a robot other than the paper's.
AUTO_RESTARTS = 9
#: The GA settings that only the GA reads: changing one asks for the GA.
GA_ONLY = ("crossover_prob", "mutation_prob", "elitism", "selection", "crossover", "mutation")


def default_optimizer(preset: Preset, config: Any) -> Any:
    """The search method ``optimizer="auto"`` (the default) stands for, from a
    :class:`~pidga.tuning.config.TuneConfig`: ``None`` (the GA of ``config.ga``) for the paper's
    study (robust or not), with a seed population or with any GA-only setting changed; else
    CMA-ES with :data:`AUTO_RESTARTS` IPOP restarts and the GA's stopping options, a robust run
    included (it races the scenarios as the GA does, :mod:`pidga.tuning.racing`). Measured by
    ``benchmarks/bench_optimizers.py`` (10 seeds, evaluations to come within 1 % of the best
    known cost, median): the paper's GA 2063 against CMA-ES's 1278 on the UR5 (1.61x), 2387
    against 1079 on the Panda (2.21x); by ``benchmarks/bench_robust.py`` (the robust UR5 of
    docs/robust.md, both racing, wall time to 1 % of the reference): see docs/optimizers.md."""
    from pidga.optim.ga import GAConfig
    from pidga.optim.methods import CMAESConfig
    from pidga.optim.stopping import PLATEAU, STOPPING_FIELDS

    ga, defaults = config.ga, GAConfig()
    chosen = any(getattr(ga, name) != getattr(defaults, name) for name in GA_ONLY)
    if preset.name == "paper" or config.seed_population is not None or chosen:
        return None
    population = None if ga.population == defaults.population else ga.population
    stopping = {k: getattr(ga, k) for k in STOPPING_FIELDS}
    robust = config.robust is not None and config.robust.active
    if stopping["plateau_generations"] is None and not robust:
        stopping["plateau_generations"] = PLATEAU[0]
    return CMAESConfig(population=population, restarts=AUTO_RESTARTS, **stopping)
