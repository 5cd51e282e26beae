"""Every joint's phase and gain margin for a whole population at once, for the search.

:func:`pidga.analysis.margins.joint_margins` breaks one gain set's loop at one joint and solves
``(zI - A_j) x = B_j`` at every frequency: fine for a report, far too slow for a search that
judges thousands of gain sets. Here one eigendecomposition per individual serves all its
joints. With the closed loop ``A = M + G K`` and joint ``j``'s loop broken at its actuator
(``A_j = A - G_j K_j``), the Sherman-Morrison formula gives

    ``L_j(z) = -H_j / (1 + H_j)``,  ``H_j(z) = K_j (zI - A)^-1 G_j = sum_k r_jk / (z - lambda_k)``

with the residues ``r_jk = (K V)_jk (V^-1 G)_kj`` of the closed loop's eigenvalues
``lambda_k`` and eigenvectors ``V``: a population's responses on the whole grid cost one
multiply-add per pole. Only stable closed loops are analysed (their poles are off the unit
circle); an individual whose eigenvectors are ill-conditioned is evaluated by direct solves.
The crossings are those of :func:`~pidga.analysis.margins.joint_margins`: located on the same
grid (log-frequency interpolation) and refined by four regula-falsi steps, so the search and
the report agree to a small fraction of a degree (tested).
"""

from __future__ import annotations

import numpy as np

from pidga.analysis.linear import LoopFamily
from pidga.analysis.margins import frequency_grid

#: Eigenvector matrices worse conditioned than this are evaluated by direct solves.
MAX_CONDITION = 1e8
#: Regula-falsi steps refining each located crossing.
REFINE_STEPS = 4


class _Responses:
    """``H_j`` of a batch of closed loops at any frequencies, one joint per entry."""

    def __init__(self, closed: np.ndarray, G: np.ndarray, K: np.ndarray, period: float) -> None:
        self.period = period
        lam, V = np.linalg.eig(closed)
        self.direct = np.linalg.cond(V) > MAX_CONDITION
        self.closed, self.G, self.K = closed, G, K
        KV = K.astype(complex) @ V
        VG = np.linalg.solve(np.where(self.direct[:, None, None], np.eye(len(G))[None], V), G.astype(complex)[None])
        self.lam = lam
        self.residues = KV * np.swapaxes(VG, 1, 2)  # (P, n, nx): r_jk

    def point(self, omega: np.ndarray) -> np.ndarray:
        return np.exp(1j * omega * self.period) if self.period else 1j * omega

    def grid(self, omega: np.ndarray) -> np.ndarray:
        """``H`` ``(P, W, n)`` on a common grid ``(W,)``."""
        z = self.point(omega)
        H = np.einsum("pwk,pjk->pwj", 1.0 / (z[None, :, None] - self.lam[:, None, :]), self.residues)
        for p in np.flatnonzero(self.direct):
            stack = z[:, None, None] * np.eye(len(self.G))[None] - self.closed[p][None]
            X = np.linalg.solve(stack, np.broadcast_to(self.G.astype(complex), (len(z),) + self.G.shape))
            H[p] = np.einsum("jx,wxj->wj", self.K[p], X)
        return H

    def at(self, p: np.ndarray, j: np.ndarray, omega: np.ndarray) -> np.ndarray:
        """``H`` of individual ``p[i]``'s joint ``j[i]`` at ``omega[i]`` ``(N,)``."""
        z = self.point(omega)
        H = np.sum(self.residues[p, j] / (z[:, None] - self.lam[p]), axis=1)
        for i in np.flatnonzero(self.direct[p]):
            x = np.linalg.solve(z[i] * np.eye(len(self.G)) - self.closed[p[i]], self.G[:, j[i]].astype(complex))
            H[i] = self.K[p[i], j[i]] @ x
        return H


def _loop(H: np.ndarray) -> np.ndarray:
    return -H / (1.0 + H)


