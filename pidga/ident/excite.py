"""An excitation trajectory: what to run on the real arm so its log identifies the parameters.

Each joint follows a finite Fourier series (Swevers, Ganseman, Tukel, De Schutter and Van
Brussel, "Optimal robot excitation and identification", IEEE T-RA 13(5), 1997):

    q_j(t) = q_home_j + c_j + sum_{l=1..L} [ a_jl / (l w) sin(l w t) - b_jl / (l w) cos(l w t) ]

with ``w = 2 pi f`` the fundamental (``f = 1 / period``) and ``L`` harmonics, so the trajectory
is band-limited to ``L f`` Hz and periodic. It starts and ends at rest at the home pose: ``c_j
= sum_l b_jl / (l w)`` puts ``q(0)`` at home, ``sum_l a_jl = 0`` makes ``v(0) = 0`` and
``sum_l l b_jl = 0`` makes ``a(0) = 0``; the run lasts whole periods. The coefficients are
chosen by CMA-ES (:mod:`pidga.optim.cmaes`, seeded) to minimise the condition number of the
column-scaled regressor of the parameters :mod:`pidga.ident.fit` identifies, evaluated along
the trajectory, with a penalty for leaving the joint limits: positions inside ``margin`` of
each range, speeds and accelerations below ``1 - margin`` of the velocity limit and of
:func:`pidga.sim.task.acceleration_limits` (a joint without a velocity limit keeps below
:data:`DEFAULT_SPEED`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pidga.exceptions import ConfigError
from pidga.ident.fit import JOINT_KINDS, IdentConfig, dynamics_row, payload_body, regressor_columns
from pidga.model.robot import Robot
from pidga.sim.task import acceleration_limits

#: Speed bound [rad/s or m/s] of a joint without a URDF velocity limit.
DEFAULT_SPEED = 1.0
#: Samples per period at which limits and the regressor are evaluated.
GRID = 120


@dataclass(frozen=True)
class ExciteConfig:
    """Settings of the excitation.

    Attributes:
        period: Period of the fundamental [s]; harmonics: ``L``; periods: how many are run.
        margin: Fraction of each joint's position range, speed and acceleration limit kept free.
        rate: Sample rate of the written trajectory [Hz].
        evaluations: Budget of the coefficient search; seed: its seed.
        amplitude: Largest excursion from home [rad or m] of a joint whose range is unbounded.
    """

    period: float = 10.0
    harmonics: int = 5
    periods: int = 2
    margin: float = 0.1
    rate: float = 100.0
    evaluations: int = 3000
    seed: int = 0
    amplitude: float = 1.0

    def __post_init__(self) -> None:
        if not (self.period > 0 and self.harmonics >= 2 and self.periods >= 1 and 0 <= self.margin < 0.5):
            raise ConfigError("excite", "needs period > 0, harmonics >= 2, periods >= 1 and 0 <= margin < 0.5")
        if not self.rate > 2 * self.harmonics / self.period:
            raise ConfigError("--rate", f"{self.rate:g} Hz is too low for {self.harmonics} harmonics")


@dataclass(frozen=True)
class Excitation:
    """The trajectory: times ``(N,)`` and positions, velocities, accelerations ``(N, n)``."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    joint_names: tuple[str, ...]
    condition: float
    within_limits: bool
    config: ExciteConfig


def series(coeffs: np.ndarray, home: np.ndarray, t: np.ndarray, period: float) -> tuple[np.ndarray, ...]:
    """``(q, v, a)`` ``(N, n)`` of the Fourier coefficients ``(n, 2, L)`` (``a_jl``, ``b_jl``),
    made to start at rest at ``home`` (see the module docstring)."""
    w = 2 * math.pi / period
    a_c, b_c = _constrained(coeffs)
    ls = np.arange(1, a_c.shape[1] + 1)
    phase = np.outer(t, ls) * w  # (N, L)
    s, c = np.sin(phase), np.cos(phase)
    q = home[None] + (s @ (a_c / (ls * w)).T) - (c @ (b_c / (ls * w)).T) + (b_c / (ls * w)).sum(axis=1)[None]
    v = c @ a_c.T + s @ b_c.T
    acc = -(s @ (a_c * ls * w).T) + c @ (b_c * ls * w).T
    return q, v, acc


