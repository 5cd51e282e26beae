"""Default gain bounds from physics: what each joint can bear at the loop's rate.

For every robot but the paper's arm (whose [0, 100] box is the paper's), the search box of
each joint and term is set by what a gain there would mean, so that a tuned gain on a bound
says something about the joint:

- **Margins at the control rate.** Each joint alone is a pure inertia at its *lightest* in the
  workspace (``1 / (M^-1)_jj``, the joint with the others free, over the home pose and
  :data:`WORKSPACE_SAMPLES` poses drawn inside the joint limits; :func:`inertia_range`), with
  its damping and friction slope, run by the configured controller (period, sensors, delay,
  filter, actuator lag) and step (:func:`pidga.analysis.linear.decoupled`). The upper Kd is
  the largest with which that loop alone meets the required phase and gain margins (45
  degrees and 6 dB by default); the upper Kp the largest that meets them with some Kd below
  Kd's bound; the upper Ki the largest with some (Kp, Kd) below theirs. Beyond them the joint
  misses the margins at its lightest whatever its other gains: no search needs to go there.
  (:func:`stability_limits` gives the bare stability limits, the closed forms ``2 m / h`` and
  ``4 m / h^2`` on an undamped inertia under semi-implicit Euler.)
- **The effort limit.** Kp at most ``effort / E_FULL`` (a one-degree error asks for the whole
  effort), Kd at most ``effort / V_FULL`` (a velocity error of a tenth of the joint's velocity
  limit does), Ki at most ``effort / (E_FULL * 1 s)`` (a one-degree error held for a second
  does). Stiffer gains only saturate the actuator.
- **Friction.** The lower Kp holds the URDF's Coulomb friction with at most :data:`SS_ERROR`
  of error (``friction / SS_ERROR``), where the stability bound allows it; gravity is left to
  the integral term (and to ``--gravity-ff``).

Each bound comes with the reason that set it (:attr:`PhysicalBounds.why`), which the bounds
warning prints when a tuned gain ends on one.

A box takes 0.5 s (a UR5) to 9 s (a 17-joint TIAGo dual) to compute, so :func:`physical_bounds`
keeps the last :data:`BOUNDS_CACHE` in memory and every one on disk (:mod:`pidga.tuning.stored`,
keyed by the robot's fingerprint and this version of the sources that compute it): the next
``pidga`` command on the same robot reads it back. ``PIDGA_CACHE=0`` computes it every time.
"""

from __future__ import annotations

import functools
import hashlib
import math
import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from pidga.analysis.linear import LoopFamily, decoupled
from pidga.analysis.population import population_margins
from pidga.analysis.stability import Requirements
from pidga.control.controller import PIDConfig
from pidga.control.jit_cache import source_key
from pidga.model.robot import Robot
from pidga.sim.config import SimConfig
from pidga.tuning import stored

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
#: Bisection steps (in log scale) locating each limit.
BISECTION = 16
#: Kd fractions tried for each Kp, and Kp and Kd fractions (squared) for each Ki.
KD_GRID = 17
PAIR_GRID = 9
#: Marginal poles (a held integrator with Ki = 0) sit at |z| = 1 exactly: this much above is growth.
RADIUS_TOLERANCE = 1e-9
TERMS = ("kp", "ki", "kd")
#: How many robots' bounds a process keeps (:func:`physical_bounds` is deterministic and a
#: large arm's takes seconds; a GUI, a notebook or a sweep asks for the same box again).
BOUNDS_CACHE = 16
_CACHE: OrderedDict[str, PhysicalBounds] = OrderedDict()
_CACHE_LOCK = threading.Lock()
#: The folder of the cache (:mod:`pidga.tuning.stored`) that keeps boxes between runs.
STORE = "bounds"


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
    """``(n, 2)``: each joint's lightest and heaviest effective inertia over the home pose and
    ``samples`` poses drawn inside the joint limits (a turn about home where unbounded): the
    lightest is ``1 / (M^-1)_jj``, the joint with the others free (as they are above their own
    loops' bandwidth, where a loop meets its stability limit); the heaviest ``M_jj`` with its
    armature, the others locked."""
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(robot.lower), robot.lower, robot.home - math.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, robot.home + math.pi)
    poses = np.vstack([robot.home[None], lo + (hi - lo) * rng.random((samples, robot.n))])
    locked = np.array([robot.joint_inertia(q) for q in poses])
    free = np.array([1.0 / np.diag(robot.inverse_mass_matrix(q)) for q in poses])
    return np.stack([np.maximum(free.min(axis=0), 1e-9), np.maximum(locked.max(axis=0), 1e-9)], axis=1)


