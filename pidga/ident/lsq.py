"""Weighted, sign-constrained linear least squares with a covariance that holds for a real log.

:func:`solve` fits the identification's regressor ``(K, n, p)`` (time rows, joints,
parameters): unweighted, then each joint weighted by its residual scale; physical parameters
(armature, friction, mass, a mass factor's ``s - 1 >= -1``) held at their bound where the
unconstrained estimate leaves it, the rest refitted. The covariance is the
heteroscedasticity-and-autocorrelation-consistent (Newey-West, Bartlett kernel) sandwich over
the time rows, never below the white-noise ``s^2 (W^T W)^-1``: the residuals of a real log are
coloured by model error.
"""

from __future__ import annotations

import numpy as np

from pidga.exceptions import ConfigError

#: A singular value of the column-scaled regressor below this fraction of the largest: the log
#: cannot tell the parameters involved apart.
MIN_SINGULAR = 1e-6


class NotExcited(ConfigError):
    """The log cannot identify some parameters (named in the message)."""


def solve(columns, target, names, lag=0, signed_mass=False):  # type: ignore[no-untyped-def]
    """Weighted, sign-constrained least squares: estimate, covariance (autocorrelation-
    consistent over ``lag`` time rows, see the module docstring), held at 0, condition."""
    k_rows, n, p = columns.shape
    norms = np.linalg.norm(columns.reshape(k_rows * n, p), axis=0)
    dead = norms <= MIN_SINGULAR * max(float(norms.max()), 1e-300)
    if dead.any():
        raise NotExcited(
            "--log",
            f"no effort in the log depends on {', '.join(n for n, d in zip(names, dead, strict=True) if d)} "
            "(not excited): move the joints that carry it, or leave it out with --params",
        )
    free = np.ones(p, dtype=bool)
    joint_terms = (".armature", ".damping", ".friction")
    signed = np.array([nm.endswith(joint_terms) or (nm == "payload.mass" and not signed_mass) for nm in names])
    shift = np.array([1.0 if nm.endswith(".mass_scale") else 0.0 for nm in names])  # s - 1 >= -1
    weights = np.ones(n)
    for _ in range(2):  # unweighted, then weighted by each joint's residual scale
        w = weights
        W = (columns / w[None, :, None]).reshape(k_rows * n, p)
        y = (target / w[None, :]).reshape(k_rows * n)
        free[:] = True
        for _ in range(p):
            theta = np.zeros(p)
            theta[free] = np.linalg.lstsq(W[:, free], y + W[:, ~free] @ shift[~free], rcond=None)[0]
            theta[~free] = -shift[~free]
            negative = free & (signed | (shift > 0)) & (theta + shift < 0)
            if not negative.any():
                break
            free &= ~negative
        resid = (target - np.einsum("knp,p->kn", columns, theta)).reshape(k_rows, n)
        used = np.maximum(np.count_nonzero(np.abs(columns).sum(axis=2), axis=0), 1)
        rms = np.sqrt(np.sum(resid**2, axis=0) / used)
        weights = np.maximum(rms, 1e-9 * max(np.abs(target).max(), 1e-12))
    Wf = W[:, free]
    names_free = [nm for nm, f in zip(names, free, strict=True) if f]
    scale = np.linalg.norm(Wf, axis=0)
    u, s, vt = np.linalg.svd(Wf / scale, full_matrices=False)
    weak = s < MIN_SINGULAR * s[0]
    if weak.any():
        involved = sorted({names_free[i] for row in vt[weak] for i in np.flatnonzero(np.abs(row) > 0.3)})
        raise NotExcited(
            "--log",
            f"the log cannot tell {', '.join(involved)} apart (not excited): move those joints more, "
            "or leave parameters out with --params",
        )
    dof = max(int(np.count_nonzero(np.abs(W).sum(axis=1))) - int(free.sum()), 1)
    s2 = float(np.sum((y - W @ theta) ** 2) / dof)
    cov = np.zeros((p, p))
    inv = (vt.T / s**2) @ vt / np.outer(scale, scale)  # (W^T W)^-1 on the free columns
    white = s2 * inv
    if lag > 0:
        e = (y - W @ theta).reshape(k_rows, n)
        g = np.einsum("knp,kn->kp", W.reshape(k_rows, n, p)[:, :, free], e)  # score per time row
        meat = g.T @ g
        for lg in range(1, min(lag, k_rows - 1) + 1):
            gamma = g[lg:].T @ g[:-lg]
            meat += (1.0 - lg / (lag + 1.0)) * (gamma + gamma.T)
        hac = inv @ meat @ inv * (k_rows * n / max(dof, 1))  # small-sample factor, as s^2's
        floor = np.maximum(np.diag(white) - np.diag(hac), 0.0)
        white = hac + np.diag(floor)  # never below the white-noise variance
    cov[np.ix_(free, free)] = white
    at_zero = tuple(nm for nm, f in zip(names, free, strict=True) if not f)
    return theta, cov, at_zero, float(s[0] / s[-1])
