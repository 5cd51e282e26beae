"""The plant: batched forward dynamics and gravity on Pinocchio, and joint friction.

``pin.ModelPool`` + ``pin.abaInParallel`` advance a whole population in one C++ call where the
Pinocchio build has them (the PyPI wheel does); otherwise a plain loop over ``pin.aba`` gives
the same numbers. Arrays are batch-first and C-ordered ``(B, nv)``, whose transpose is the
Fortran-ordered ``(nv, B)`` view Pinocchio's parallel functions take without a copy.

Joint friction (the URDF's ``<dynamics damping friction>``) is written once, in
:func:`applied_torque`, which every integrator calls between the controller and the ABA.
"""

from __future__ import annotations

import math
import os
from collections import namedtuple
from collections.abc import Callable
from functools import partial
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numba import njit

from pidga.sim import native

if TYPE_CHECKING:
    from pidga.model.robot import Robot

HAS_PARALLEL = hasattr(pin, "ModelPool") and hasattr(pin, "abaInParallel")


#: Single-threaded ABA cost per degree of freedom and individual [us], measured on this
#: project's 2-core machine: 0.28 (paper arm, nv 2), 0.29 (UR5, nv 6), 0.28 (Panda, nv 7).
ABA_US_PER_DOF = 0.3
#: Per-step ABA work [us] from which a second thread is worth its barrier. Idle, two threads
#: are faster from B = 10 on; but every step then ends in a barrier, and on a busy machine a
#: descheduled thread makes each barrier wait a scheduler slice (milliseconds): a 5 s rollout of
#: the paper's arm at B = 20 went from 0.2 s to 0.7-1.4 s. Only steps long against that wait are
#: split; whole rollouts are spread over processes instead (:mod:`pidga.tuning.distributed`).
PARALLEL_STEP_US = 1000.0
_IDLE_CACHE: dict[str, float] = {}


