"""Performance metrics of joint responses, per individual and per joint.

Every function takes batch-first arrays: time ``t (T,)`` and signals ``(B, T, n)`` (any
leading shape works) and returns ``(B, n)``. Integrals use the trapezoidal rule.
Time-domain metrics (overshoot, rise and settling time) are defined against the *final*
reference value ``r`` and the initial position ``y0``, with the step ``r - y0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

if TYPE_CHECKING:
    from pidga.sim.result import SimResult

#: Settling band, as a fraction of the step.
SETTLING_BAND = 0.02
#: Rise-time thresholds, as fractions of the step.
RISE_LOW, RISE_HIGH = 0.1, 0.9
#: Steps smaller than this [rad or m] are treated as no step: overshoot 0, times 0.
MIN_STEP = 1e-9


def unsettled(final_error: float, step: float) -> bool:
    """The joint ends outside its settling band: :data:`SETTLING_BAND` of its move (of 1 rad or
    m without a move), the one criterion of "settle: never" and of NOT SETTLED."""
    width = SETTLING_BAND * abs(step) if abs(step) > MIN_STEP else SETTLING_BAND
    return abs(final_error) > width


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def integrand(kind: int, e: float, tau: float, t: float) -> float:  # pragma: no cover - compiled
    """The integrand of cost ``INTEGRALS[kind]`` at one sample: error ``e``, torque ``tau``, time ``t``.

    ``ise`` e^2, ``iae`` |e|, ``itae`` t|e|, ``itse`` t e^2, ``effort`` tau^2.
    """
    if kind == 0:
        return e * e
    if kind == 1:
        return abs(e)
    if kind == 2:
        return abs(e) * t
    if kind == 3:
        return e * e * t
    return tau * tau


def _trapz(t: np.ndarray, f: np.ndarray) -> np.ndarray:
    return np.trapezoid(f, t, axis=-2)


def ise(t: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Integral of squared error, ``int e(t)^2 dt`` [rad^2*s] (the paper's eq. 5, per joint)."""
    return _trapz(t, e * e)


