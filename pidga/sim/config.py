"""The numerical settings of a simulation, and the names of the integrators and integral costs.

The names live here, below the modules that implement them (:mod:`pidga.sim.integrators`,
:mod:`pidga.sim.metrics`), so that every module of the simulator can refer to a
:class:`SimConfig` without importing the simulator itself.
"""

from __future__ import annotations

from dataclasses import dataclass

from pidga.exceptions import ConfigError, real, whole

#: The time-stepping schemes (:mod:`pidga.sim.integrators`).
INTEGRATORS = ("euler", "rk4")
#: The integral costs the simulator can accumulate (:func:`pidga.sim.metrics.integrand`).
INTEGRALS = ("ise", "iae", "itae", "itse", "effort")


@dataclass(frozen=True)
class SimConfig:
    """Numerical settings of a simulation.

    Attributes:
        dt: Physics time step [s].
        integrator: ``"euler"`` (semi-implicit: v then q) or ``"rk4"`` (classic Runge-Kutta
            with the torque held over the step).
        max_velocity: A joint faster than this [rad/s or m/s] marks its individual as diverged.
        coulomb_velocity: Velocity scale [rad/s or m/s] of the smoothed Coulomb friction
            ``friction * tanh(v / coulomb_velocity)``; raised on a joint whose inertia is too
            small for the step to follow it (see :func:`pidga.sim.dynamics.coulomb_velocities`).
        threads: Threads for Pinocchio's per-step parallel ABA. Default 1, unless one step's
            work is long enough to be worth a barrier between threads every step (see
            :func:`pidga.sim.dynamics.default_threads`); the cores are better used by spreading
            whole rollouts over processes (``pidga tune --workers``). Results are bit-identical
            for any thread count.
        record: Store the trajectories ``q, v, tau, e``; off, only the integral costs are kept.
        integrals: Which integral costs to accumulate (a subset of ``INTEGRALS``).
    """

    dt: float = 1e-3
    integrator: str = "euler"
    max_velocity: float = 1e3
    coulomb_velocity: float = 1e-2
    threads: int | None = None
    record: bool = True
    integrals: tuple[str, ...] = INTEGRALS

    def __post_init__(self) -> None:
        real(self, "dt", low=0.0, open_low=True, unit="s")
        if self.integrator not in INTEGRATORS:
            raise ConfigError("integrator", f"must be one of {', '.join(INTEGRATORS)}, got '{self.integrator}'")
        real(self, "max_velocity", low=0.0, open_low=True)
        real(self, "coulomb_velocity", low=0.0, open_low=True)
        whole(self, "threads", low=1, allow_none=True)
        unknown = [k for k in self.integrals if k not in INTEGRALS]
        if unknown:
            raise ConfigError("integrals", f"unknown {unknown}; valid: {', '.join(INTEGRALS)}")