def machine_cores() -> int:
    """Cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def idle_cores(sample: float = 0.05, max_age: float = 5.0) -> int:
    """Cores not busy with other work right now: from ``/proc/stat`` over ``sample`` seconds
    (Linux), else from the load average; cached for ``max_age`` seconds."""
    import time

    now = time.monotonic()
    if now - _IDLE_CACHE.get("time", -math.inf) < max_age:
        return int(_IDLE_CACHE["idle"])
    cores = machine_cores()
    busy = _busy_cores(sample)
    idle = max(1, min(cores, int(round(cores - busy))))
    _IDLE_CACHE.update(time=now, idle=idle)
    return idle


def _busy_cores(sample: float) -> float:
    import time

    def read() -> tuple[float, float] | None:
        try:
            with open("/proc/stat", encoding="ascii") as f:
                fields = [float(x) for x in f.readline().split()[1:]]
        except (OSError, ValueError):
            return None
        idle = fields[3] + (fields[4] if len(fields) > 4 else 0.0)
        return sum(fields), idle

    first = read()
    if first is None:
        return os.getloadavg()[0] if hasattr(os, "getloadavg") else 0.0
    time.sleep(sample)
    second = read()
    if second is None or second[0] <= first[0]:
        return 0.0
    total, idle = second[0] - first[0], second[1] - first[1]
    return (1.0 - idle / total) * (os.cpu_count() or 1)


def rollout_seconds(rows: int, steps: float, nv: int) -> float:
    """Estimated single-core time [s] of ``rows`` rollouts of ``steps`` steps each of a model
    with ``nv`` degrees of freedom (:data:`ABA_US_PER_DOF` each, plus the controller's 0.1 us)."""
    return rows * steps * (nv * ABA_US_PER_DOF + 0.1) * 1e-6


def default_threads(batch: int, nv: int = 1) -> int:
    """Threads for the per-step batched ABA: 1, unless one step's work (``batch`` individuals of
    ``nv`` degrees of freedom, :data:`ABA_US_PER_DOF` each) reaches :data:`PARALLEL_STEP_US`;
    then as many as there are idle cores."""
    if batch * nv * ABA_US_PER_DOF < PARALLEL_STEP_US:
        return 1
    return max(1, min(idle_cores(), batch))


class BatchDynamics:
    """ABA and gravity for B configurations of one model.

    Args:
        model: Pinocchio model.
        batch: Number of individuals B.
        threads: Threads for ``abaInParallel``; default from :func:`default_threads`.
        parallel: Use ``abaInParallel`` (default: where available). ``False`` forces the loop.

    With one thread, ``native`` is the model's :class:`pidga.sim.native.NativeBatch` when the native
    batch dynamics is available (the compiled loops of :mod:`pidga.sim.native_rollout` then run the
    whole rollout); ``None`` otherwise.
    """

    def __init__(self, model: pin.Model, batch: int, threads: int | None = None, parallel: bool | None = None) -> None:
        self.model = model
        self.batch = batch
        self.threads = default_threads(batch, model.nv) if threads is None else max(1, int(threads))
        self.parallel = HAS_PARALLEL if parallel is None else (parallel and HAS_PARALLEL)
        if self.parallel:
            self._pool = pin.ModelPool(model, self.threads)
        else:
            self._data = model.createData()
        self._zeros = np.zeros((batch, model.nv))
        self.native = native.batch(model) if self.parallel and self.threads == 1 else None

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Joint accelerations ``(B, nv)`` into ``out`` for ``q (B, nq)``, ``v``, ``tau (B, nv)``."""
        if self.parallel:
            pin.abaInParallel(self.threads, self._pool, q.T, v.T, tau.T, out.T)
        else:
            for i in range(self.batch):
                out[i] = pin.aba(self.model, self._data, q[i], v[i], tau[i])
        return out

    def aba_views(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, out: np.ndarray) -> Callable[[], object]:
        """A no-argument callable computing ``aba(q, v, tau) -> out`` on these fixed arrays.

        For the hot loop: the transposed views and the bound function are made once.
        """
        if not self.parallel:
            return lambda: self.aba(q, v, tau, out)
        qT, vT, tT, oT = q.T, v.T, tau.T, out.T
        return partial(pin.abaInParallel, self.threads, self._pool, qT, vT, tT, oT)

    def gravity(self, q: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Gravity torques G(q) ``(B, nv)`` into ``out`` (RNEA with zero velocity and acceleration)."""
        if self.parallel:
            pin.rneaInParallel(self.threads, self._pool, q.T, self._zeros.T, self._zeros.T, out.T)
        else:
            for i in range(self.batch):
                out[i] = pin.computeGeneralizedGravity(self.model, self._data, q[i])
        return out


# --- the joints, as the compiled simulator reads them -----------------------------------------

#: Per-joint plant parameters (one record per controlled joint).
JOINT = np.dtype(
    [
        ("effort_limit", np.float64),  # [N*m or N]; the largest float where the URDF gives none
        ("damping", np.float64),  # viscous friction [N*m*s/rad or N*s/m]
        ("friction", np.float64),  # Coulomb friction level [N*m or N]
        ("coulomb_velocity", np.float64),  # velocity scale of the smoothed Coulomb term [rad/s or m/s]
        ("stop_low", np.float64),  # beyond these positions an individual counts as diverged:
        ("stop_high", np.float64),  # the limits widened by their range (+-inf: none)
        ("continuous", np.uint8),  # unbounded revolute joint: two entries (cos, sin) in Pinocchio's q
        ("q_index", np.int64),  # index of the joint's first entry in Pinocchio's q
    ]
)

#: How far past its position limits a joint may go, in multiples of its range, before its
#: individual counts as diverged (gains of -100 drove the paper arm's joint 1 to -1441 rad
#: against limits of +-6.28 without a flag).
STOP_MARGIN = 1.0

#: Plant-wide switches (one record): which friction terms and joint kinds are present at all.
PLANT = np.dtype([("damping", np.uint8), ("friction", np.uint8), ("continuous", np.uint8)])
#: :data:`PLANT` read into registers once per compiled call.
Options = namedtuple("Options", "damping friction continuous")


def coulomb_velocities(
    friction: np.ndarray, damping: np.ndarray, inverse_mass: np.ndarray, dt: float, base: float
) -> np.ndarray:
    """Velocity scale of the smoothed Coulomb friction ``friction * tanh(v / vs)`` per joint.

    ``tanh(v / vs)`` has slope ``friction / vs`` at rest: on a light joint that is stiffer than
    an explicit step can follow. ``vs`` is widened there so that
    ``dt * (damping + slope) * Minv_jj`` stays below 1.5 (explicit Euler's limit is 2); and,
    given the whole inverse mass matrix ``(n, n)`` (not only its diagonal ``(n,)``), further
    until the coupled joints' fastest damping mode, the spectral radius of
    ``dt * Minv diag(damping + slope)``, does too (a wrist's slopes add up through the
    coupling). The friction level is unchanged, only the stick-slip transition is softened.
    """
    minv = np.asarray(inverse_mass, dtype=float)
    diag = np.diag(minv) if minv.ndim == 2 else minv
    budget = np.maximum(1.5 / dt - damping * diag, 0.1 / dt)
    vs = np.maximum(base, friction * diag / budget)
    if minv.ndim == 2 and np.any(friction > 0):
        for _ in range(60):
            rate = dt * np.max(np.abs(np.linalg.eigvals(minv * (damping + friction / vs)[None, :])))
            if rate <= 1.5:
                break
            vs = np.where(friction > 0, vs / 0.8, vs)
    return vs


def joint_table(robot: Robot, coulomb_velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The :data:`JOINT` records ``(n,)`` and the :data:`PLANT` record of a robot."""
    limit = np.asarray(robot.effort_limit, dtype=float)
    joints = np.zeros(len(limit), dtype=JOINT)
    joints["effort_limit"] = np.where(np.isfinite(limit), limit, np.finfo(float).max)
    joints["damping"] = robot.damping
    joints["friction"] = robot.friction
    joints["coulomb_velocity"] = coulomb_velocity
    joints["continuous"] = robot.continuous
    joints["q_index"] = robot.q_index
    lower, upper = np.asarray(robot.lower, dtype=float), np.asarray(robot.upper, dtype=float)
    bounded = np.isfinite(lower) & np.isfinite(upper)
    span = np.where(bounded, upper - lower, 0.0)
    joints["stop_low"] = np.where(bounded, lower - STOP_MARGIN * span, -np.inf)
    joints["stop_high"] = np.where(bounded, upper + STOP_MARGIN * span, np.inf)
    plant = np.zeros(1, dtype=PLANT)
    plant["damping"] = bool(np.any(joints["damping"] != 0))
    plant["friction"] = bool(np.any(joints["friction"] != 0))
    plant["continuous"] = bool(np.any(joints["continuous"]))
    return joints, plant


@njit(cache=True, nogil=True, error_model="numpy")
def options(plant) -> Options:  # pragma: no cover - compiled
    """The :data:`PLANT` record as an :data:`Options` tuple of locals."""
    return Options(plant.damping != 0, plant.friction != 0, plant.continuous != 0)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def applied_torque(command: float, v: float, joint, opt) -> float:  # pragma: no cover - compiled
    """Torque reaching the joint: the command minus viscous and smoothed Coulomb friction at ``v``."""
    tau = command
    if opt.damping:
        tau -= joint.damping * v
    if opt.friction:
        tau -= joint.friction * math.tanh(v / joint.coulomb_velocity)
    return tau


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def set_configuration(q_pin, b: int, joint, q: float) -> None:  # pragma: no cover - compiled
    """Write joint coordinate ``q`` into row ``b`` of Pinocchio's configurations (cos, sin if continuous)."""
    i = joint.q_index
    if joint.continuous:
        q_pin[b, i] = math.cos(q)
        q_pin[b, i + 1] = math.sin(q)
    else:
        q_pin[b, i] = q
