"""The compiled Euler kernel gives the numbers of the numpy loop."""

from __future__ import annotations

import numpy as np
import pytest

import pidga

CASES = {
    "paper": lambda: (pidga.paper_robot(), pidga.paper_task(), pidga.PIDConfig()),
    "filter+period": lambda: (
        pidga.paper_robot(),
        pidga.paper_task(),
        pidga.PIDConfig(derivative_filter=0.02, control_period=0.002),
    ),
    "unsaturated": lambda: (pidga.paper_robot(), pidga.paper_task(), pidga.PIDConfig(saturate=False)),
    "ur5 gravity": lambda: (pidga.load_robot("ur5"), None, pidga.PIDConfig(gravity_feedforward=True)),
    "kinova continuous": lambda: (pidga.load_robot("kinova"), None, pidga.PIDConfig(derivative="measurement")),
}


@pytest.mark.parametrize("case", list(CASES))
def test_numba_kernel_matches_numpy_loop(case, rng):
    robot, task, controller = CASES[case]()
    task = task or pidga.default_task(robot, duration=1.0)
    base = pidga.default_gains(robot).to_vector()[0] if robot.n != 2 else np.array([30, 20, 12, 32, 30, 22.0])
    x = base * rng.uniform(0.2, 3.0, (5, base.size))
    x[0] *= 1e4  # one individual that diverges when unsaturated
    gains = pidga.Gains.from_vector(x, robot.n)
    a = pidga.simulate(robot, gains, task, controller, pidga.SimConfig(kernel="numpy"))
    b = pidga.simulate(robot, gains, task, controller, pidga.SimConfig(kernel="numba"))
    np.testing.assert_array_equal(a.diverged, b.diverged)
    np.testing.assert_allclose(a.diverged_time, b.diverged_time)
    for key in ("q", "v", "tau", "e"):
        np.testing.assert_allclose(getattr(a, key), getattr(b, key), rtol=1e-12, atol=1e-12)
    for key in a.integrals:
        np.testing.assert_allclose(a.integrals[key], b.integrals[key], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(a.peak_tau, b.peak_tau, rtol=1e-12)
    np.testing.assert_allclose(a.peak_excursion, b.peak_excursion, rtol=1e-12, atol=1e-14)


def test_kernel_with_friction_agrees_on_costs():
    # tanh differs in the last bit between numpy and libm; stick-slip amplifies it in the
    # trajectory, but the costs agree closely.
    robot = pidga.load_robot("z1")
    task = pidga.default_task(robot, duration=1.0)
    g = pidga.default_gains(robot)
    a = pidga.simulate(robot, g, task, config=pidga.SimConfig(kernel="numpy", record=False))
    b = pidga.simulate(robot, g, task, config=pidga.SimConfig(kernel="numba", record=False))
    np.testing.assert_allclose(a.ise, b.ise, rtol=1e-4)


def test_unknown_kernel_is_refused():
    with pytest.raises(pidga.ConfigError, match="kernel"):
        pidga.SimConfig(kernel="cuda")