def iae(t: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Integral of absolute error, ``int |e(t)| dt`` [rad*s]."""
    return _trapz(t, np.abs(e))


def itae(t: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Integral of time-weighted absolute error, ``int t |e(t)| dt`` [rad*s^2]."""
    return _trapz(t, t[:, None] * np.abs(e))


def itse(t: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Integral of time-weighted squared error, ``int t e(t)^2 dt`` [rad^2*s^2]."""
    return _trapz(t, t[:, None] * e * e)


def control_effort(t: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Control effort, ``int tau(t)^2 dt`` [N^2*m^2*s]."""
    return _trapz(t, tau * tau)


def peak_torque(tau: np.ndarray) -> np.ndarray:
    """Largest ``|tau(t)|`` [N*m or N]."""
    return np.abs(tau).max(axis=-2)


def overshoot(y: np.ndarray, y0: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Percent overshoot: ``100 * max_t((y - r) * sign(r - y0)) / |r - y0|``, at least 0.

    Zero where the step ``|r - y0|`` is below :data:`MIN_STEP`.
    """
    step = r - y0
    size = np.abs(step)
    past = ((y - r[..., None, :]) * np.sign(step)[..., None, :]).max(axis=-2)
    with np.errstate(divide="ignore", invalid="ignore"):
        pct = np.where(size > MIN_STEP, 100.0 * np.maximum(past, 0.0) / np.where(size > 0, size, 1.0), 0.0)
    return pct


def _first_time(t: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """First time where ``mask`` holds along the time axis; ``inf`` where it never does."""
    hit = mask.any(axis=-2)
    idx = mask.argmax(axis=-2)
    return np.where(hit, t[idx], math.inf)


def rise_time(t: np.ndarray, y: np.ndarray, y0: np.ndarray, r: np.ndarray) -> np.ndarray:
    """10-90 % rise time [s]: from first reaching 10 % of the step to first reaching 90 %.

    ``inf`` where 90 % is never reached; 0 where there is no step.
    """
    step = r - y0
    size = np.abs(step)
    with np.errstate(divide="ignore", invalid="ignore"):
        progress = (y - y0[..., None, :]) * np.sign(step)[..., None, :] / np.where(size > 0, size, 1.0)[..., None, :]
    t_low = _first_time(t, progress >= RISE_LOW)
    t_high = _first_time(t, progress >= RISE_HIGH)
    with np.errstate(invalid="ignore"):
        out = np.where(np.isfinite(t_high), t_high - t_low, math.inf)
    return np.where(size > MIN_STEP, out, 0.0)


def settling_time(
    t: np.ndarray, y: np.ndarray, y0: np.ndarray, r: np.ndarray, band: float = SETTLING_BAND
) -> np.ndarray:
    """Settling time [s]: the last time the response is outside ``r +- band*|r - y0|``.

    More precisely the first sample time after the last sample outside the band: 0 if the
    response never leaves it, ``inf`` if it is outside at the end of the horizon (never settles).
    Where there is no step, the band is ``band`` in absolute units [rad or m].
    """
    size = np.abs(r - y0)
    width = np.where(size > MIN_STEP, band * size, band)
    outside = np.abs(y - r[..., None, :]) > width[..., None, :]
    any_out = outside.any(axis=-2)
    last = outside.shape[-2] - 1 - outside[..., ::-1, :].argmax(axis=-2)
    at_end = outside[..., -1, :]
    t_after = t[np.minimum(last + 1, t.size - 1)]
    return np.where(~any_out, 0.0, np.where(at_end, math.inf, t_after))


_PER_JOINT = (
    "ise",
    "iae",
    "itae",
    "itse",
    "effort",
    "peak_torque",
    "effort_limit",
    "saturated",
    "peak_velocity",
    "velocity_limit",
    "velocity_ratio",
    "overshoot",
    "steady_state_error",
    "rise_time",
    "settling_time",
)


@dataclass(frozen=True)
class Metrics:
    """All metrics of a batched run, each ``(B, n)`` per individual and joint.

    Attributes:
        ise, iae, itae, itse: Integral error costs (see the functions of the same names), or
            ``None`` where the simulation was told not to accumulate them.
        effort: ``int tau^2 dt``, or ``None``.
        peak_torque: Largest ``|tau|`` [N*m or N]; ``effort_limit`` the URDF's (``inf``: none).
        saturated: Fraction of the samples with the torque at the effort limit, or ``None``
            if not recorded.
        peak_velocity: Largest ``|v|`` [rad/s or m/s]; ``velocity_limit`` the URDF's (``inf``:
            none); ``velocity_ratio`` their ratio (above 1: the limit was exceeded).
        overshoot: Percent overshoot [%].
        steady_state_error: ``|e|`` at the end of the horizon [rad or m].
        rise_time: 10-90 % rise time [s] (``inf``: never reached), or ``None`` if not recorded.
        settling_time: 2 % settling time [s] (``inf``: never settles), or ``None``.
        diverged: ``(B,)`` whether each individual was stopped.
        joint_names: Joint names, in array order.
    """

    ise: np.ndarray | None
    iae: np.ndarray | None
    itae: np.ndarray | None
    itse: np.ndarray | None
    effort: np.ndarray | None
    peak_torque: np.ndarray
    overshoot: np.ndarray
    steady_state_error: np.ndarray
    rise_time: np.ndarray | None
    settling_time: np.ndarray | None
    diverged: np.ndarray
    joint_names: tuple[str, ...]
    effort_limit: np.ndarray | None = None
    saturated: np.ndarray | None = None
    peak_velocity: np.ndarray | None = None
    velocity_limit: np.ndarray | None = None
    velocity_ratio: np.ndarray | None = None
    step: np.ndarray | None = None

    def row(self, index: int) -> dict[str, object]:
        """JSON-friendly metrics of one individual: totals and a dict per joint.

        Infinite times (never reached / never settled) become ``None``; so do the totals of a
        diverged individual, whose ISE up to its divergence is ``ise_until_divergence``.
        """

        def clean(x: float) -> float | None:
            return float(x) if math.isfinite(float(x)) else None

        def total(values: np.ndarray | None) -> float | None:
            return None if values is None else float(values[index].sum())

        per_joint = {}
        for j, name in enumerate(self.joint_names):
            entry: dict[str, float | None] = {}
            for key in _PER_JOINT:
                value = getattr(self, key)
                entry[key] = None if value is None else clean(value[index, j])
            if self.step is not None and entry["steady_state_error"] is not None:
                entry["settled"] = not unsettled(entry["steady_state_error"], float(self.step[j]))
            per_joint[name] = entry
        diverged = bool(self.diverged[index])
        totals = {name: total(getattr(self, name)) for name in ("ise", "iae", "itae", "itse")}
        if diverged:
            # A stopped individual's integrals end at its divergence: reported apart, so that
            # its cost never reads as better than a controller that worked.
            return {
                **{name: None for name in totals},
                "ise_until_divergence": totals["ise"],
                "diverged": True,
                "joints": per_joint,
            }
        return {**totals, "diverged": False, "joints": per_joint}


def compute_metrics(result: SimResult) -> Metrics:
    """Metrics of every individual of a simulation.

    Integral costs come from the simulator's running sums (exactly the trapezoidal rule on the
    samples); rise and settling times need recorded trajectories and are ``None`` otherwise.
    """
    size = np.abs(result.step)
    with np.errstate(divide="ignore", invalid="ignore"):
        pct = np.where(size > MIN_STEP, 100.0 * result.peak_excursion / np.where(size > 0, size, 1.0), 0.0)
    rise = settle = None
    if result.q is not None:
        y0 = result.q[:, 0, :]
        r = np.broadcast_to(result.q_ref[-1], y0.shape)
        rise = rise_time(result.t, result.q, y0, r)
        settle = settling_time(result.t, result.q, y0, r)
    shape = result.peak_tau.shape
    effort = velocity = ratio = saturated = None
    if result.effort_limit is not None:
        effort = np.broadcast_to(result.effort_limit, shape)
        if result.tau is not None:
            at_limit = np.abs(result.tau) >= (1.0 - 1e-9) * effort[:, None, :]
            saturated = at_limit.mean(axis=1)
    if result.velocity_limit is not None and result.peak_velocity is not None:
        velocity = np.broadcast_to(result.velocity_limit, shape)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(np.isfinite(velocity), result.peak_velocity / velocity, 0.0)
    return Metrics(
        ise=result.integrals.get("ise"),
        iae=result.integrals.get("iae"),
        itae=result.integrals.get("itae"),
        itse=result.integrals.get("itse"),
        effort=result.integrals.get("effort"),
        peak_torque=result.peak_tau,
        overshoot=pct,
        steady_state_error=np.abs(result.final_error),
        rise_time=rise,
        settling_time=settle,
        diverged=result.diverged,
        joint_names=result.joint_names,
        effort_limit=effort,
        saturated=saturated,
        peak_velocity=result.peak_velocity,
        velocity_limit=velocity,
        velocity_ratio=ratio,
        step=np.asarray(result.step, dtype=float),
    )
