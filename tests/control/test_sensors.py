"""The loop as it runs on hardware: encoder, velocity estimate, noise, delay, actuator."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pidga
from pidga.control import actuators, sensors
from pidga.optim.ga import GAConfig
from pidga.tuning.config import TuneConfig
from pidga.tuning.tune import tune

SLIDER = """<robot name="slider">
  <link name="base"/>
  <link name="cart"><inertial><origin xyz="0 0 0"/><mass value="2.0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="x" type="prismatic"><parent link="base"/><child link="cart"/><axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="10" velocity="100"/></joint>
</robot>"""


def _state() -> np.void:
    return np.zeros(1, dtype=sensors.STATE)[0]


def test_quantized_position_is_within_half_a_count(rng):
    resolution = 2 * math.pi / 4096
    opt = sensors.Options(True, False, 0)
    sn = _state()
    for q in rng.uniform(-4, 4, 500):
        qm, _ = sensors.measure(sn, q, 0.0, 0.0, 0.0, resolution, opt, 1e-3)
        assert abs(qm - q) <= 0.5 * resolution + 1e-15
        assert abs(qm / resolution - round(qm / resolution)) < 1e-9  # a whole number of counts


@pytest.mark.parametrize("counts", [1024, 4096])
def test_steady_state_dithers_within_counts(arm, counts):
    resolution = 2 * math.pi / counts
    loop = pidga.PIDConfig(sensors=pidga.SensorConfig(encoder_counts=counts))
    gains = pidga.Gains.from_vector([97.47, 98.05, 13.46, 98.52, 70.24, 12.15])
    res = pidga.simulate(arm, gains, pidga.paper_task(), loop)
    exact = pidga.simulate(arm, gains, pidga.paper_task())
    assert not np.allclose(res.q, exact.q)  # the encoder changed the loop
    # Settled (the last 2 s), the joints stay within a couple of counts of the target but do
    # not converge onto it: the controller cannot see finer, and its torque keeps switching.
    tail = np.abs(res.e[0, -2000:])
    assert tail.max() <= 2 * resolution
    assert tail[-1].max() > 0.1 * resolution
    assert np.count_nonzero(np.diff(res.tau[0, -2000:, 0])) > 1000


def test_delay_shifts_the_torque_by_whole_periods(arm):
    gains = pidga.Gains.from_vector([30, 20, 12, 32, 30, 22])
    task = pidga.Task.step(pidga.paper_task().q0, pidga.paper_task().reference.target, 0.5)
    for delay, period in ((3, None), (2, 0.004)):
        loop = pidga.PIDConfig(sensors=pidga.SensorConfig(delay=delay), control_period=period)
        res = pidga.simulate(arm, gains, task, loop)
        shift = delay * (1 if period is None else 4)
        np.testing.assert_array_equal(res.tau[0, shift:], res.command[0, :-shift])
        assert np.all(res.tau[0, :shift] == 0.0)


def test_actuator_lag_is_the_exact_first_order_step():
    dt, lag, u = 1e-3, 0.02, 7.5
    opt = actuators.Options(True, 1.0 - math.exp(-dt / lag), math.inf)
    applied = 0.0
    for m in range(1, 200):
        applied = actuators.actuate(applied, u, opt)
        assert applied == pytest.approx(u * (1 - math.exp(-m * dt / lag)), rel=1e-12)


def test_integrator_through_actuator_lag_matches_analytic():
    # A free mass (no gravity along its axis) pushed at its saturated force L through the lag:
    # v(t) = L/m (t - T (1 - exp(-t/T))).
    robot = pidga.load_robot(SLIDER)
    lag, m, limit = 0.05, 2.0, 10.0
    task = pidga.Task.step([0.0], [50.0], 0.5)
    loop = pidga.PIDConfig(actuator=pidga.ActuatorConfig(lag=lag))
    res = pidga.simulate(robot, pidga.Gains.from_vector([1e4, 0, 0]), task, loop)
    t = res.t
    tau = limit * (1 - np.exp(-(np.arange(t.size) + 1) * 1e-3 / lag))
    np.testing.assert_allclose(res.tau[0, :, 0], tau, rtol=1e-12)
    v = limit / m * (t - lag * (1 - np.exp(-t / lag)))
    np.testing.assert_allclose(res.v[0, 1:, 0], v[1:], rtol=0, atol=2e-3 * v.max())


def test_torque_rate_limit():
    robot = pidga.load_robot(SLIDER)
    loop = pidga.PIDConfig(actuator=pidga.ActuatorConfig(torque_rate=100.0))
    res = pidga.simulate(robot, pidga.Gains.from_vector([1e4, 0, 0]), pidga.Task.step([0.0], [50.0], 0.3), loop)
    steps = np.diff(res.tau[0, :, 0])
    assert np.abs(steps).max() <= 100.0 * 1e-3 + 1e-12
    assert res.tau[0, 100, 0] == pytest.approx(10.0)  # reaches the saturated command after 0.1 s


def test_difference_velocity_is_first_order_accurate():
    dt = 1e-3
    opt = sensors.Options(True, True, 0)
    sn = _state()
    t = np.arange(0, 2, dt)
    errors = []
    for k, tk in enumerate(t):
        _, vm = sensors.measure(sn, math.sin(3 * tk), 0.0, 0.0, 0.0, 0.0, opt, dt)
        if k:
            errors.append(abs(vm - 3 * math.cos(3 * tk)))
    assert max(errors) <= 0.5 * 9 * dt * 1.01  # |q''| dt / 2 with |q''| <= 9


def test_zero_noise_is_bit_identical_and_the_seed_decides(arm):
    gains = pidga.Gains.from_vector([[30, 20, 12, 32, 30, 22], [97.47, 98.05, 13.46, 98.52, 70.24, 12.15]])
    task = pidga.Task.step(pidga.paper_task().q0, pidga.paper_task().reference.target, 1.0)
    plain = pidga.simulate(arm, gains, task)
    zero = pidga.simulate(arm, gains, task, pidga.PIDConfig(sensors=pidga.SensorConfig(position_noise=0.0)))
    np.testing.assert_array_equal(plain.q, zero.q)
    counts = pidga.PIDConfig(sensors=pidga.SensorConfig(encoder_counts=4096, noise_seed=1))
    other = pidga.PIDConfig(sensors=pidga.SensorConfig(encoder_counts=4096, noise_seed=2))
    np.testing.assert_array_equal(pidga.simulate(arm, gains, task, counts).q, pidga.simulate(arm, gains, task, other).q)

    def noisy(seed):
        loop = pidga.PIDConfig(sensors=pidga.SensorConfig(position_noise=1e-3, velocity_noise=0.01, noise_seed=seed))
        return pidga.simulate(arm, gains, task, loop).ise

    np.testing.assert_array_equal(noisy(5), noisy(5))
    assert not np.array_equal(noisy(5), noisy(6))


def test_common_random_numbers_across_the_batch(arm):
    loop = pidga.PIDConfig(sensors=pidga.SensorConfig(position_noise=1e-3, noise_seed=3))
    task = pidga.Task.step(pidga.paper_task().q0, pidga.paper_task().reference.target, 0.5)
    g = [30, 20, 12, 32, 30, 22]
    both = pidga.simulate(arm, pidga.Gains.from_vector([g, g]), task, loop)
    np.testing.assert_array_equal(both.q[0], both.q[1])
    alone = pidga.simulate(arm, pidga.Gains.from_vector(g), task, loop)
    np.testing.assert_array_equal(alone.q[0], both.q[1])


@pytest.mark.parametrize(
    "kwargs,field",
    [
        ({"position_noise": -1}, "position_noise"),
        ({"encoder_counts": "many"}, "encoder_counts"),
        ({"velocity": "guess"}, "velocity"),
        ({"delay": 1.5}, "delay"),
        ({"delay": -1}, "delay"),
    ],
)
def test_bad_sensor_options(kwargs, field):
    with pytest.raises(pidga.ConfigError, match=field):
        pidga.SensorConfig(**kwargs)


def test_bad_actuator_options():
    with pytest.raises(pidga.ConfigError, match="lag"):
        pidga.ActuatorConfig(lag=-0.1)
    with pytest.raises(pidga.ConfigError, match="torque_rate"):
        pidga.ActuatorConfig(torque_rate=0)


def test_gains_tuned_on_the_hardware_loop_do_better_on_it():
    # Paper arm, a 4096-count encoder, velocity by differencing and a 5 ms delay: the ISE-tuned
    # gains of the ideal loop lose performance there; the same search on that loop does better
    # (the paper's objective, ISE alone: without the margin screen, whose feasible set the
    # delay shrinks).
    preset = pidga.paper_preset()
    hw = pidga.PIDConfig(sensors=pidga.SensorConfig(encoder_counts=4096, velocity="difference", delay=5))
    budget = GAConfig(max_generations=30)
    ideal = tune(preset, TuneConfig(preset.lower, preset.upper, ga=budget, seed=0, stability="off"))
    on_hw = tune(preset, TuneConfig(preset.lower, preset.upper, ga=budget, controller=hw, seed=0, stability="off"))
    gains = pidga.Gains.stack([ideal.best.gains, on_hw.best.gains])
    cfg = pidga.SimConfig(record=False)
    hw_ise = pidga.simulate(preset.robot, gains, preset.task, hw, cfg).ise
    ideal_ise = pidga.simulate(preset.robot, gains, preset.task, config=cfg).ise
    assert hw_ise[0] > 1.01 * ideal_ise[0]  # the ideal loop's gains lose on hardware
    assert hw_ise[1] < hw_ise[0]  # the hardware loop's gains do better there