def _crossings(values: np.ndarray, mask: np.ndarray, omega: np.ndarray, f, steps: int = REFINE_STEPS):  # type: ignore[no-untyped-def]
    """Where ``values`` ``(P, W, n)`` change sign between grid points (``mask`` true): the
    indices ``(p, k, j)`` and the refined frequencies, by regula falsi in log-frequency on
    ``f(p, j, omega)`` (the same real function sampled by ``values``)."""
    p, k, j = np.nonzero(mask)
    if not p.size:
        return p, k, j, np.zeros(0)
    lo, hi = np.log(omega[k]), np.log(omega[k + 1])
    flo, fhi = values[p, k, j], values[p, k + 1, j]
    for step in range(steps + 1):
        with np.errstate(divide="ignore", invalid="ignore"):
            mid = np.where(fhi != flo, lo + (hi - lo) * flo / (flo - fhi), 0.5 * (lo + hi))
        mid = np.clip(np.nan_to_num(mid, nan=0.5), np.minimum(lo, hi), np.maximum(lo, hi))
        if step == steps:
            break
        fm = f(p, j, np.exp(mid))
        left = np.sign(fm) == np.sign(flo)
        lo, flo = np.where(left, mid, lo), np.where(left, fm, flo)
        hi, fhi = np.where(left, hi, mid), np.where(left, fhi, fm)
    return p, k, j, np.exp(mid)


def population_margins(
    fam: LoopFamily, kp: np.ndarray, ki: np.ndarray, kd: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(phase_margin_deg, gain_margin_db)`` ``(P, n)`` of gains ``(P, n)`` each about
    ``fam``'s pose, as :func:`~pidga.analysis.margins.joint_margins` defines them (``inf``:
    no crossing). The closed loops must be stable."""
    closed, K = fam.matrices(kp, ki, kd)
    P, n = K.shape[:2]
    omega = frequency_grid(fam.period, fam.dt)
    resp = _Responses(closed, fam.G, K, fam.period)
    L = _loop(resp.grid(omega))  # (P, W, n)
    pm = np.full((P, n), np.inf)
    gm = np.full((P, n), np.inf)

    def logmag(p, j, w):  # type: ignore[no-untyped-def]
        return np.log(np.maximum(np.abs(_loop(resp.at(p, j, w))), 1e-300))

    def imag(p, j, w):  # type: ignore[no-untyped-def]
        return _loop(resp.at(p, j, w)).imag

    mag = np.log(np.maximum(np.abs(L), 1e-300))
    cross = np.sign(mag[:, :-1]) != np.sign(mag[:, 1:])
    p, _, j, w = _crossings(mag, cross, omega, logmag)
    if p.size:
        margin = (np.degrees(np.angle(_loop(resp.at(p, j, w)))) + 180.0) % 360.0
        np.minimum.at(pm, (p, j), margin)
    # The first gain crossing's grid frequency: phase crossovers at or above it set the upper
    # gain margin (none crossing: all of them).
    any_cross = cross.any(axis=1)
    first = np.where(any_cross, omega[np.argmax(cross, axis=1)], 0.0)  # (P, n)
    im = L.imag
    phase = (np.sign(im[:, :-1]) != np.sign(im[:, 1:])) & (L.real[:, :-1] < 0)
    if fam.period:
        phase[:, -1] &= ~(L.real[:, -1] < 0)  # next to Nyquist: the same crossover as Nyquist's
    p, _, j, w = _crossings(im, phase, omega, imag)
    if p.size:
        value = _loop(resp.at(p, j, w))
        db = -20.0 * np.log10(np.maximum(np.abs(value), 1e-300))
        keep = (value.real < 0) & (w >= first[p, j])
        np.minimum.at(gm, (p[keep], j[keep]), db[keep])
    if fam.period:
        last = L[:, -1]
        db = -20.0 * np.log10(np.maximum(np.abs(last), 1e-300))
        gm = np.where((last.real < 0) & (omega[-1] >= first), np.minimum(gm, db), gm)
    return pm, gm
