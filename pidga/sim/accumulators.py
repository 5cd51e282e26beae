"""What a batched simulation accumulates while it runs: integral costs, peaks and divergence.

The integral costs (:data:`pidga.sim.config.INTEGRALS`) are summed sample by sample with the
trapezoidal rule, so a tuner gets them without storing trajectories. An individual whose state
stops being finite or whose speed exceeds the limit is stopped: its sums are closed at its last
good sample (:func:`close_at_divergence`) and it is held where it was.

The compiled functions here are called by every integrator of :mod:`pidga.sim.integrators`; their
records (:data:`COSTS`, :data:`INDIVIDUAL`, :data:`GOAL`, :data:`SETTINGS`) name every field.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

from pidga.sim.config import INTEGRALS
from pidga.sim.metrics import integrand

_K = len(INTEGRALS)

#: Running costs of one individual on one joint.
COSTS = np.dtype(
    [
        ("running", np.float64, (_K,)),  # sum of the integrand over the samples so far
        ("first", np.float64, (_K,)),  # integrand at sample 0 (the trapezoid's half weight)
        ("frozen", np.float64, (_K,)),  # sum closed at divergence
        ("peak_torque", np.float64),  # largest |tau| [N*m or N]
        ("peak_velocity", np.float64),  # largest |v| [rad/s or m/s]
        ("excursion", np.float64),  # largest (q - q_final) * sign(step) [rad or m]
    ]
)

#: Fate of one individual.
INDIVIDUAL = np.dtype([("alive", np.uint8), ("diverged_time", np.float64)])

#: What overshoot is measured against, per joint.
GOAL = np.dtype([("final_reference", np.float64), ("step_sign", np.float64)])

#: Which costs to accumulate, and when an individual counts as diverged.
SETTINGS = np.dtype([("on", np.uint8, (_K,)), ("mask", np.int64), ("max_velocity", np.float64)])


def settings(integrals: Sequence[str], max_velocity: float) -> np.ndarray:
    """The :data:`SETTINGS` record: costs to accumulate (names of ``INTEGRALS``), speed limit."""
    rec = np.zeros(1, dtype=SETTINGS)
    on = [name in integrals for name in INTEGRALS]
    rec["on"][0] = on
    rec["mask"] = sum(1 << i for i, flag in enumerate(on) if flag)
    rec["max_velocity"] = max_velocity
    return rec


def initial(batch: int, n: int, horizon: float) -> tuple[np.ndarray, np.ndarray]:
    """Empty :data:`COSTS` ``(B, n)`` and living :data:`INDIVIDUAL` ``(B,)`` records."""
    costs = np.zeros((batch, n), dtype=COSTS)
    costs["excursion"] = -np.inf
    individuals = np.zeros(batch, dtype=INDIVIDUAL)
    individuals["alive"] = 1
    individuals["diverged_time"] = horizon
    return costs, individuals


def goal(q0: np.ndarray, final_reference: np.ndarray) -> np.ndarray:
    """The :data:`GOAL` records ``(n,)`` of a move from ``q0`` to ``final_reference``."""
    rec = np.zeros(len(q0), dtype=GOAL)
    rec["final_reference"] = final_reference
    rec["step_sign"] = np.sign(final_reference - q0)
    return rec


@njit(cache=True, nogil=True, error_model="numpy")
def mask(cfg) -> int:  # pragma: no cover - compiled
    """The costs switched on in the :data:`SETTINGS` record, as bits ``1 << kind`` of one integer
    (read once per compiled call and kept in a register)."""
    return cfg.mask


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def accumulate(
    c, on: int, e: float, tau: float, q: float, v: float, g, t: float, first: bool
) -> None:  # pragma: no cover
    """Add the sample at time ``t`` (error ``e``, torque ``tau``, position ``q``, velocity
    ``v``) to ``c``; ``on`` is :func:`mask`."""
    for i in range(_K):
        if on & (1 << i):
            f = integrand(i, e, tau, t)
            c.running[i] += f
            if first:
                c.first[i] = f
    a = abs(tau)
    if a > c.peak_torque:
        c.peak_torque = a
    w = abs(v)
    if w > c.peak_velocity:
        c.peak_velocity = w
    x = (q - g.final_reference) * g.step_sign
    if x > c.excursion:
        c.excursion = x


@njit(cache=True, nogil=True, error_model="numpy")
def close_at_divergence(c, on: int, e: float, tau: float, t: float) -> None:  # pragma: no cover - compiled
    """Close the trapezoid at the last good sample (time ``t``): the sums stop there."""
    for i in range(_K):
        if on & (1 << i):
            c.frozen[i] = c.running[i] - 0.5 * integrand(i, e, tau, t)


@njit(cache=True, nogil=True, error_model="numpy")
def finish(costs, individuals, cfg, dt: float, t: float, e, tau, out) -> None:  # pragma: no cover - compiled
    """The integrals ``out (K, B, n)`` from the sums, closed with the last sample ``e, tau`` at ``t``."""
    for b in range(costs.shape[0]):
        alive = individuals[b].alive != 0
        for j in range(costs.shape[1]):
            c = costs[b, j]
            for i in range(_K):
                if not cfg.on[i]:
                    continue
                if alive:
                    value = dt * c.running[i] - 0.5 * dt * (c.first[i] + integrand(i, e[b, j], tau[b, j], t))
                else:
                    value = dt * c.frozen[i] - 0.5 * dt * c.first[i]
                out[i, b, j] = max(value, 0.0)


def integrals(
    costs: np.ndarray, individuals: np.ndarray, cfg: np.ndarray, dt: float, t: float, e: np.ndarray, tau: np.ndarray
) -> dict[str, np.ndarray]:
    """The accumulated integral costs by name, each ``(B, n)``."""
    out = np.zeros((_K, *costs.shape))
    finish(costs, individuals, cfg[0], dt, t, np.ascontiguousarray(e), np.ascontiguousarray(tau), out)
    return {name: out[i] for i, name in enumerate(INTEGRALS) if cfg["on"][0, i]}
