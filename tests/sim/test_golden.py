"""The restructured simulator gives the results of the one it replaced, to 1e-12.

``tests/data/golden_sim.npz`` was written by the simulator as it stood before the restructure
(commit f3e26ed: numba kernel for Euler, numpy loop for RK4) on the paper's arm, a UR5 and a
Kinova arm with continuous joints, with saturation, anti-windup, derivative filter, control
period, gravity feed-forward, derivative on measurement, friction and diverging individuals.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pidga
from pidga.sim.task import step_task

GOLDEN = np.load(Path(__file__).parent / "data" / "golden_sim.npz")
CASES = sorted({key.split("/")[0] for key in GOLDEN.files})


def robot_name(name: str) -> str:
    return name.split("_")[0]


def _setup(name: str):
    robot_name = name.split("_")[0]
    robot = pidga.paper_robot() if robot_name == "paper" else pidga.load_robot(robot_name)
    task = pidga.paper_task() if robot_name == "paper" else step_task(robot, duration=1.0)
    options = {
        "paper_euler_filter_period": dict(derivative_filter=0.02, control_period=0.002),
        "paper_rk4_filter_period": dict(derivative_filter=0.02, control_period=0.002),
        "paper_euler_unsat_filter": dict(saturate=False, derivative_filter=0.01),
        "paper_rk4_filter": dict(derivative_filter=0.01),
        "ur5_euler_gravity": dict(gravity_feedforward=True),
        "ur5_rk4_gravity": dict(gravity_feedforward=True),
        "kinova_euler_measurement": dict(derivative="measurement", saturate=False),
        "kinova_rk4_measurement": dict(derivative="measurement", saturate=False),
    }.get(name, {})
    integrator = "rk4" if "_rk4" in name else "euler"
    return robot, task, pidga.PIDConfig(**options), pidga.SimConfig(integrator=integrator)


@pytest.mark.parametrize("name", CASES)
def test_matches_the_previous_simulator(name, monkeypatch):
    robot, task, controller, config = _setup(name)
    if "friction" in name:
        # Deliberate change: the smoothed Coulomb friction's velocity scale is now also widened
        # until the coupled joints' damping mode is stable at the step (the whole inverse mass
        # matrix, not only its diagonal). Given the diagonal, the rule is the one recorded.
        from pidga.sim import dynamics

        rule = dynamics.coulomb_velocities
        monkeypatch.setattr(dynamics, "coulomb_velocities", lambda f, d, minv, *a: rule(f, d, np.diag(minv), *a))
    if robot_name(name) == "kinova":
        # Deliberate change: the recording wrapped every continuous joint's error, and pidga's
        # paper law (Drake's PidController) now does not; the Kinova's spinning individuals turn
        # the long way. The law as recorded is the one that wraps.
        from pidga.control import controller as control

        monkeypatch.setattr(control, "wraps", lambda law: True)
    x = GOLDEN[f"{name}/x"]
    res = pidga.simulate(robot, pidga.Gains.from_vector(x, robot.n), task, controller, config)
    g = {key.split("/", 1)[1]: GOLDEN[key] for key in GOLDEN.files if key.startswith(name + "/")}
    np.testing.assert_array_equal(res.diverged, g["diverged"])
    np.testing.assert_allclose(res.diverged_time, g["diverged_time"], rtol=0, atol=1e-12)
    for key in ("q", "v", "tau", "e"):
        np.testing.assert_allclose(getattr(res, key)[:, ::20], g[key], rtol=1e-12, atol=1e-12, err_msg=key)
    for key in ("peak_tau", "final_error", "peak_excursion"):
        np.testing.assert_allclose(getattr(res, key), g[key], rtol=1e-12, atol=1e-12, err_msg=key)
    for key, value in res.integrals.items():
        expected = g[f"int_{key}"]
        if key == "effort" and config.integrator == "rk4":
            # Deliberate change: the old RK4 loop closed the effort integral of a diverged
            # individual with its last *stage* torque; it now uses the last sample's torque,
            # like every other integral. Living individuals are unchanged.
            value, expected = value[~res.diverged], expected[~res.diverged]
        np.testing.assert_allclose(value, expected, rtol=1e-12, atol=1e-14, err_msg=key)
