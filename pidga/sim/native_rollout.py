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


@njit(cache=True, nogil=True, error_model="numpy")
def euler_loop(aba, gravity, handle, steps, feedforward, arrays):  # pragma: no cover - compiled
    """:func:`pidga.sim.integrators.run_euler`'s loop; ``arrays`` are :func:`~pidga.sim.integrators.euler_step`'s."""
    _, q_pin, v, a, tau, g = arrays[:6]
    B = q_pin.shape[0]
    pq, pv, pt, pa, pg = q_pin.ctypes.data, v.ctypes.data, tau.ctypes.data, a.ctypes.data, g.ctypes.data
    if feedforward:
        gravity(handle, B, pq, pg)
        euler_step(False, True, *arrays)
        for _ in range(steps):
            aba(handle, B, pq, pv, pt, pa)
            euler_step(True, False, *arrays)
            gravity(handle, B, pq, pg)
            euler_step(False, True, *arrays)
    else:
        euler_step(False, True, *arrays)
        for _ in range(steps):
            aba(handle, B, pq, pv, pt, pa)
            euler_step(True, True, *arrays)


def run_euler(r: Rollout) -> None:
    """Advance ``r`` over its horizon with semi-implicit Euler, natively."""
    aba, gravity = native.functions()
    clock = np.full(1, -1, dtype=np.int64)
    arrays = (clock, r.q_pin, r.v, r.a, r.tau, r.gravity, r.state, r.history, r.individuals, r.joints)
    euler_loop(
        aba, gravity, _handle(r), r.steps, r.pid.gravity_feedforward, arrays + (r.settings, r.reference, r.samples)
    )


@njit(cache=True, nogil=True, error_model="numpy")
def rk4_loop(
    aba, gravity, handle, steps, per, feedforward, on_stages, q_pin, v, tau, g, state, history, individuals,
    joints, settings, reference, midpoint, samples, stages, slopes, q_pin_s, v_s,
):  # fmt: skip  # pragma: no cover - compiled
    """:func:`pidga.sim.integrators.run_rk4`'s loop."""
    B = q_pin.shape[0]
    pq, ps, pvs, pt, pg = q_pin.ctypes.data, q_pin_s.ctypes.data, v_s.ctypes.data, tau.ctypes.data, g.ctypes.data
    slope = (slopes[0].ctypes.data, slopes[1].ctypes.data, slopes[2].ctypes.data, slopes[3].ctypes.data)
    for k in range(steps + 1):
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


def run_rk4(r: Rollout) -> None:
    """Advance ``r`` over its horizon with classic RK4, natively."""
    aba, gravity = native.functions()
    B, n = r.B, r.n
    per = int(r.settings["controller"]["period_steps"][0])
    args = (
        aba, gravity, _handle(r), r.steps, per, r.pid.gravity_feedforward, r.continuous_law,
        r.q_pin, r.v, r.tau, r.gravity, r.state, r.history, r.individuals, r.joints, r.settings, r.reference,
        r.midpoint, r.samples, np.zeros((B, n), dtype=RK4_STAGE), np.zeros((4, B, n)), np.empty_like(r.q_pin),
        np.empty_like(r.v),
    )  # fmt: skip
    compiled(rk4_loop, *args)(*args)


def _handle(r: Rollout) -> int:
    if r.dynamics.native is None:
        raise RuntimeError("this rollout has no native batch dynamics")
    return r.dynamics.native.handle


RUNNERS: dict[str, Callable[[Rollout], None]] = {"euler": run_euler, "rk4": run_rk4}
