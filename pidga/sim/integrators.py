"""Time stepping of a :class:`~pidga.sim.rollout.Rollout`: semi-implicit Euler and RK4.

Each time step is Pinocchio's batched ABA and one compiled pass over the batch that calls the
laws of the other modules: :func:`pidga.control.controller.control_sample`
and :func:`~pidga.control.controller.pid_law`, :func:`pidga.sim.dynamics.applied_torque`,
:func:`pidga.sim.accumulators.accumulate`. Nothing here restates a law; this module only orders
them in time. The loops below call ``pin.abaInParallel`` from Python between the compiled
passes; :mod:`pidga.sim.native_rollout` runs the same passes in the same order in one compiled call
on the native batch dynamics (:mod:`pidga.sim.native`), with the same numbers bit for bit.

``"euler"`` is semi-implicit (symplectic) Euler, kick then drift, on a staggered grid: the
velocity lives at half steps, so the first kick is a half kick. Without it, kick-then-drift
samples every position half a step early, which biases the ISE by about ``dt/2 * e(0)^2``
(-0.9 % for the paper's GA gains at 1 ms; -0.3 % with it). It keeps explicit Euler's
stability limit for damping, ``dt * c / m < 2``.

``"rk4"`` integrates the closed loop (the PID's integral and filter states included) with the
controller evaluated at every stage; with a ``control_period`` longer than the step the
torque is held (zero-order hold) and the controller runs on its own clock. Under the
``"mjcf-position"`` law the target is held over the step's stages, as MuJoCo holds ``ctrl``.
"""

from __future__ import annotations

import math
from collections import namedtuple
from collections.abc import Callable
from functools import partial
from typing import Any

import numba
import numpy as np
from numba import njit

from pidga.control import actuators, controller, sensors
from pidga.control.actuators import actuate
from pidga.control.controller import control_sample, filter_rate, pid_law, tracking_error
from pidga.control.sensors import delayed, measure
from pidga.sim import dynamics
from pidga.sim.accumulators import accumulate, close_at_divergence, mask
from pidga.sim.dynamics import applied_torque, set_configuration
from pidga.sim.rollout import RK4_STAGE, Rollout

#: The run's settings as locals, read once per compiled call.
Constants = namedtuple("Constants", "dt record max_velocity costs period_steps controller sensor actuator plant")


@njit(cache=True, nogil=True, error_model="numpy")
def constants(settings) -> Constants:  # pragma: no cover - compiled
    """The :data:`pidga.sim.rollout.SETTINGS` record as :data:`Constants`."""
    cfg = settings[0]
    return Constants(
        cfg.dt,
        cfg.record != 0,
        cfg.costs.max_velocity,
        mask(cfg.costs),
        cfg.controller.period_steps,
        controller.options(cfg.controller),
        sensors.options(cfg.sensor),
        actuators.options(cfg.actuator),
        dynamics.options(cfg.plant),
    )


def compiled(fn: Any, *args: Any) -> Callable[..., None]:
    """``fn`` compiled for these arguments' types, as a callable without numba's dispatch.

    The hot loop calls a step once per time step with the same arrays; skipping the per-call
    type check saves about 30 ns per argument. The entry is looked up once per kind of
    arguments (numba's own type inference on record arrays costs about 0.4 ms, 3 % of a
    rollout of the paper's arm). Falls back to ``fn`` itself where the numba version has no
    ``overloads[...].entry_point``.
    """
    key = (fn, tuple(_kind(a) for a in args))
    entry = _ENTRIES.get(key)
    if entry is None:
        signature = tuple(numba.typeof(a) for a in args)
        try:
            fn.compile(signature)
            entry = fn.overloads[signature].entry_point
        except (AttributeError, KeyError, TypeError):
            entry = fn
        _ENTRIES[key] = entry
    return entry  # type: ignore[no-any-return]


def _kind(value: Any) -> Any:
    if isinstance(value, tuple):
        return tuple(_kind(v) for v in value)
    if isinstance(value, np.ndarray):
        return (value.dtype, value.ndim, value.flags.c_contiguous, value.flags.writeable)
    return type(value)


_ENTRIES: dict[Any, Any] = {}