def _joint_families(fam: LoopFamily) -> list[LoopFamily]:
    """Each joint's own loop of a decoupled family: the states labelled ``...:joint``, one
    input and one output (the joints' loops are independent)."""
    out = []
    for j, name in enumerate(fam.joint_names):
        idx = np.array([i for i, s in enumerate(fam.states) if s.endswith(":" + name)])
        jj = np.array([j])
        line = None
        if fam.line is not None:
            local = int(np.flatnonzero(idx == fam.line.start + j)[0])
            line = slice(local, local + 1)
        out.append(
            LoopFamily(
                M0=fam.M0[np.ix_(idx, idx)],
                G=fam.G[np.ix_(idx, jj)],
                E=fam.E[np.ix_(jj, idx)],
                Z=fam.Z[np.ix_(jj, idx)],
                D=fam.D[np.ix_(jj, idx)],
                Gq=fam.Gq[np.ix_(jj, idx)],
                line=line,
                K_fixed=None if fam.K_fixed is None else fam.K_fixed[np.ix_(jj, idx)],
                period=fam.period,
                dt=fam.dt,
                pose=fam.pose[jj],
                joint_names=(name,),
                states=tuple(fam.states[i] for i in idx),
            )
        )
    return out


def _meets(joints, kp, ki, kd, requirements) -> np.ndarray:  # type: ignore[no-untyped-def]
    """``(P, n)``: each joint's own loop (``joints[k][j]``: joint ``j`` at inertia ``k``)
    stable at gains ``(P, n)`` each at every inertia, and with ``requirements`` meeting its
    phase and gain margins there too."""
    out = np.ones(kp.shape, dtype=bool)
    for fams in joints:
        for j, fam in enumerate(fams):
            g = (kp[:, [j]], ki[:, [j]], kd[:, [j]])
            with np.errstate(all="ignore"):
                radius = np.max(np.abs(np.linalg.eigvals(fam.closed_batch(*g))), axis=1)
            ok = radius <= 1.0 + RADIUS_TOLERANCE
            if requirements is not None and ok.any():
                with np.errstate(all="ignore"):
                    pm, gm = population_margins(fam, *(x[ok] for x in g))
                ok[ok] = (pm[:, 0] >= requirements.min_phase_margin) & (gm[:, 0] >= requirements.min_gain_margin)
            out[:, j] &= ok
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


def limits(
    robot: Robot,
    inertias: list[np.ndarray],
    controller: PIDConfig | None = None,
    sim: SimConfig | None = None,
    requirements: Requirements | None = None,
) -> np.ndarray:
    """``(n, 3)``: each joint's largest Kp, Ki, Kd with which it alone, a pure inertia at every
    one of ``inertias`` (each ``(n,)``), is stable (``requirements`` ``None``) or meets the
    required phase and gain margins: Kd alone; Kp with some Kd below Kd's limit; Ki with some
    (Kp, Kd) below theirs (log grids of fractions)."""
    controller = controller or PIDConfig()
    sim = sim or SimConfig()
    fams = [decoupled(robot, m, controller, sim) for m in inertias]
    joints = [_joint_families(f) for f in fams]
    n = robot.n
    h = fams[0].period or sim.dt
    m = np.min(np.stack(inertias), axis=0)
    zero = np.zeros((1, n))

    def meets(kp, ki, kd):  # type: ignore[no-untyped-def]
        return _meets(joints, kp, ki, kd, requirements)

    kd_max = _largest(lambda kd: meets(zero, zero, kd[None])[0], 1e-6 * m / h, 1e2 * m / h)
    kd_grid = np.logspace(-3, 0, KD_GRID)[:, None] * kd_max[None]
    zeros = np.zeros_like(kd_grid)

    def kp_ok(kp: np.ndarray) -> np.ndarray:
        return np.asarray(meets(np.broadcast_to(kp, kd_grid.shape), zeros, kd_grid).any(axis=0))

    kp_max = _largest(kp_ok, 1e-8 * m / h**2, 1e2 * m / h**2)
    f2 = np.logspace(-3, 0, PAIR_GRID)
    pairs = np.array([(a, b) for a in f2 for b in f2])
    kp_grid = pairs[:, :1] * kp_max[None]
    kd_grid2 = pairs[:, 1:] * kd_max[None]

    def ki_ok(ki: np.ndarray) -> np.ndarray:
        return np.asarray(meets(kp_grid, np.broadcast_to(ki, kp_grid.shape), kd_grid2).any(axis=0))

    ki_max = _largest(ki_ok, 1e-10 * m / h**3, 1e2 * m / h**3)
    return np.stack([kp_max, ki_max, kd_max], axis=1)


