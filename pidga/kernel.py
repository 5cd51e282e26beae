"""The per-step work of the semi-implicit Euler simulator, compiled with numba.

Between two calls to Pinocchio's batched ABA the simulator has a few dozen tiny array
operations to do (error, PID law, saturation, anti-windup, friction, running costs, the
velocity and position update, the divergence check). As numpy calls each costs about a
microsecond of Python overhead, more than the ABA of a small batch itself. Here they are one
compiled loop over individuals and joints, called once per time step, so a rollout costs little
more than Pinocchio's ABA (see ``benchmarks/bench_rollout.py``).

The arithmetic is the same as the numpy path in :mod:`pidga.simulate`, operation for
operation, and a test holds the two to 1e-12. All the per-individual arrays live in one
``(slots, B, n)`` array ``W`` whose slots are C-contiguous ``(B, n)`` blocks, so the arrays
handed to Pinocchio (``W[TH].T`` etc.) need no copy.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

if TYPE_CHECKING:
    from .simulate import _Rollout

# Slots of W.
TH, V, A, TAU, U, US, E, Z, DE, FI, GR = range(11)
S0, F0, FR = 11, 16, 21  # running sums, first samples, frozen sums: 5 slots each (INTEGRALS order)
PK, EX, KP, KI, KD = 26, 27, 28, 29, 30
ALV, DTV = 31, 32  # column 0 of each: 1.0 while alive; time of divergence [s]
SLOTS = 33
# Integer flags.
I_PER, I_SAT, I_AW, I_FILT, I_REC, I_DAMP, I_FRIC, I_W0, I_GRAV, I_CONT = 0, 1, 2, 3, 4, 5, 6, 7, 12, 13
NFLAGS = 14
# Per-joint parameters (rows of P); row P_F holds the scalars F_* in its first columns.
P_LIM, P_DAMP, P_FRIC, P_CV, P_SGN, P_QF, P_CONT, P_F = range(8)
F_DT, F_TC, F_ALPHA, F_VMAX = range(4)
# Integer flags are followed in the same array by the joint -> Pinocchio q index map.

_TWO_PI = 2.0 * math.pi


@njit(cache=True, nogil=True, error_model="numpy")
def _integrand(i: int, e: float, us: float, t: float) -> float:
    if i == 0:
        return e * e
    if i == 1:
        return abs(e)
    if i == 2:
        return abs(e) * t
    if i == 3:
        return e * e * t
    return us * us


ADVANCE, CONTROL = 1, 2


@njit(cache=True, nogil=True, error_model="numpy")
def step(k0, mode, W, qpin, P, RV, R, I):  # type: ignore[no-untyped-def]
    """One pass over the batch: ``ADVANCE`` kicks the velocities with the ABA accelerations,
    checks divergence and drifts the positions from sample ``k0``; ``CONTROL`` computes the
    error, PID law (on control steps), bookkeeping and joint torque at sample ``k0 + 1``.

    ``mode = ADVANCE | CONTROL`` does both with one call per time step (seven packed arrays:
    numba's dispatch costs about 0.1 us per argument) and one pass, each new position being
    controlled while still in registers. ``step(-1, CONTROL, ...)`` controls sample 0.
    ``RV[0]`` and ``RV[1]`` are the reference positions and velocities ``(T, n)``.
    """
    B = W.shape[1]
    n = W.shape[2]
    k = k0 + 1
    advance = (mode & ADVANCE) != 0
    control = (mode & CONTROL) != 0
    # Flags and scalars into locals once: LLVM cannot prove W does not alias them.
    dt, tc, alpha = P[P_F, F_DT], P[P_F, F_TC], P[P_F, F_ALPHA]
    h = 0.5 * dt if k0 == 0 else dt
    vmax = P[P_F, F_VMAX]
    t0 = k0 * dt
    t = k * dt
    first = k == 0
    ctrl = k % I[I_PER] == 0
    sat, aw, filt, rec = I[I_SAT] != 0, I[I_AW] != 0, I[I_FILT] != 0, I[I_REC] != 0
    damp, fric, grav, anycont = I[I_DAMP] != 0, I[I_FRIC] != 0, I[I_GRAV] != 0, I[I_CONT] != 0
    w_ise, w_iae, w_itae = I[I_W0] != 0, I[I_W0 + 1] != 0, I[I_W0 + 2] != 0
    w_itse, w_eff = I[I_W0 + 3] != 0, I[I_W0 + 4] != 0
    for b in range(B):
        if advance:
            bad = False
            for j in range(n):
                vn = W[V, b, j] + W[A, b, j] * h
                W[V, b, j] = vn
                if not abs(vn) <= vmax:
                    bad = True
            if bad and W[ALV, b, 0] > 0.5:
                W[ALV, b, 0] = 0.0
                W[DTV, b, 0] = t0
                for j in range(n):
                    for i in range(5):
                        if I[I_W0 + i]:
                            W[FR + i, b, j] = W[S0 + i, b, j] - 0.5 * _integrand(i, W[E, b, j], W[US, b, j], t0)
                    W[KP, b, j] = 0.0
                    W[KI, b, j] = 0.0
                    W[KD, b, j] = 0.0
            if W[ALV, b, 0] < 0.5:
                for j in range(n):
                    W[V, b, j] = 0.0
                    W[A, b, j] = 0.0
        alive = W[ALV, b, 0] > 0.5
        for j in range(n):
            if advance:
                th = W[TH, b, j] + W[V, b, j] * dt
                W[TH, b, j] = th
                if anycont:
                    iq = I[NFLAGS + j]
                    if P[P_CONT, j] > 0.5:
                        qpin[b, iq] = math.cos(th)
                        qpin[b, iq + 1] = math.sin(th)
                    else:
                        qpin[b, iq] = th
            else:
                th = W[TH, b, j]
            if not control:
                continue
            v = W[V, b, j]
            e = RV[0, k, j] - th
            if anycont and P[P_CONT, j] > 0.5:
                e = ((e + math.pi) % _TWO_PI) - math.pi
            W[E, b, j] = e
            if ctrl:
                de = RV[1, k, j] - v
                if filt:
                    fi = W[FI, b, j]
                    fi = fi + (de - fi) * alpha
                    W[FI, b, j] = fi
                    de = fi
                u = W[KP, b, j] * e + W[KI, b, j] * W[Z, b, j] + W[KD, b, j] * de
                if grav:
                    u += W[GR, b, j]
                if not alive:
                    u = 0.0
                us = u
                dz = e
                if sat:
                    lim = P[P_LIM, j]
                    us = min(max(u, -lim), lim)
                    if aw and us != u and e * u > 0:
                        dz = 0.0
                W[US, b, j] = us
                W[Z, b, j] += dz * tc
            else:
                us = W[US, b, j]
            if rec:
                R[0, b, k, j] = th
                R[1, b, k, j] = v
                R[2, b, k, j] = us
                R[3, b, k, j] = e
            e2 = e * e
            ae = abs(e)
            if w_ise:
                W[S0, b, j] += e2
                if first:
                    W[F0, b, j] = e2
            if w_iae:
                W[S0 + 1, b, j] += ae
                if first:
                    W[F0 + 1, b, j] = ae
            if w_itae:
                f = ae * t
                W[S0 + 2, b, j] += f
                if first:
                    W[F0 + 2, b, j] = f
            if w_itse:
                f = e2 * t
                W[S0 + 3, b, j] += f
                if first:
                    W[F0 + 3, b, j] = f
            if w_eff:
                f = us * us
                W[S0 + 4, b, j] += f
                if first:
                    W[F0 + 4, b, j] = f
            au = abs(us)
            if au > W[PK, b, j]:
                W[PK, b, j] = au
            x = (th - P[P_QF, j]) * P[P_SGN, j]
            if x > W[EX, b, j]:
                W[EX, b, j] = x
            tau = us
            if damp:
                tau -= P[P_DAMP, j] * v
            if fric:
                tau -= P[P_FRIC, j] * math.tanh(v / P[P_CV, j])
            W[TAU, b, j] = tau


def run_euler(ro: _Rollout) -> None:
    """Run the rollout's Euler loop with the compiled kernel; leaves its fields as the numpy
    loop would, so ``ro.result()`` reads them."""
    from .simulate import INTEGRALS

    B, n = ro.B, ro.n
    W = np.zeros((SLOTS, B, n))
    W[TH], W[V] = ro.th, ro.v
    W[KP], W[KI], W[KD] = ro.K[:, 0], ro.K[:, 1], ro.K[:, 2]
    W[EX] = -np.inf
    qpin = ro.robot.to_pin_q(W[TH]) if ro.has_cont else W[TH]
    P = np.zeros((8, max(n, 4)))
    P[P_LIM, :n] = ro.lim
    P[P_DAMP, :n] = ro.damping
    P[P_FRIC, :n] = ro.friction
    P[P_CV, :n] = ro.coulomb_v if ro.has_friction else 1.0
    P[P_SGN, :n] = ro.sgn
    P[P_QF, :n] = ro.q_ref[-1]
    P[P_CONT, :n] = ro.robot.continuous
    P[P_F, :4] = (ro.dt, ro.tc, ro.alpha, ro.config.max_velocity)
    I = np.zeros(NFLAGS + n, dtype=np.int64)  # noqa: E741
    I[NFLAGS + ro.robot._q_simple[1]] = ro.robot._q_simple[0]
    I[NFLAGS + ro.robot._q_cont[1]] = ro.robot._q_cont[0]
    I[I_PER] = ro.per_update
    I[I_SAT] = ro.saturate
    I[I_AW] = ro.windup is not None
    I[I_FILT] = ro.filt is not None
    I[I_REC] = ro.config.record
    I[I_DAMP] = ro.has_damping
    I[I_FRIC] = ro.has_friction
    for i, name in enumerate(INTEGRALS):
        I[I_W0 + i] = name in ro.sums
    grav = ro.grav is not None
    I[I_GRAV] = grav
    I[I_CONT] = ro.has_cont
    W[ALV, :, 0] = 1.0
    W[DTV, :, 0] = ro.t[-1]
    R = ro.rec_all if ro.config.record else np.zeros((4, 1, 1, 1))
    RV = np.stack([ro.q_ref, ro.v_ref_used])

    gr_ = W[GR]
    aba = ro.dyn.aba_views(qpin, W[V], W[TAU], W[A])
    gravity = ro.dyn.gravity
    if grav:
        gravity(qpin, gr_)
    step(-1, CONTROL, W, qpin, P, RV, R, I)
    both = ADVANCE | CONTROL
    for k in range(ro.steps):
        aba()
        if grav:
            step(k, ADVANCE, W, qpin, P, RV, R, I)
            gravity(qpin, gr_)
            step(k, CONTROL, W, qpin, P, RV, R, I)
        else:
            step(k, both, W, qpin, P, RV, R, I)

    # Hand the final state back in the numpy loop's layout.
    ro.th[...] = W[TH]
    ro.v[...] = W[V]
    ro.X[:, 0] = W[E]
    ro.u_sat[...] = W[US]
    ro.peak_tau[...] = W[PK]
    ro.excursion[...] = W[EX]
    ro.alive[...] = W[ALV, :, 0] > 0.5
    ro.diverged_time[...] = W[DTV, :, 0]
    for i, name in enumerate(INTEGRALS):
        if name in ro.sums:
            ro.sums[name][...] = W[S0 + i]
            ro.first[name] = W[F0 + i].copy()
            if not ro.alive.all():
                ro.frozen[name] = W[FR + i].copy()
