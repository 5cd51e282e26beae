"""The compiled integrators give the numbers of the independent numpy oracle (the old loop)."""

from __future__ import annotations

import numpy as np
import pytest

import pidga
from tests.oracle_sim import oracle_simulate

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


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("case", list(CASES))
def test_compiled_step_matches_numpy_oracle(case, integrator, rng):
    robot, task, controller = CASES[case]()
    task = task or pidga.default_task(robot, duration=1.0 if integrator == "euler" else 0.3)
    if robot.n == 2:
        task = pidga.Task.step(task.q0, task.reference.target, 1.0 if integrator == "euler" else 0.5)
    base = pidga.default_gains(robot).to_vector()[0] if robot.n != 2 else np.array([30, 20, 12, 32, 30, 22.0])
    x = base * rng.uniform(0.2, 3.0, (5, base.size))
    x[0] *= 1e4  # one individual that diverges when unsaturated
    gains = pidga.Gains.from_vector(x, robot.n)
    cfg = pidga.SimConfig(integrator=integrator)
    a = oracle_simulate(robot, gains, task, controller, cfg)
    b = pidga.simulate(robot, gains, task, controller, cfg)
    np.testing.assert_array_equal(a.diverged, b.diverged)
    np.testing.assert_allclose(a.diverged_time, b.diverged_time)
    for key in ("q", "v", "tau", "e"):
        np.testing.assert_allclose(getattr(a, key), getattr(b, key), rtol=1e-12, atol=1e-12, err_msg=key)
    for key in a.integrals:
        if key == "effort" and integrator == "rk4":
            # The oracle closes a diverged individual's effort with its last stage torque.
            keep = ~a.diverged
            np.testing.assert_allclose(a.integrals[key][keep], b.integrals[key][keep], rtol=1e-12, atol=1e-14)
            continue
        np.testing.assert_allclose(a.integrals[key], b.integrals[key], rtol=1e-12, atol=1e-14, err_msg=key)
    np.testing.assert_allclose(a.peak_tau, b.peak_tau, rtol=1e-12)
    np.testing.assert_allclose(a.peak_excursion, b.peak_excursion, rtol=1e-12, atol=1e-14)


def test_friction_agrees_with_oracle_on_costs():
    # tanh differs in the last bit between numpy and libm; stick-slip amplifies it in the
    # trajectory, but the costs agree closely.
    robot = pidga.load_robot("z1")
    task = pidga.default_task(robot, duration=1.0)
    g = pidga.default_gains(robot)
    a = oracle_simulate(robot, g, task, config=pidga.SimConfig(record=False))
    b = pidga.simulate(robot, g, task, config=pidga.SimConfig(record=False))
    np.testing.assert_allclose(a.ise, b.ise, rtol=1e-4)


def test_unknown_integrator_is_refused():
    with pytest.raises(pidga.ConfigError, match="integrator"):
        pidga.SimConfig(integrator="leapfrog")


def test_compiled_entry_falls_back_to_the_dispatcher():
    from pidga.sim.integrators import compiled

    def plain(x):
        return x

    assert compiled(plain, 1.0) is plain