def _constrained(coeffs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a_c = coeffs[:, 0] - coeffs[:, 0].mean(axis=1, keepdims=True)
    ls = np.arange(1, coeffs.shape[2] + 1, dtype=float)
    b = coeffs[:, 1]
    b_c = b - (b @ ls)[:, None] * ls[None] / (ls @ ls)
    return a_c, b_c


def excite(robot: Robot, config: ExciteConfig | None = None, ident: IdentConfig | None = None) -> Excitation:
    """The optimised excitation of ``robot`` (see the module docstring)."""
    from pidga.optim.cmaes import CMAESConfig

    config = config or ExciteConfig()
    ident = ident or IdentConfig()
    n, L = robot.n, config.harmonics
    home = robot.clip_to_limits(robot.home.astype(float))
    lo = np.where(np.isfinite(robot.lower), robot.lower, home - config.amplitude)
    hi = np.where(np.isfinite(robot.upper), robot.upper, home + config.amplitude)
    span = hi - lo
    lo_m, hi_m = lo + config.margin * span, hi - config.margin * span
    if np.any(home < lo_m) or np.any(home > hi_m):
        bad = robot.joint_names[int(np.argmax((home < lo_m) | (home > hi_m)))]
        raise ConfigError("home", f"joint {bad}'s home is within the margin of its limits: no room to excite it")
    vmax = (1 - config.margin) * np.where(np.isfinite(robot.velocity_limit), robot.velocity_limit, DEFAULT_SPEED)
    amax = (1 - config.margin) * acceleration_limits(robot, [home, lo_m, hi_m])
    amax = np.where(np.isfinite(amax), amax, 10 * vmax)
    t_grid = np.linspace(0, config.period, GRID, endpoint=False)
    # Coefficient bounds that keep the search near the limits: with |a_jl|, |b_jl| below
    # vmax / (L sqrt 2) the speed cannot exceed vmax, nor the acceleration amax below amax / ...
    w = 2 * math.pi / config.period
    scale = np.minimum(vmax / L, amax / (w * L * (L + 1) / 2)) / math.sqrt(2)
    bound = np.repeat(scale[:, None], 2 * L, axis=1).reshape(-1)
    model = robot.model.copy()
    model.armature[:] = 0.0
    data = model.createData()
    payload = payload_body(robot, model, ident) if "payload" in ident.params else None
    kinds = [k for k in JOINT_KINDS if k in ident.params]

    def cost(x: np.ndarray) -> tuple[float, float]:
        coeffs = x.reshape(n, 2, L)
        q, v, a = series(coeffs, home, t_grid, config.period)
        excess = (
            np.maximum(q - hi_m, 0) / span + np.maximum(lo_m - q, 0) / span
            + np.maximum(np.abs(v) - vmax, 0) / vmax + np.maximum(np.abs(a) - amax, 0) / amax
        )  # fmt: skip
        violation = float(np.sum(excess**2))
        rows = [dynamics_row(model, data, robot, q[k], v[k], a[k], payload) for k in range(0, GRID, 3)]
        y_pay = np.array([r[1] for r in rows]) if payload else None
        cols, _ = regressor_columns(robot, v[::3], a[::3], y_pay, kinds, ident.coulomb_velocity)
        W = cols.reshape(-1, cols.shape[2])
        norms = np.linalg.norm(W, axis=0)
        if np.any(norms < 1e-12):
            return 1e6 + violation * 1e6, violation
        s = np.linalg.svd(W / norms, compute_uv=False)
        cond = float(s[0] / max(s[-1], 1e-300))
        return math.log10(cond) + 1e4 * violation, violation

    rng = np.random.default_rng(config.seed)
    searcher = CMAESConfig(max_evaluations=config.evaluations, sigma0=0.3).make(-bound, bound, rng)
    best, best_cost = np.zeros(bound.size), math.inf
    while not searcher.stop():
        x = searcher.ask()
        costs = np.array([cost(row)[0] for row in x])
        searcher.tell(x, costs)
        i = int(np.argmin(costs))
        if costs[i] < best_cost:
            best, best_cost = x[i].copy(), float(costs[i])
    coeffs = best.reshape(n, 2, L)
    _, violation = cost(best)
    count = int(round(config.periods * config.period * config.rate))
    t = np.arange(count + 1) / config.rate
    q, v, a = series(coeffs, home, t, config.period)
    return Excitation(t, q, v, a, robot.joint_names, 10 ** min(best_cost, 300.0), violation == 0.0, config)
