"""The numpy simulator pidga shipped before the restructure, kept as a test oracle only.

Array operations over the whole batch, one numpy call per operation: slow (every call costs
Python overhead), but written independently of the compiled step in :mod:`pidga.sim.integrators`,
so the two can be held to each other on any input. ``oracle_simulate`` takes the arguments of
:func:`pidga.simulate` and returns the same :class:`pidga.SimResult`.
"""

from __future__ import annotations

import numpy as np

from pidga import Gains, PIDConfig, Robot, SimConfig, SimResult, Task
from pidga.sim.config import INTEGRALS
from pidga.sim.dynamics import BatchDynamics


def oracle_simulate(
    robot: Robot, gains: Gains, task: Task, controller: PIDConfig | None = None, config: SimConfig | None = None
) -> SimResult:
    return _Rollout(robot, gains, task, controller or PIDConfig(), config or SimConfig()).run()


def _wrap(x: np.ndarray) -> np.ndarray:
    """Wrap angles into [-pi, pi) in place."""
    x += np.pi
    np.mod(x, 2.0 * np.pi, out=x)
    x -= np.pi
    return x


class _Rollout:
    """Buffers and per-step work of one batched simulation (allocated once, used in place).

    Time stepping. ``"euler"`` is semi-implicit (symplectic) Euler, kick then drift, on a
    staggered grid: the velocity lives at half steps, so the first kick is a half kick.
    Without it, kick-then-drift samples every position half a step early, which biases the ISE
    by about ``dt/2 * e(0)^2`` (-0.9 % for the paper's GA gains at 1 ms; -0.3 % with it). It
    keeps explicit Euler's stability limit for damping, ``dt * c / m < 2``. ``"rk4"`` integrates the closed loop (the
    PID's integral and filter states included) with the controller evaluated at every stage;
    with a ``control_period`` longer than the step the torque is held (zero-order hold) and
    the controller runs on its own clock.
    """

    def __init__(self, robot: Robot, gains: Gains, task: Task, controller: PIDConfig, config: SimConfig) -> None:
        dt = float(config.dt)
        steps = int(round(task.duration / dt))
        if steps < 1:
            raise ValueError("dt", f"{dt} s is longer than the duration {task.duration} s")
        if abs(steps * dt - task.duration) > 1e-6 * task.duration:
            raise ValueError("dt", f"duration {task.duration} s is not a whole number of steps of {dt} s")
        self.robot, self.task, self.controller, self.config = robot, task, controller, config
        self.dt, self.steps = dt, steps
        self.per_update = controller.steps_per_update(dt)
        self.tc = self.per_update * dt
        self.continuous_law = config.integrator == "rk4" and self.per_update == 1
        B, n = gains.batch, robot.n
        self.B, self.n = B, n

        self.t = np.arange(steps + 1) * dt
        q_ref, v_ref = task.reference.sample(self.t)
        self.q_ref = np.ascontiguousarray(q_ref, dtype=float)
        self.v_ref = np.ascontiguousarray(v_ref, dtype=float)
        self.v_ref_used = np.zeros_like(self.v_ref) if controller.derivative == "measurement" else self.v_ref
        if self.continuous_law:
            q_mid, v_mid = task.reference.sample(self.t[:-1] + 0.5 * dt)
            self.q_mid = np.ascontiguousarray(q_mid, dtype=float)
            self.v_mid = np.zeros_like(q_mid) if controller.derivative == "measurement" else np.ascontiguousarray(v_mid)

        self.dyn = BatchDynamics(robot.model, B, threads=config.threads)
        self.cont = np.flatnonzero(robot.continuous)
        self.has_cont = self.cont.size > 0
        # The error of a continuous joint wraps only where the law's controller wraps it.
        self.wrapped = self.cont if controller.wraps else self.cont[:0]

        self.th = np.tile(task.q0, (B, 1))
        self.v = np.tile(task.v0 if task.v0 is not None else np.zeros(n), (B, 1))
        self.q_pin = robot.to_pin_q(self.th) if self.has_cont else self.th
        self.X = np.zeros((B, 3, n))  # rows: error, integral of the error, derivative term
        self.K = np.stack([gains.kp, gains.ki, gains.kd], axis=1)
        self.KX = np.empty_like(self.X)
        self.u = np.zeros((B, n))
        self.tau = np.zeros((B, n))
        self.a = np.zeros((B, n))
        self.absv = np.empty((B, n))
        self.dz = np.empty((B, n))
        self.grav = np.zeros((B, n)) if controller.gravity_feedforward else None
        self.filt = np.zeros((B, n)) if controller.derivative_filter > 0 else None
        self.alpha = self.tc / (controller.derivative_filter + self.tc) if self.filt is not None else 1.0

        limit = robot.effort_limit
        self.saturate = controller.saturate and bool(np.isfinite(limit).any())
        self.lim = np.where(np.isfinite(limit), limit, np.finfo(float).max)
        self.u_sat = np.empty((B, n)) if self.saturate else self.u
        self.windup = np.empty((B, n), dtype=bool) if self.saturate and controller.anti_windup else None

        self.damping, self.friction = robot.damping, robot.friction
        self.has_damping = bool(np.any(self.damping != 0))
        self.has_friction = bool(np.any(self.friction != 0))
        if self.has_friction:
            # tanh(v / vs) has slope friction / vs at rest: on a light joint that is stiffer than
            # an explicit step can follow. Widen vs there so that dt * (damping + slope) * Minv_jj
            # stays below 1.5 (explicit Euler's limit is 2); the friction
            # level is unchanged, only the stick-slip transition is softened.
            full = robot.inverse_mass_matrix(task.q0)
            minv = np.diag(full)
            budget = np.maximum(1.5 / dt - self.damping * minv, 0.1 / dt)
            self.coulomb_v = np.maximum(config.coulomb_velocity, self.friction * minv / budget)
            # Then widened by 1/0.8 at a time while dt * Minv diag(damping + slope), the coupled
            # damping mode, has a spectral radius above 1.5.
            rubbing = self.friction > 0
            for _ in range(60):
                slopes = self.damping + self.friction / self.coulomb_v
                if dt * max(abs(np.linalg.eigvals(full @ np.diag(slopes)))) <= 1.5:
                    break
                self.coulomb_v[rubbing] /= 0.8

        self.step_vec = self.q_ref[-1] - task.q0
        self.sgn = np.sign(self.step_vec)
        self.sums = {name: np.zeros((B, n)) for name in INTEGRALS if name in config.integrals}
        self.first: dict[str, np.ndarray] = {}
        self.f_tmp = np.empty((B, n))
        self.peak_tau = np.zeros((B, n))
        self.excursion = np.full((B, n), -np.inf)
        self.alive = np.ones(B, dtype=bool)
        self.dead_any = False
        self.diverged_time = np.full(B, self.t[-1])
        self.frozen: dict[str, np.ndarray] = {}

        if config.record:
            shape = (B, steps + 1, n)
            # One block (4, B, T, n), read by name.
            self.rec_all = np.empty((4, *shape))
            self.rec = dict(zip(("q", "v", "tau", "e"), self.rec_all, strict=True))
        if config.integrator == "rk4":
            self.k_th = [np.empty((B, n)) for _ in range(4)]
            self.k_v = [np.empty((B, n)) for _ in range(4)]
            self.k_z = [np.empty((B, n)) for _ in range(4)]
            self.k_f = [np.empty((B, n)) for _ in range(4)] if self.filt is not None else None
            self.th_s, self.v_s = np.empty((B, n)), np.empty((B, n))
            self.X_s = np.zeros((B, 3, n))
            self.f_s = np.zeros((B, n)) if self.filt is not None else None
            self.q_pin_s = np.empty((B, robot.nq)) if self.has_cont else self.th_s
            self.th_prev, self.v_prev = np.empty((B, n)), np.empty((B, n))

    # --- the controller -------------------------------------------------------------------
    def error(self, th: np.ndarray, qr: np.ndarray, out: np.ndarray) -> None:
        """Tracking error ``qr - th`` into ``out``, wrapped on continuous joints where the law wraps."""
        np.subtract(qr, th, out=out)
        if self.wrapped.size:
            out[:, self.wrapped] = _wrap(out[:, self.wrapped])

    def law(self, X: np.ndarray, q_pin: np.ndarray, v: np.ndarray, vr: np.ndarray, filt: np.ndarray | None) -> None:
        """PID torque from ``X = [e, z, .]`` into ``u``/``u_sat``; integrand of z into ``dz``.

        ``X[:, 0]`` must hold the error and ``X[:, 1]`` the integral state; ``X[:, 2]`` is
        overwritten with the derivative term.
        """
        e, de = X[:, 0], X[:, 2]
        np.subtract(vr, v, out=de)
        if filt is not None:
            np.copyto(X[:, 2], filt)
        np.multiply(self.K, X, out=self.KX)
        self.KX.sum(axis=1, out=self.u)
        if self.grav is not None:
            self.dyn.gravity(q_pin, self.grav)
            self.u += self.grav
        if self.dead_any:
            self.u[~self.alive] = 0.0
        np.copyto(self.dz, e)
        if self.saturate:
            np.clip(self.u, -self.lim, self.lim, out=self.u_sat)
            if self.windup is not None:
                # Clamping: no integration while saturated and pushing further the same way.
                np.not_equal(self.u, self.u_sat, out=self.windup)
                self.windup &= (e * self.u) > 0
                self.dz[self.windup] = 0.0

    def physical_torque(self, vel: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Commanded torque minus joint friction (viscous + smoothed Coulomb) at ``vel``."""
        np.copyto(out, self.u_sat)
        if self.has_damping:
            out -= self.damping * vel
        if self.has_friction:
            out -= self.friction * np.tanh(vel / self.coulomb_v)
        return out

    # --- divergence -------------------------------------------------------------------------
    def freeze(self, bad: np.ndarray, k: int) -> None:
        """Stop the individuals in ``bad`` at sample ``k``, keeping their costs up to it."""
        idx = np.flatnonzero(bad & self.alive)
        if idx.size == 0:
            return
        self.alive[idx] = False
        self.dead_any = True
        self.diverged_time[idx] = self.t[k]
        e = self.X[idx, 0]
        for name, acc in self.sums.items():
            # Close the trapezoid at the last good sample.
            store = self.frozen.setdefault(name, np.zeros((self.B, self.n)))
            store[idx] = acc[idx] - 0.5 * _integrand(name, e, self.u_sat[idx], self.t[k])
        self.K[idx] = 0.0

    def check(self, v: np.ndarray, k: int, th: np.ndarray | None = None) -> None:
        """Freeze individuals whose velocity (or position) is non-finite or absurd."""
        vmax = self.config.max_velocity
        np.abs(v, out=self.absv)
        bad_th = None if th is None else ~np.isfinite(th).all(axis=1)
        if not self.absv.max() <= vmax or (bad_th is not None and bad_th.any()):
            bad = ~(self.absv.max(axis=1) <= vmax)
            if bad_th is not None:
                bad |= bad_th
            self.freeze(bad, k)

    # --- the loop -----------------------------------------------------------------------------
    def run(self) -> SimResult:
        X, dt = self.X, self.dt
        e, z = X[:, 0], X[:, 1]
        euler = self.config.integrator == "euler"
        record = self.config.record
        for k in range(self.steps + 1):
            vk = self.v
            self.error(self.th, self.q_ref[k], e)
            if self.continuous_law:
                self.law(X, self.q_pin, vk, self.v_ref_used[k], self.filt)
            elif k % self.per_update == 0:
                if self.filt is not None:
                    np.subtract(self.v_ref_used[k], vk, out=self.f_tmp)
                    self.f_tmp -= self.filt
                    self.f_tmp *= self.alpha
                    self.filt += self.f_tmp
                self.law(X, self.q_pin, vk, self.v_ref_used[k], self.filt)
                self.dz *= self.tc
                z += self.dz
            self.bookkeep(k, vk, record)
            if k == self.steps:
                break
            if euler:
                self.physical_torque(vk, self.tau)
                self.dyn.aba(self.q_pin, vk, self.tau, self.a)
                np.multiply(self.a, 0.5 * dt if k == 0 else dt, out=self.f_tmp)
                self.v += self.f_tmp
                self.check(self.v, k)
                if self.dead_any:
                    self.v[~self.alive] = 0.0
                    self.a[~self.alive] = 0.0
                np.multiply(self.v, dt, out=self.f_tmp)
                self.th += self.f_tmp
            else:
                self.rk4_step(k)
            if self.has_cont:
                self.robot.to_pin_q(self.th, out=self.q_pin)
        return self.result()

    def rk4_step(self, k: int) -> None:
        """One classic Runge-Kutta step of the closed loop from sample ``k``."""
        dt = self.dt
        th, v, z = self.th, self.v, self.X[:, 1]
        np.copyto(self.th_prev, th)
        np.copyto(self.v_prev, v)
        for s in range(4):
            if s == 0:
                np.copyto(self.th_s, th)
                np.copyto(self.v_s, v)
                np.copyto(self.X_s[:, 1], z)
                if self.f_s is not None and self.filt is not None:
                    np.copyto(self.f_s, self.filt)
            else:
                h = dt if s == 3 else 0.5 * dt
                np.multiply(self.k_th[s - 1], h, out=self.th_s)
                self.th_s += th
                np.multiply(self.k_v[s - 1], h, out=self.v_s)
                self.v_s += v
                if self.continuous_law:
                    np.multiply(self.k_z[s - 1], h, out=self.X_s[:, 1])
                    self.X_s[:, 1] += z
                    if self.f_s is not None and self.filt is not None and self.k_f is not None:
                        np.multiply(self.k_f[s - 1], h, out=self.f_s)
                        self.f_s += self.filt
            q_pin_s = self.th_s
            if self.has_cont:
                q_pin_s = self.robot.to_pin_q(self.th_s, out=self.q_pin_s)
            if self.continuous_law:
                if s == 0:
                    qr, vr = self.q_ref[k], self.v_ref_used[k]
                elif s == 3:
                    qr, vr = self.q_ref[k + 1], self.v_ref_used[k + 1]
                else:
                    qr, vr = self.q_mid[k], self.v_mid[k]
                self.error(self.th_s, qr, self.X_s[:, 0])
                if self.f_s is not None and self.k_f is not None:
                    # Filter state ODE: f' = (de - f) / T.
                    np.subtract(vr, self.v_s, out=self.k_f[s])
                    self.k_f[s] -= self.f_s
                    self.k_f[s] /= self.controller.derivative_filter
                self.law(self.X_s, q_pin_s, self.v_s, vr, self.f_s)
                np.copyto(self.k_z[s], self.dz)
            np.copyto(self.k_th[s], self.v_s)
            self.physical_torque(self.v_s, self.tau)
            self.dyn.aba(q_pin_s, self.v_s, self.tau, self.k_v[s])
        w = dt / 6.0
        th += w * (self.k_th[0] + 2.0 * self.k_th[1] + 2.0 * self.k_th[2] + self.k_th[3])
        v += w * (self.k_v[0] + 2.0 * self.k_v[1] + 2.0 * self.k_v[2] + self.k_v[3])
        if self.continuous_law:
            z += w * (self.k_z[0] + 2.0 * self.k_z[1] + 2.0 * self.k_z[2] + self.k_z[3])
            if self.filt is not None and self.k_f is not None:
                self.filt += w * (self.k_f[0] + 2.0 * self.k_f[1] + 2.0 * self.k_f[2] + self.k_f[3])
        self.check(v, k, th)
        if self.dead_any:
            dead = ~self.alive
            th[dead] = self.th_prev[dead]
            v[dead] = 0.0

    def bookkeep(self, k: int, vk: np.ndarray, record: bool) -> None:
        """Record sample ``k`` and add it to the running costs."""
        e = self.X[:, 0]
        if record:
            self.rec["q"][:, k] = self.th
            self.rec["v"][:, k] = vk
            self.rec["tau"][:, k] = self.u_sat
            self.rec["e"][:, k] = e
        for name, acc in self.sums.items():
            f = _integrand(name, e, self.u_sat, self.t[k], self.f_tmp)
            if k == 0:
                self.first[name] = f.copy()
            acc += f
        np.abs(self.u_sat, out=self.f_tmp)
        np.maximum(self.peak_tau, self.f_tmp, out=self.peak_tau)
        np.subtract(self.th, self.q_ref[-1], out=self.f_tmp)
        self.f_tmp *= self.sgn
        np.maximum(self.excursion, self.f_tmp, out=self.excursion)

    def result(self) -> SimResult:
        dt = self.dt
        e = self.X[:, 0]
        dead = ~self.alive
        integrals: dict[str, np.ndarray] = {}
        for name, acc in self.sums.items():
            last = _integrand(name, e, self.u_sat, self.t[-1])
            value = dt * acc - 0.5 * dt * (self.first[name] + last)
            if name in self.frozen:
                value[dead] = dt * self.frozen[name][dead] - 0.5 * dt * self.first[name][dead]
            integrals[name] = np.maximum(value, 0.0)
        rec = self.rec if self.config.record else {}
        return SimResult(
            t=self.t,
            q_ref=self.q_ref,
            v_ref=self.v_ref,
            q=rec.get("q"),
            v=rec.get("v"),
            tau=rec.get("tau"),
            e=rec.get("e"),
            diverged=dead,
            diverged_time=self.diverged_time,
            integrals=integrals,
            peak_tau=self.peak_tau,
            final_error=e.copy(),
            peak_excursion=np.maximum(self.excursion, 0.0),
            step=self.step_vec,
            joint_names=self.robot.joint_names,
            dt=dt,
        )


def _integrand(name: str, e: np.ndarray, tau: np.ndarray, t: float, out: np.ndarray | None = None) -> np.ndarray:
    """The integrand of one accumulated cost at one sample."""
    if name == "ise":
        return np.multiply(e, e, out=out)
    if name == "iae":
        return np.abs(e, out=out)
    if name == "itae":
        f = np.abs(e, out=out)
        f *= t
        return f
    if name == "itse":
        f = np.multiply(e, e, out=out)
        f *= t
        return f
    return np.multiply(tau, tau, out=out)
