"""Whole rollouts in one compiled call, on the native batch dynamics (:mod:`pidga.sim.native`).

The same time stepping as :mod:`pidga.sim.integrators`, step for step and bit for bit: the loops
below call the integrators' compiled passes in the order their Python loops do, and Pinocchio's
ABA and gravity through the native library instead of ``pin.abaInParallel``. Nothing returns to
the interpreter until the horizon ends, so there is no per-step call overhead, and the call
releases the interpreter's lock: rollouts of different chunks run in parallel threads.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numba import njit

from pidga.sim import native
from pidga.sim.integrators import compiled, euler_step, rk4_combine, rk4_stage_law, rk4_stage_state, sample
from pidga.sim.rollout import RK4_STAGE, Rollout

#: The per-row arrays of :attr:`Rollout.scratch <pidga.sim.rollout.Rollout.scratch>`, by the axis
#: that holds the rows (what a raced run compacts; anything else there is shared by the batch).
SCRATCH_ROWS = {"stages": 0, "slopes": 1, "q_pin_s": 0, "v_s": 0}


@njit(cache=True, nogil=True, error_model="numpy")
def euler_loop(aba, gravity, handle, start, steps, feedforward, arrays):  # pragma: no cover - compiled
    """:func:`pidga.sim.integrators.run_euler`'s loop over ``steps`` steps (from the start, its
    first control sample included, with ``start``); ``arrays`` are :func:`~pidga.sim.integrators.euler_step`'s."""
    _, q_pin, v, a, tau, g = arrays[:6]
    B = q_pin.shape[0]
    pq, pv, pt, pa, pg = q_pin.ctypes.data, v.ctypes.data, tau.ctypes.data, a.ctypes.data, g.ctypes.data
    if feedforward:
        if start:
            gravity(handle, B, pq, pg)
            euler_step(False, True, *arrays)
        for _ in range(steps):
            aba(handle, B, pq, pv, pt, pa)
            euler_step(True, False, *arrays)
            gravity(handle, B, pq, pg)
            euler_step(False, True, *arrays)
    else:
        if start:
            euler_step(False, True, *arrays)
        for _ in range(steps):
            aba(handle, B, pq, pv, pt, pa)
            euler_step(True, True, *arrays)


def run_euler(r: Rollout, k0: int = 0, k1: int | None = None) -> None:
    """Advance ``r`` with semi-implicit Euler, natively, from step ``k0`` to ``k1`` (default:
    over its whole horizon; a later piece continues where the last one stopped)."""
    aba, gravity = native.functions()
    k1 = r.steps if k1 is None else k1
    if k0 == 0:
        r.scratch = {"clock": np.full(1, -1, dtype=np.int64)}
    arrays = (r.scratch["clock"], r.q_pin, r.v, r.a, r.tau, r.gravity, r.state, r.history, r.individuals, r.joints)
    args = (aba, gravity, _handle(r), k0 == 0, k1 - k0, r.pid.gravity_feedforward,
            arrays + (r.settings, r.reference, r.samples))  # fmt: skip
    compiled(euler_loop, *args)(*args)


@njit(cache=True, nogil=True, error_model="numpy")
def rk4_loop(
    aba, gravity, handle, k0, k1, steps, per, feedforward, on_stages, q_pin, v, tau, g, state, history,
    individuals, joints, settings, reference, midpoint, samples, stages, slopes, q_pin_s, v_s,
):  # fmt: skip  # pragma: no cover - compiled
    """:func:`pidga.sim.integrators.run_rk4`'s loop, from step ``k0`` to ``k1`` (the last sample
    taken when ``k1`` is the horizon's ``steps``)."""
    B = q_pin.shape[0]
    pq, ps, pvs, pt, pg = q_pin.ctypes.data, q_pin_s.ctypes.data, v_s.ctypes.data, tau.ctypes.data, g.ctypes.data
    slope = (slopes[0].ctypes.data, slopes[1].ctypes.data, slopes[2].ctypes.data, slopes[3].ctypes.data)
    for k in range(k0, k1 + 1):
        if k == k1 and k1 < steps:
            break  # the next piece samples step k1
        evaluate = on_stages or k % per == 0
        if feedforward and evaluate:
            gravity(handle, B, pq, pg)
        sample(k, v, tau, g, state, history, individuals, joints, settings, reference, samples, evaluate,
               not on_stages)  # fmt: skip
        if k == steps:
            break
        for s in range(4):
            rk4_stage_state(s, q_pin_s, v_s, v, slopes, stages, state, joints, settings)
            if feedforward and on_stages:
                gravity(handle, B, ps, pg)
            rk4_stage_law(s, k, v_s, tau, g, stages, state, individuals, joints, settings, reference, midpoint,
                          on_stages)  # fmt: skip
            aba(handle, B, ps, pvs, pt, slope[s])
        rk4_combine(k, q_pin, v, slopes, stages, state, individuals, joints, settings, on_stages)


def run_rk4(r: Rollout, k0: int = 0, k1: int | None = None) -> None:
    """Advance ``r`` with classic RK4, natively, from step ``k0`` to ``k1`` (default: over its
    whole horizon; a later piece continues where the last one stopped)."""
    aba, gravity = native.functions()
    B, n = r.B, r.n
    k1 = r.steps if k1 is None else k1
    if k0 == 0:
        r.scratch = {"stages": np.zeros((B, n), dtype=RK4_STAGE), "slopes": np.zeros((4, B, n)),
                     "q_pin_s": np.empty_like(r.q_pin), "v_s": np.empty_like(r.v)}  # fmt: skip
    per = int(r.settings["controller"]["period_steps"][0])
    w = r.scratch
    args = (
        aba, gravity, _handle(r), k0, k1, r.steps, per, r.pid.gravity_feedforward, r.continuous_law,
        r.q_pin, r.v, r.tau, r.gravity, r.state, r.history, r.individuals, r.joints, r.settings, r.reference,
        r.midpoint, r.samples, w["stages"], w["slopes"], w["q_pin_s"], w["v_s"],
    )  # fmt: skip
    compiled(rk4_loop, *args)(*args)


def _handle(r: Rollout) -> int:
    if r.dynamics.native is None:
        raise RuntimeError("this rollout has no native batch dynamics")
    return r.dynamics.native.handle


RUNNERS: dict[str, Callable[..., None]] = {"euler": run_euler, "rk4": run_rk4}
