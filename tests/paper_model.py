"""The paper's two-link arm in closed form, written independently of Pinocchio (FACTS.md)."""

from __future__ import annotations

import numpy as np

M1 = M2 = 5.0
L1 = L2 = 0.34
G0 = 9.81


def mass_matrix(q: np.ndarray) -> np.ndarray:
    c2 = np.cos(q[1])
    m11 = (M1 + M2) * L1**2 + M2 * L2**2 + 2 * M2 * L1 * L2 * c2
    m12 = M2 * L2**2 + M2 * L1 * L2 * c2
    return np.array([[m11, m12], [m12, M2 * L2**2]])


def coriolis(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Textbook velocity terms; the paper's second entry (-m2 l1 l2 s2 q1' q2') is a typo."""
    s2 = np.sin(q[1])
    return np.array([-M2 * L1 * L2 * s2 * (2 * v[0] * v[1] + v[1] ** 2), M2 * L1 * L2 * s2 * v[0] ** 2])


def gravity(q: np.ndarray) -> np.ndarray:
    s1, s12 = np.sin(q[0]), np.sin(q[0] + q[1])
    return np.array([-(M1 + M2) * L1 * G0 * s1 - M2 * L2 * G0 * s12, -M2 * L2 * G0 * s12])


def reference_ise(gains: np.ndarray, q0: np.ndarray, qd: np.ndarray, duration: float) -> float:
    """ISE of the continuous-time PID loop by scipy's DOP853 at tight tolerances."""
    from scipy.integrate import solve_ivp

    k = np.asarray(gains, dtype=float).reshape(2, 3)

    def rhs(_t: float, x: np.ndarray) -> np.ndarray:
        q, v, z = x[0:2], x[2:4], x[4:6]
        e = qd - q
        tau = k[:, 0] * e + k[:, 1] * z - k[:, 2] * v
        a = np.linalg.solve(mass_matrix(q), tau - coriolis(q, v) - gravity(q))
        return np.concatenate([v, a, e, [e @ e]])

    x0 = np.concatenate([q0, np.zeros(4), [0.0]])
    sol = solve_ivp(rhs, (0.0, duration), x0, method="DOP853", rtol=1e-11, atol=1e-12)
    assert sol.success
    return float(sol.y[-1, -1])