def stability_limits(
    robot: Robot, inertia: np.ndarray, controller: PIDConfig | None = None, sim: SimConfig | None = None
) -> np.ndarray:
    """``(n, 3)``: each joint's largest stable Kp, Ki, Kd as a pure inertia ``inertia`` ``(n,)``."""
    return limits(robot, [np.asarray(inertia, dtype=float)], controller, sim)


def _fingerprint(robot: Robot, *parts: object) -> str:
    """A digest of everything the bounds read: the model's kinematic tree, link inertias and
    armature, the joints' limits, damping and friction, the home pose, and ``parts``."""
    model = robot.model
    h = hashlib.blake2b(digest_size=20)
    for i in range(1, model.njoints):
        h.update(model.joints[i].shortname().encode())
        h.update(np.int64(model.parents[i]).tobytes())
        h.update(np.asarray(model.jointPlacements[i].homogeneous, dtype=float).tobytes())
        h.update(np.asarray(model.inertias[i].toDynamicParameters(), dtype=float).tobytes())
    h.update(np.asarray(model.gravity.linear, dtype=float).tobytes())
    for array in (model.armature, robot.lower, robot.upper, robot.effort_limit, robot.velocity_limit,
                  robot.damping, robot.friction, robot.home):  # fmt: skip
        h.update(np.asarray(array, dtype=float).tobytes())
    for part in parts:
        raw = np.asarray(part, dtype=float).tobytes() if isinstance(part, np.ndarray) else repr(part).encode()
        h.update(raw + b"|")
    return h.hexdigest()


def _frozen(bounds: PhysicalBounds) -> PhysicalBounds:
    for array in (bounds.lower, bounds.upper, bounds.inertia):
        array.setflags(write=False)
    return bounds


def physical_bounds(
    robot: Robot,
    controller: PIDConfig | None = None,
    sim: SimConfig | None = None,
    fallback: np.ndarray | None = None,
    requirements: Requirements | None = None,
) -> PhysicalBounds:
    """The default search box of ``robot`` under ``controller`` and ``sim`` (module docstring),
    for the margins of ``requirements`` (default :class:`~pidga.analysis.stability.Requirements`).

    ``fallback`` ``(n, 3)``: the upper bounds of a joint that no gain gives the margins at its
    lightest (default: its stability limits at its heaviest, within the effort caps)."""
    controller = controller or PIDConfig()
    sim = sim or SimConfig()
    requirements = requirements or Requirements()
    key = _fingerprint(robot, controller, sim, requirements, fallback)
    with _CACHE_LOCK:
        if key in _CACHE:
            _CACHE.move_to_end(key)
            return _CACHE[key]
    bounds = _from_store(key, robot.n)
    if bounds is None:
        bounds = _frozen(_physical_bounds(robot, controller, sim, fallback, requirements))
        stored.write(STORE, _store_key(key), _to_json(bounds))
    with _CACHE_LOCK:
        _CACHE[key] = bounds
        while len(_CACHE) > BOUNDS_CACHE:
            _CACHE.popitem(last=False)
    return bounds


@functools.cache
def _sources() -> str:
    """This version of the box's sources, and of the libraries it computes with."""
    import pinocchio

    code = source_key(packages=("analysis", "control", "sim"), files=("tuning/bounds.py",))
    versions = f"{code}|{pinocchio.__version__}|{np.__version__}".encode()
    return hashlib.blake2b(versions, digest_size=8).hexdigest()