# --- what happens at a sample, whatever the integrator ----------------------------------------


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _sample_row(
    b, k, v, tau, gravity, state, history, alive, joints, cfg, reference, samples, evaluate, update
):  # pragma: no cover - compiled
    """Sample ``k`` of individual ``b``: the true error; at a control instant (``evaluate``) the
    measurement, the controller and the delay; the actuator; record and costs; and the torque
    that reaches the joints until the next sample.

    This is where the loop a controller runs in is assembled: what it measures
    (:func:`pidga.control.sensors.measure`), what it computes (:func:`pidga.control.controller.control_sample`),
    when that arrives (:func:`pidga.control.sensors.delayed`) and how the drive applies it
    (:func:`pidga.control.actuators.actuate`). The costs always see the true error and the applied torque.
    """
    t = k * cfg.dt
    feedforward = cfg.controller.feedforward
    last = reference.shape[0] - 1
    reads_ahead = cfg.controller.ros2 and not cfg.controller.feedforward_now and cfg.controller.ff_velocity != 0.0
    for j in range(state.shape[1]):
        s = state[b, j]
        c = s.controller
        jp = joints[j]
        ref = reference[k, j]
        vj = v[b, j]
        continuous = cfg.controller.wrap and cfg.plant.continuous and jp.plant.continuous != 0
        e = tracking_error(ref.q, s.q, continuous)
        if evaluate:
            ff = gravity[b, j] if feedforward else 0.0
            if cfg.sensor.on:
                qm, vm = measure(
                    s.sensor, s.q, vj, ref.position_noise, ref.velocity_noise, jp.sensor.resolution, cfg.sensor,
                    cfg.controller.period,
                )  # fmt: skip
                em = tracking_error(ref.q, qm, continuous)
            else:
                vm, em = vj, e
            # The JTC from 4.17.0 on reads its feed-forward one period on (command_next_); no other law does.
            ahead = reference[min(k + cfg.period_steps, last), j].v if reads_ahead else ref.v
            control_sample(c, cfg.controller, em, ref.v, vm, ff, alive, jp.plant.effort_limit, update, ahead)
            if cfg.sensor.delay > 0:
                s.command = delayed(history, b, j, k // cfg.period_steps, c.torque)
            else:
                s.command = c.torque
        c.error = e
        if cfg.actuator.on:
            s.applied = actuate(s.applied, s.command, cfg.actuator)
        else:
            s.applied = s.command
        if cfg.record:
            r = samples[b, k, j]
            r.q = s.q
            r.v = vj
            r.tau = s.applied
            r.e = e
            r.u = c.torque
        accumulate(s.costs, cfg.costs, e, s.applied, s.q, vj, jp.goal, t, k == 0)
        tau[b, j] = applied_torque(s.applied, vj, jp.plant, cfg.plant)


@njit(cache=True, nogil=True, error_model="numpy")
def _diverge(b, individuals, state, cfg, t):  # pragma: no cover - compiled
    """Stop individual ``b`` at time ``t``, its last good sample."""
    ind = individuals[b]
    ind.alive = 0
    ind.diverged_time = t
    for j in range(state.shape[1]):
        s = state[b, j]
        close_at_divergence(s.costs, cfg.costs, s.controller.error, s.applied, t)


@njit(cache=True, nogil=True, error_model="numpy")
def sample(
    k, v, tau, gravity, state, history, individuals, joints, settings, reference, samples, evaluate, update
):  # pragma: no cover - compiled
    """Sample ``k`` of every individual (see :func:`_sample_row`)."""
    cfg = constants(settings)
    for b in range(state.shape[0]):
        alive = individuals[b].alive != 0
        _sample_row(b, k, v, tau, gravity, state, history, alive, joints, cfg, reference, samples, evaluate, update)


# --- semi-implicit Euler -----------------------------------------------------------------------


@njit(cache=True, nogil=True, error_model="numpy")
def euler_step(
    advance, control, clock, q_pin, v, a, tau, gravity, state, history, individuals, joints, settings, reference,
    samples,
):  # fmt: skip  # pragma: no cover - compiled
    """One pass over the batch. ``clock[0]`` is the last sample controlled, ``k0``: with
    ``advance``, kick the velocities by the ABA accelerations ``a``, check divergence and drift
    the positions from sample ``k0``; with ``control``, run sample ``k0 + 1`` and move the
    clock to it. Both in one call (one dispatch, each new position controlled while still in
    registers) unless gravity feed-forward needs Pinocchio's RNEA in between. The clock lives
    in an array so that the hot loop calls the step with the same arguments every time."""
    cfg = constants(settings)
    dt = cfg.dt
    k0 = clock[0]
    h = 0.5 * dt if k0 == 0 else dt
    k = k0 + 1
    if control:
        clock[0] = k
    vmax = cfg.max_velocity
    update = k % cfg.period_steps == 0
    for b in range(state.shape[0]):
        if advance:
            bad = False
            for j in range(state.shape[1]):
                vn = v[b, j] + a[b, j] * h
                v[b, j] = vn
                qn = state[b, j].q + vn * dt
                jp = joints[j].plant
                if not (abs(vn) <= vmax and jp.stop_low <= qn <= jp.stop_high):
                    bad = True
            if bad and individuals[b].alive != 0:
                _diverge(b, individuals, state, cfg, k0 * dt)
            if individuals[b].alive == 0:
                for j in range(state.shape[1]):
                    v[b, j] = 0.0
                    a[b, j] = 0.0
            for j in range(state.shape[1]):
                s = state[b, j]
                s.q = s.q + v[b, j] * dt
                set_configuration(q_pin, b, joints[j].plant, s.q)
        if control:
            alive = individuals[b].alive != 0
            _sample_row(b, k, v, tau, gravity, state, history, alive, joints, cfg, reference, samples, update, update)


def run_euler(r: Rollout) -> None:
    """Advance ``r`` over its horizon with semi-implicit Euler."""
    clock = np.full(1, -1, dtype=np.int64)
    arrays: tuple[Any, ...] = (clock, r.q_pin, r.v, r.a, r.tau, r.gravity, r.state, r.history, r.individuals)
    arrays += (r.joints,)
    arrays += (r.settings, r.reference, r.samples)
    entry = compiled(euler_step, True, True, *arrays)
    # Bound once: the loop below makes two C-level calls per step and builds no arguments.
    step = partial(entry, True, True, *arrays)
    kick = partial(entry, True, False, *arrays)
    control = partial(entry, False, True, *arrays)
    aba = r.dynamics.aba_views(r.q_pin, r.v, r.tau, r.a)
    if r.pid.gravity_feedforward:
        gravity = partial(r.dynamics.gravity, r.q_pin, r.gravity)
        gravity()
        control()
        for _ in range(r.steps):
            aba()
            kick()
            gravity()
            control()
    else:
        control()
        for _ in range(r.steps):
            aba()
            step()


# --- classic Runge-Kutta -----------------------------------------------------------------------


@njit(cache=True, nogil=True, error_model="numpy")
def rk4_stage_state(s_idx, q_pin_s, v_s, v, slopes, stages, state, joints, settings):  # pragma: no cover
    """Stage ``s_idx``'s positions, velocities and controller states from the previous slopes."""
    dt = settings[0].dt
    h = dt if s_idx == 3 else 0.5 * dt
    for b in range(state.shape[0]):
        for j in range(state.shape[1]):
            g = stages[b, j]
            s = state[b, j]
            c = s.controller
            if s_idx == 0:
                g.q_prev = s.q
                g.q = s.q
                v_s[b, j] = v[b, j]
                g.integral = c.integral
                g.filtered = c.filtered
            else:
                g.q = g.dq[s_idx - 1] * h + s.q
                v_s[b, j] = slopes[s_idx - 1, b, j] * h + v[b, j]
                g.integral = g.dz[s_idx - 1] * h + c.integral
                g.filtered = g.df[s_idx - 1] * h + c.filtered
            set_configuration(q_pin_s, b, joints[j].plant, g.q)


@njit(cache=True, nogil=True, error_model="numpy")
def rk4_stage_law(
    s_idx, k, v_s, tau, gravity, stages, state, individuals, joints, settings, reference, midpoint, on_stages
):  # pragma: no cover - compiled
    """Stage ``s_idx``'s torque (the law evaluated on the stage when ``on_stages``, else the
    held sample torque) and the slopes of q, the integral and the filter."""
    cfg = constants(settings)
    ccfg = cfg.controller
    feedforward = ccfg.feedforward
    # MuJoCo's position actuator: the target is the ctrl set at the step's start, held over its
    # stages (MuJoCo's RK4 evaluates kp (ctrl - q) - kv v at every stage with that ctrl).
    held = ccfg.held
    for b in range(state.shape[0]):
        alive = individuals[b].alive != 0
        for j in range(state.shape[1]):
            g = stages[b, j]
            c = state[b, j].controller
            jp = joints[j]
            vj = v_s[b, j]
            torque = state[b, j].applied
            if on_stages:
                if s_idx == 0 or held:
                    ref = reference[k, j]
                elif s_idx == 3:
                    ref = reference[k + 1, j]
                else:
                    ref = midpoint[k, j]
                e = tracking_error(ref.q, g.q, ccfg.wrap and cfg.plant.continuous and jp.plant.continuous != 0)
                de = ref.v - vj
                if ccfg.filter:
                    g.df[s_idx] = filter_rate(g.filtered, de, ccfg.filter_time_constant)
                    de = g.filtered
                ff = gravity[b, j] if feedforward else 0.0
                torque, dz = pid_law(
                    c.kp,
                    c.ki,
                    c.kd,
                    e,
                    g.integral,
                    de,
                    ff,
                    alive,
                    ccfg.saturate,
                    jp.plant.effort_limit,
                    ccfg.anti_windup,
                )
                g.dz[s_idx] = dz
            g.dq[s_idx] = vj
            tau[b, j] = applied_torque(torque, vj, jp.plant, cfg.plant)


@njit(cache=True, nogil=True, error_model="numpy")
def rk4_combine(k, q_pin, v, slopes, stages, state, individuals, joints, settings, on_stages):  # pragma: no cover
    """Combine the four stages into the state at sample ``k + 1``; stop diverging individuals."""
    cfg = constants(settings)
    w = cfg.dt / 6.0
    vmax = cfg.max_velocity
    for b in range(state.shape[0]):
        bad = False
        for j in range(state.shape[1]):
            g = stages[b, j]
            s = state[b, j]
            s.q += w * (g.dq[0] + 2.0 * g.dq[1] + 2.0 * g.dq[2] + g.dq[3])
            vn = v[b, j] + w * (slopes[0, b, j] + 2.0 * slopes[1, b, j] + 2.0 * slopes[2, b, j] + slopes[3, b, j])
            v[b, j] = vn
            if on_stages:
                c = s.controller
                c.integral += w * (g.dz[0] + 2.0 * g.dz[1] + 2.0 * g.dz[2] + g.dz[3])
                if cfg.controller.filter:
                    c.filtered += w * (g.df[0] + 2.0 * g.df[1] + 2.0 * g.df[2] + g.df[3])
            jp = joints[j].plant
            if not (abs(vn) <= vmax and math.isfinite(s.q) and jp.stop_low <= s.q <= jp.stop_high):
                bad = True
        if bad and individuals[b].alive != 0:
            _diverge(b, individuals, state, cfg, k * cfg.dt)
        for j in range(state.shape[1]):
            s = state[b, j]
            if individuals[b].alive == 0:
                s.q = stages[b, j].q_prev
                v[b, j] = 0.0
            set_configuration(q_pin, b, joints[j].plant, s.q)


def run_rk4(r: Rollout) -> None:
    """Advance ``r`` over its horizon with classic RK4."""
    B, n = r.B, r.n
    stages = np.zeros((B, n), dtype=RK4_STAGE)
    slopes = np.zeros((4, B, n))  # dv/dt at each stage: ABA's output, contiguous per stage
    q_pin_s = np.empty_like(r.q_pin)
    v_s = np.empty_like(r.v)
    on_stages = r.continuous_law
    per = int(r.settings["controller"]["period_steps"][0])
    feedforward = r.pid.gravity_feedforward
    dyn = r.dynamics
    common = (r.state, r.individuals, r.joints, r.settings)
    for k in range(r.steps + 1):
        evaluate = on_stages or k % per == 0
        if feedforward and evaluate:
            dyn.gravity(r.q_pin, r.gravity)
        at_sample = (r.state, r.history, r.individuals, r.joints, r.settings, r.reference, r.samples)
        sample(k, r.v, r.tau, r.gravity, *at_sample, evaluate, not on_stages)
        if k == r.steps:
            break
        for s in range(4):
            rk4_stage_state(s, q_pin_s, v_s, r.v, slopes, stages, r.state, r.joints, r.settings)
            if feedforward and on_stages:
                dyn.gravity(q_pin_s, r.gravity)
            rk4_stage_law(s, k, v_s, r.tau, r.gravity, stages, *common, r.reference, r.midpoint, on_stages)
            dyn.aba(q_pin_s, v_s, r.tau, slopes[s])
        rk4_combine(k, r.q_pin, r.v, slopes, stages, *common, on_stages)


RUNNERS: dict[str, Callable[[Rollout], None]] = {"euler": run_euler, "rk4": run_rk4}
