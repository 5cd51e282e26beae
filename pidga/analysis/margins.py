"""Poles and margins of a linearized loop: how far it is from instability, and where.

- **Poles**: the eigenvalues of the closed loop's step matrix; the spectral radius ``rho``
  (discrete; ``< 1`` stable), and for each pole the damping ratio ``zeta`` of its continuous
  equivalent ``s = ln(z) / T`` (``zeta = -Re s / |s|``). The least damped pole is reported with
  the joints its mode moves most.
- **Margins per joint**, the loop broken at that joint's actuator with the others closed (as a
  control engineer measures them on a real drive): the loop transfer ``L(z) = -C (zI - A)^-1 B``
  on the unit circle up to the Nyquist frequency (``L(s)`` on the imaginary axis for a
  continuous loop); the gain margin ``1/|L|`` where the phase crosses -180 degrees (the upper
  one: how much more gain the loop takes; a lower one, where less gain destabilizes it, is
  reported apart), the phase margin where ``|L|`` crosses 1: the extra phase lag that puts
  ``L`` on -1, ``(180 + angle L) mod 360`` in [0, 360) (python-control's ``180 + angle L``
  where that is below 180), and the delay margin ``PM / omega`` at that crossover [s]. A loop
  that never crosses has an infinite margin. Whether the closed loop is stable at all is the
  poles' verdict, not the margins'.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass

import numpy as np

from pidga.analysis.linear import LinearLoop

#: Frequency points per decade of the first pass (crossings are then refined by bisection).
POINTS_PER_DECADE = 50


@dataclass(frozen=True)
class JointMargins:
    """Margins of one joint's loop, broken at its actuator (``inf``: never crosses).

    Attributes:
        gain_margin_db: Upper gain margin [dB].
        gain_margin_low_db: Lower gain margin [dB] (negative: the gain may drop this much),
            or ``None`` where no crossing asks for one.
        phase_margin_deg: Phase margin [deg].
        delay_margin_s: Delay margin [s]: the pure delay the loop takes before instability.
        crossover_hz: Gain-crossover frequency [Hz] (``None``: none).
        phase_crossover_hz: Frequency of the upper gain margin [Hz] (``None``: none).
    """

    gain_margin_db: float
    gain_margin_low_db: float | None
    phase_margin_deg: float
    delay_margin_s: float
    crossover_hz: float | None
    phase_crossover_hz: float | None


@dataclass(frozen=True)
class Poles:
    """The closed loop's poles.

    Attributes:
        spectral_radius: Largest ``|z|`` of the step matrix (discrete; < 1 stable).
        growth_rate: Largest ``Re s`` of the continuous equivalents [1/s] (< 0 stable).
        least_damping: Smallest damping ratio ``zeta`` over the oscillatory poles (a real
            pole counts as 1, an unstable one as negative).
        least_damped_hz: Its natural frequency [Hz].
        mode_joints: The joints its mode moves most (largest share of the mode's positions).
        z: Every pole of the step matrix (complex).
    """

    spectral_radius: float
    growth_rate: float
    least_damping: float
    least_damped_hz: float
    mode_joints: tuple[str, ...]
    z: np.ndarray

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0


def damping_ratios(z: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """``(s, zeta)``: the continuous equivalents ``s = ln(z) / h`` of discrete poles ``z``
    (any shape) and their damping ratios. A real stable pole is not oscillatory and counts as
    1; an unstable one keeps its negative ratio."""
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.log(np.asarray(z).astype(complex)) / h
        mag = np.abs(s)
        zeta = np.where(mag > 0, -s.real / np.where(mag > 0, mag, 1.0), 1.0)
    oscillatory = np.abs(s.imag) > 1e-9 * np.maximum(mag, 1.0)
    return s, np.where(oscillatory | (s.real > 0), zeta, 1.0)


def without_sinks(step: np.ndarray) -> np.ndarray:
    """``step`` ``(..., nx, nx)`` with the eigenvalue of every *sink* state set to 0: a state
    that drives no other (its column is zero off the diagonal), such as the integral of a joint
    with Ki = 0 (a PD, or MuJoCo's position actuator). It only accumulates the error; its
    eigenvalue of exactly 1 is no mode of the loop, and the others are unchanged (the matrix
    is block triangular)."""
    out = np.array(step, dtype=float, copy=True)
    nx = out.shape[-1]
    diagonal = np.diagonal(out, axis1=-2, axis2=-1).copy()
    off = np.abs(out).sum(axis=-2) - np.abs(diagonal)
    sink = off == 0
    if sink.any():
        idx = np.arange(nx)
        out[..., idx, idx] = np.where(sink, 0.0, diagonal)
    return out


def poles(loop: LinearLoop) -> Poles:
    """The closed loop's poles, their damping and the least damped mode (sink states, such
    as the integral of a joint with Ki = 0, left out: :func:`without_sinks`)."""
    step = without_sinks(loop.step_matrix())
    h = loop.period if not loop.continuous else loop.dt
    values, vectors = np.linalg.eig(step)
    radius = float(np.max(np.abs(values)))
    s, zeta = damping_ratios(values, h)
    growth = float(np.max(s.real))
    mag = np.abs(s)
    i = int(np.argmin(zeta))
    n = len(loop.joint_names)
    share = np.abs(vectors[:n, i])
    total = share.sum()
    joints: tuple[str, ...] = ()
    if total > 0:
        share = share / total
        order = np.argsort(share)[::-1]
        joints = tuple(loop.joint_names[k] for k in order if share[k] >= 0.5 * share[order[0]])
    return Poles(radius, growth, float(zeta[i]), float(mag[i] / (2 * math.pi)), joints, values)


def frequency_response(loop: LinearLoop, j: int, omega: np.ndarray) -> np.ndarray:
    """``L(e^{i omega T})`` (or ``L(i omega)``) of joint ``j``'s broken loop at ``omega`` [rad/s]."""
    return _response(loop, *loop.broken_at(j), np.asarray(omega, dtype=float))


def _response(loop: LinearLoop, A: np.ndarray, B: np.ndarray, C: np.ndarray, omega: np.ndarray) -> np.ndarray:
    x = np.exp(1j * omega * loop.period) if not loop.continuous else 1j * omega
    stack = x[:, None, None] * np.eye(len(A))[None] - A[None]
    rhs = np.broadcast_to(B.astype(complex), (len(omega),) + B.shape)
    return -(C[None] @ np.linalg.solve(stack, rhs))[:, 0, 0]


def _grid(loop: LinearLoop) -> np.ndarray:
    return frequency_grid(loop.period, loop.dt)


def frequency_grid(period: float, dt: float) -> np.ndarray:
    """The first pass's frequencies [rad/s]: from 1e-2 rad/s to the Nyquist frequency of the
    control period (to ``10 / dt`` for a continuous loop), :data:`POINTS_PER_DECADE` a decade."""
    top = math.pi / period if period else 10.0 / dt
    low = 1e-2
    decades = math.log10(top / low)
    return np.logspace(math.log10(low), math.log10(top), int(decades * POINTS_PER_DECADE) + 2)


def _refine(f, a: float, b: float, iterations: int = 34) -> float:  # type: ignore[no-untyped-def]
    fa = f(a)
    for _ in range(iterations):
        m = 0.5 * (a + b)
        fm = f(m)
        if (fm > 0) == (fa > 0):
            a, fa = m, fm
        else:
            b = m
    return 0.5 * (a + b)


def joint_margins(loop: LinearLoop, j: int) -> JointMargins:
    """Gain, phase and delay margins of joint ``j``'s loop broken at its actuator."""
    omega = _grid(loop)
    A, B, C = loop.broken_at(j)
    L = _response(loop, A, B, C, omega)

    def at(w: float) -> complex:
        # One frequency: a plain solve (the stacked one's overhead is for many).
        x = cmath.exp(1j * w * loop.period) if not loop.continuous else 1j * w
        return complex(-(C @ np.linalg.solve(x * np.eye(len(A)) - A, B.astype(complex)))[0, 0])

    # Every crossing located on the grid by linear interpolation; only the ones that set a
    # margin are refined (a noisy loop may cross many times where it does not matter).
    def located(values: np.ndarray, ks: np.ndarray) -> np.ndarray:
        a, b = values[ks], values[ks + 1]
        return omega[ks] + (omega[ks + 1] - omega[ks]) * a / (a - b)

    logmag = np.log(np.maximum(np.abs(L), 1e-300))
    pm, dm, wc = math.inf, math.inf, None
    gain_ks = np.flatnonzero(np.sign(logmag[:-1]) != np.sign(logmag[1:]))
    if gain_ks.size:
        rough_w = located(logmag, gain_ks)
        margins = (np.degrees(np.angle(_response(loop, A, B, C, rough_w))) + 180.0) % 360.0
        delays = np.where(margins > 0, np.radians(margins) / rough_w, 0.0)
        best = int(np.argmin(margins))
        k = gain_ks[best]
        w = _refine(lambda x: math.log(max(abs(at(x)), 1e-300)), omega[k], omega[k + 1])
        pm = (math.degrees(cmath.phase(at(w))) + 180.0) % 360.0  # the extra lag that puts L on -1, in [0, 360)
        wc = w
        others = np.delete(delays, best)
        dm = min([math.radians(pm) / w if pm > 0 else 0.0] + others.tolist())
    # Phase crossovers: Im L = 0 with Re L < 0 (the phase at -180 degrees); a discrete loop's L
    # is real at the Nyquist frequency, a crossover there when negative. Those above the first
    # gain crossover set the (upper) gain margin, negative when the loop is past it; those below
    # it, where the loop gain is high, a lower one.
    gm, gm_low, wp = math.inf, None, None
    im = L.imag
    ks = np.flatnonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (L.real[:-1] < 0))
    found_w = located(im, ks) if ks.size else np.zeros(0)
    found_k = ks
    values = _response(loop, A, B, C, found_w) if ks.size else np.zeros(0, dtype=complex)
    if loop.period and L[-1].real < 0:
        keep = found_k < len(omega) - 2  # a grid crossing next to Nyquist is that same one
        found_w = np.append(found_w[keep], omega[-1])
        found_k = np.append(found_k[keep], -1)
        values = np.append(values[keep], L[-1])
    first_wc = float(omega[gain_ks[0]]) if gain_ks.size else None
    best_up: tuple[float, float, int] | None = None
    for w, k, value in zip(found_w.tolist(), found_k.tolist(), values.tolist(), strict=True):
        if value.real >= 0:
            continue
        db = -20.0 * math.log10(max(abs(value), 1e-300))
        if first_wc is None or w >= first_wc:
            if best_up is None or db < best_up[0]:
                best_up = (db, w, k)
        elif db <= 0 and (gm_low is None or db > gm_low):
            gm_low = db
    if best_up is not None:
        db, w, k = best_up
        if k != -1:
            w = _refine(lambda x: at(x).imag, omega[k], omega[k + 1])
            db = -20.0 * math.log10(max(abs(at(w)), 1e-300))
        gm, wp = db, w
    return JointMargins(
        gain_margin_db=gm,
        gain_margin_low_db=gm_low,
        phase_margin_deg=pm,
        delay_margin_s=dm,
        crossover_hz=None if wc is None else wc / (2 * math.pi),
        phase_crossover_hz=None if wp is None else wp / (2 * math.pi),
    )