def _store_key(fingerprint: str) -> str:
    """The stored box's file key: the robot's fingerprint and this version of every source the
    box is computed from (the loop models, margins and controller, the simulator's settings)."""
    return f"{fingerprint}-{_sources()}"


def _to_json(bounds: PhysicalBounds) -> dict[str, object]:
    return {"lower": bounds.lower.tolist(), "upper": bounds.upper.tolist(), "why": [list(w) for w in bounds.why],
            "inertia": bounds.inertia.tolist(), "period": bounds.period}  # fmt: skip


def _from_store(fingerprint: str, n: int) -> PhysicalBounds | None:
    """The box a run before this one computed for the same robot and settings, if it is whole."""
    data = stored.read(STORE, _store_key(fingerprint))
    if data is None:
        return None
    try:
        lower, upper, inertia = (np.array(data[k], dtype=float) for k in ("lower", "upper", "inertia"))
        why = tuple((str(a), str(b), str(c)) for a, b, c in data["why"])
        period = float(data["period"])
    except (KeyError, TypeError, ValueError):
        return None
    shapes = lower.shape == upper.shape == (n, 3) and inertia.shape == (n, 2) and len(why) == n
    if not shapes or not (np.all(np.isfinite(lower)) and np.all(upper >= lower) and math.isfinite(period)):
        return None
    return _frozen(PhysicalBounds(lower, upper, why, inertia, period))


def _physical_bounds(
    robot: Robot,
    controller: PIDConfig,
    sim: SimConfig,
    fallback: np.ndarray | None,
    requirements: Requirements,
) -> PhysicalBounds:
    inertia = inertia_range(robot)
    period = controller.control_period or sim.dt
    design = limits(robot, [inertia[:, 0]], controller, sim, requirements)
    effort = np.asarray(robot.effort_limit, dtype=float)
    vlim = np.asarray(robot.velocity_limit, dtype=float)
    v_full = np.where(np.isfinite(vlim) & (vlim > 0), V_SHARE * vlim, V_FULL_UNLIMITED)
    capped = np.isfinite(effort) & (effort > 0)
    caps = np.stack([effort / E_FULL, effort / (E_FULL * I_TIME), effort / v_full], axis=1)
    caps = np.where(capped[:, None], caps, np.inf)
    # A joint no gain gives the margins (its smoothed friction's slope, sized at the task's
    # start, too stiff for the step at its lightest) keeps the fallback box.
    hopeless = design[:, 2] <= 1.01e-6 * inertia[:, 0] / period
    if hopeless.any():
        if fallback is None:
            fallback = np.minimum(stability_limits(robot, inertia[:, 1], controller, sim), caps)
        design = np.where(hopeless[:, None], fallback, design)
        caps = np.where(hopeless[:, None], np.inf, caps)
    upper = np.minimum(design, caps)
    rate = f"{1.0 / period:.4g} Hz"
    margins = f"{requirements.min_phase_margin:g} deg, {requirements.min_gain_margin:g} dB"
    why: list[tuple[str, str, str]] = []
    for j in range(robot.n):
        if hopeless[j]:
            note = f"fallback: no gain gives {margins} at {rate} (friction smoothing)"
            why.append((note, note, note))
            continue
        row = []
        for t, term in enumerate(TERMS):
            if design[j, t] <= caps[j, t]:
                row.append(f"above it the joint alone at its lightest ({inertia[j, 0]:.3g}) misses {margins} at {rate}")
            elif term == "kp":
                row.append(f"a 1 deg error asks the effort limit {effort[j]:.3g}")
            elif term == "ki":
                row.append(f"a 1 deg error for {I_TIME:g} s asks the effort limit {effort[j]:.3g}")
            else:
                row.append(f"a {v_full[j]:.3g} velocity error asks the effort limit {effort[j]:.3g}")
        why.append((row[0], row[1], row[2]))
    friction = np.asarray(robot.friction, dtype=float)
    need = friction / SS_ERROR
    lower = np.zeros_like(upper)
    lower[:, 0] = np.where((friction > 0) & (need < upper[:, 0]), need, 0.0)
    return PhysicalBounds(lower, upper, tuple(why), inertia, float(period))
