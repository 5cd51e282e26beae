"""Default gain bounds from physics: what each joint can bear at the loop's rate.

For every robot but the paper's arm (whose [0, 100] box is the paper's), the search box of
each joint and term is set by what a gain there would mean, so that a tuned gain on a bound
says something about the joint:

- **Stability at the control rate.** Each joint alone is a pure inertia at its *lightest* in
  the workspace (the diagonal of Pinocchio's mass matrix, armature included, over the home
  pose and :data:`WORKSPACE_SAMPLES` poses drawn inside the joint limits), with its damping and
  friction slope, run by the configured controller (period, sensors, delay, filter, actuator
  lag) and step (:func:`pidga.analysis.linear.decoupled`). Its stability limits: the largest
  Kd that loop is stable with alone; the largest Kp it is stable with for some Kd below that;
  the largest Ki for some (Kp, Kd) below theirs. The upper bounds are those limits over
  :data:`GAIN_MARGIN` (the default 6 dB gain margin, a factor 2): beyond them the joint's loop
  at its lightest pose has less margin than asked for whatever the other gains.
- **The effort limit.** Kp at most ``effort / E_FULL`` (a one-degree error asks for the whole
  effort), Kd at most ``effort / V_FULL`` (a velocity error of a tenth of the joint's velocity
  limit does), Ki at most ``effort / (E_FULL * 1 s)`` (a one-degree error held for a second
  does). Stiffer gains only saturate the actuator.
- **Friction.** The lower Kp holds the URDF's Coulomb friction with at most :data:`SS_ERROR`
  of error (``friction / SS_ERROR``), where the stability bound allows it; gravity is left to
  the integral term (and to ``--gravity-ff``).

Each bound comes with the reason that set it (:attr:`PhysicalBounds.why`), which the bounds
warning prints when a tuned gain ends on one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pidga.analysis.linear import decoupled
from pidga.analysis.stability import Requirements
from pidga.control.controller import PIDConfig
from pidga.model.robot import Robot
from pidga.sim.config import SimConfig

#: A one-degree error asks for the whole effort at the upper Kp [rad].
E_FULL = math.radians(1.0)
#: The share of the velocity limit whose error asks for the whole effort at the upper Kd.
V_SHARE = 0.1
#: Velocity error at the upper Kd where the URDF gives no velocity limit [rad/s or m/s].
V_FULL_UNLIMITED = 0.2
#: Seconds a one-degree error takes to ask the whole effort through the integral at the upper Ki.
I_TIME = 1.0
#: The lower Kp holds the Coulomb friction within this error [rad or m].
SS_ERROR = 0.01
#: Poses drawn inside the joint limits for each joint's inertia range.
WORKSPACE_SAMPLES = 64
#: Bisection steps (in log scale) locating each stability limit.
BISECTION = 40
#: Marginal poles (a held integrator with Ki = 0) sit at |z| = 1 exactly: this much above is growth.
RADIUS_TOLERANCE = 1e-9
TERMS = ("kp", "ki", "kd")
#: The stability limits are divided by this: the default gain margin (6 dB, a factor 2), so a
#: joint's loop at its lightest pose keeps it at the bound.
GAIN_MARGIN = 10.0 ** (Requirements().min_gain_margin / 20.0)


@dataclass(frozen=True)
class PhysicalBounds:
    """Gain bounds per joint ``(n, 3)`` for ``(Kp, Ki, Kd)`` and why each is where it is.

    Attributes:
        lower, upper: The bounds.
        why: For each joint and term ``(n, 3)``, what set the upper bound (and the lower Kp,
            when friction set it), one short phrase.
        inertia: The lightest and heaviest effective inertia of each joint ``(n, 2)`` [kg*m^2 or kg].
        period: The control period the stability limits are for [s].
    """

    lower: np.ndarray
    upper: np.ndarray
    why: tuple[tuple[str, str, str], ...]
    inertia: np.ndarray
    period: float


def inertia_range(robot: Robot, samples: int = WORKSPACE_SAMPLES, seed: int = 0) -> np.ndarray:
    """``(n, 2)``: each joint's smallest and largest ``M_jj`` (armature included) over the home
    pose and ``samples`` poses drawn inside the joint limits (a turn about home where unbounded)."""
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(robot.lower), robot.lower, robot.home - math.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, robot.home + math.pi)
    poses = np.vstack([robot.home[None], lo + (hi - lo) * rng.random((samples, robot.n))])
    armature = np.asarray(robot.model.armature, dtype=float)
    diag = np.array([np.diag(robot.mass_matrix(q)) for q in poses]) + armature[None, :]
    diag = np.maximum(diag, 1e-9)
    return np.stack([diag.min(axis=0), diag.max(axis=0)], axis=1)


def _blocks(states: tuple[str, ...], names: tuple[str, ...]) -> list[np.ndarray]:
    return [np.array([i for i, s in enumerate(states) if s.endswith(":" + name)]) for name in names]


def _stable(fam, blocks, kp, ki, kd) -> np.ndarray:  # type: ignore[no-untyped-def]
    """``(P, n)``: each joint's decoupled loop stable at gains ``(P, n)`` each."""
    closed = fam.closed_batch(kp, ki, kd)
    out = np.empty(kp.shape, dtype=bool)
    for j, idx in enumerate(blocks):
        block = closed[:, idx[:, None], idx[None, :]]
        with np.errstate(all="ignore"):
            radius = np.max(np.abs(np.linalg.eigvals(block)), axis=1)
        out[:, j] = radius <= 1.0 + RADIUS_TOLERANCE
    return out


