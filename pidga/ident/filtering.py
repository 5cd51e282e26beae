"""Velocities and accelerations from logged positions, by a zero-phase low-pass filter.

The filter is a Butterworth low-pass of order ``order`` at ``cutoff`` Hz applied forward and
backward (as ``filtfilt`` does), so it delays nothing: its gain is ``|H(f)|^2 = 1 / (1 +
(f / cutoff)^(2 order))``, applied here in the frequency domain to the signal extended by its
mirror image at both ends (odd reflection about the end values, so no step is made at the
seams and the ends keep their slope). Derivatives are central differences of the filtered
signal. The efforts are filtered by the same filter, so that both sides of the dynamics see the
same attenuation (the usual "parallel filtering" of identification): a residual then says what
the model misses, not what the filter did.
"""

from __future__ import annotations

import numpy as np

from pidga.exceptions import ConfigError

#: Default cutoff [Hz] and order of the zero-phase filter.
CUTOFF = 10.0
ORDER = 4


def lowpass(x: np.ndarray, dt: float, cutoff: float = CUTOFF, order: int = ORDER) -> np.ndarray:
    """``x (N, ...)`` filtered along axis 0 by the zero-phase Butterworth low-pass."""
    if not cutoff > 0:
        raise ConfigError("--cutoff", f"must be > 0 [Hz], got {cutoff:g}")
    nyquist = 0.5 / dt
    if cutoff >= nyquist:
        raise ConfigError("--cutoff", f"{cutoff:g} Hz is at or above the log's Nyquist frequency {nyquist:g} Hz")
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    pad = min(n - 1, max(int(round(3.0 / (cutoff * dt))), 1))
    head = 2 * x[:1] - x[pad:0:-1]
    tail = 2 * x[-1:] - x[-2 : -pad - 2 : -1]
    ext = np.concatenate([head, x, tail], axis=0)
    f = np.fft.rfftfreq(ext.shape[0], dt)
    gain = 1.0 / (1.0 + (f / cutoff) ** (2 * order))
    shape = (-1,) + (1,) * (x.ndim - 1)
    out = np.fft.irfft(np.fft.rfft(ext, axis=0) * gain.reshape(shape), n=ext.shape[0], axis=0)
    return out[pad : pad + n]


def derivatives(q: np.ndarray, dt: float, cutoff: float = CUTOFF, order: int = ORDER) -> tuple[np.ndarray, ...]:
    """``(q_f, v, a)``: filtered positions and their first and second derivatives ``(N, n)``."""
    qf = lowpass(q, dt, cutoff, order)
    v = np.gradient(qf, dt, axis=0)
    a = np.gradient(v, dt, axis=0)
    return qf, v, a