def _largest(ok, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Per joint, the largest value in ``[lo, hi]`` (log scale) with ``ok(values (n,))`` true,
    ``ok(lo)`` assumed; ``hi`` where even that is ok."""
    lo, hi = np.log(lo), np.log(hi)
    top = ok(np.exp(hi))
    for _ in range(BISECTION):
        mid = 0.5 * (lo + hi)
        good = ok(np.exp(mid))
        lo, hi = np.where(good, mid, lo), np.where(good, hi, mid)
    return np.where(top, np.exp(hi), np.exp(lo))


def stability_limits(
    robot: Robot, inertia: np.ndarray, controller: PIDConfig | None = None, sim: SimConfig | None = None
) -> np.ndarray:
    """``(n, 3)``: each joint's largest stable Kp, Ki, Kd as a pure inertia ``inertia`` ``(n,)``
    (see the module docstring)."""
    controller = controller or PIDConfig()
    sim = sim or SimConfig()
    fam = decoupled(robot, inertia, controller, sim)
    blocks = _blocks(fam.states, fam.joint_names)
    n = robot.n
    h = fam.period or sim.dt
    m = np.asarray(inertia, dtype=float)
    zero = np.zeros((1, n))
    # Kd alone.
    kd_max = _largest(lambda kd: _stable(fam, blocks, zero, zero, kd[None])[0], 1e-9 * m / h, 1e3 * m / h)
    # Kp with the best Kd below kd_max (a log grid of fractions).
    fractions = np.logspace(-4, 0, 25)[:, None]
    kd_grid = fractions * kd_max[None]
    zeros = np.zeros_like(kd_grid)

    def kp_ok(kp: np.ndarray) -> np.ndarray:
        return np.asarray(_stable(fam, blocks, np.broadcast_to(kp, kd_grid.shape), zeros, kd_grid).any(axis=0))

    kp_max = _largest(kp_ok, 1e-9 * m / h**2, 1e3 * m / h**2)
    # Ki with the best (Kp, Kd) below theirs.
    f2 = np.logspace(-4, 0, 13)
    pairs = np.array([(a, b) for a in f2 for b in f2])
    kp_grid = pairs[:, :1] * kp_max[None]
    kd_grid2 = pairs[:, 1:] * kd_max[None]

    def ki_ok(ki: np.ndarray) -> np.ndarray:
        return np.asarray(_stable(fam, blocks, kp_grid, np.broadcast_to(ki, kp_grid.shape), kd_grid2).any(axis=0))

    ki_max = _largest(ki_ok, 1e-9 * m / h**3, 1e3 * m / h**3)
    return np.stack([kp_max, ki_max, kd_max], axis=1)


def physical_bounds(
    robot: Robot,
    controller: PIDConfig | None = None,
    sim: SimConfig | None = None,
    fallback: np.ndarray | None = None,
) -> PhysicalBounds:
    """The default search box of ``robot`` under ``controller`` and ``sim`` (module docstring).

    ``fallback`` ``(n, 3)``: the upper bounds of a joint that no gain stabilizes at its
    lightest pose (default: :data:`FALLBACK` times its Kp, Ki, Kd stability limits at the home
    pose's inertia)."""
    controller = controller or PIDConfig()
    sim = sim or SimConfig()
    inertia = inertia_range(robot)
    period = controller.control_period or sim.dt
    stable = stability_limits(robot, inertia[:, 0], controller, sim) / GAIN_MARGIN
    effort = np.asarray(robot.effort_limit, dtype=float)
    vlim = np.asarray(robot.velocity_limit, dtype=float)
    v_full = np.where(np.isfinite(vlim) & (vlim > 0), V_SHARE * vlim, V_FULL_UNLIMITED)
    capped = np.isfinite(effort) & (effort > 0)
    caps = np.stack([effort / E_FULL, effort / (E_FULL * I_TIME), effort / v_full], axis=1)
    caps = np.where(capped[:, None], caps, np.inf)
    # A joint whose loop is unstable at any gain at its lightest pose (the smoothed friction's
    # slope, sized at the task's start, too stiff for the step there) keeps the old box.
    hopeless = stable[:, 2] <= 1e-8 * inertia[:, 0] / (controller.control_period or sim.dt)
    if hopeless.any():
        if fallback is None:
            home = np.diag(robot.mass_matrix(robot.home)) + np.asarray(robot.model.armature, dtype=float)
            fallback = np.minimum(stability_limits(robot, home, controller, sim), caps)
        stable = np.where(hopeless[:, None], fallback, stable)
        caps = np.where(hopeless[:, None], np.inf, caps)
    upper = np.minimum(stable, caps)
    lower = np.zeros_like(upper)
    rate = f"{1.0 / period:.4g} Hz"
    why: list[tuple[str, str, str]] = []
    friction = np.asarray(robot.friction, dtype=float)
    for j in range(robot.n):
        row = []
        if hopeless[j]:
            note = f"fallback: unstable at any gain at {rate} at its lightest (friction smoothing)"
            why.append((note, note, note))
            continue
        for t, term in enumerate(TERMS):
            if stable[j, t] <= caps[j, t]:
                row.append(f"less than 6 dB from unstable above at {rate} at its lightest ({inertia[j, 0]:.3g})")
            elif term == "kp":
                row.append(f"a 1 deg error asks the effort limit {effort[j]:.3g}")
            elif term == "ki":
                row.append(f"a 1 deg error for {I_TIME:g} s asks the effort limit {effort[j]:.3g}")
            else:
                row.append(f"a {v_full[j]:.3g} velocity error asks the effort limit {effort[j]:.3g}")
        why.append((row[0], row[1], row[2]))
    need = friction / SS_ERROR
    lower[:, 0] = np.where((friction > 0) & (need < upper[:, 0]), need, 0.0)
    return PhysicalBounds(lower, upper, tuple(why), inertia, float(period))
