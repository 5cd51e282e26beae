"""The linearized loop is the simulator's own step map: one control period predicted from the
state reconstructed out of a recorded run agrees with the run to second order."""

from __future__ import annotations

import numpy as np
import pytest

import pidga
from pidga.analysis.linear import linearize
from pidga.analysis.margins import poles
from pidga.control.actuators import ActuatorConfig
from pidga.control.controller import PIDConfig
from pidga.control.sensors import SensorConfig
from pidga.sim.config import SimConfig
from pidga.sim.reference import Setpoint


def _states(robot, gains, pid, sim, pose, delta, periods=40):
    """The loop's state at each control instant, rebuilt from a recorded run that starts
    ``delta`` off ``pose`` (gravity feed-forward on, so that the pose is an equilibrium)."""
    lin = linearize(robot, gains, pose, pid, sim)
    N = pid.steps_per_update(sim.dt)
    T = N * sim.dt
    q0 = pose + delta * np.linspace(1.0, -1.0, robot.n)
    res = pidga.simulate(robot, gains, pidga.Task(q0, Setpoint(pose), duration=sim.dt * N * periods), pid, sim)
    q, v, tau, u = res.q[0] - pose, res.v[0], res.tau[0], res.command[0]
    hold = robot.gravity(pose)
    n = robot.n
    blocks = [s.split(":")[0] for s in lin.states[::n]]
    instants = np.arange(0, q.shape[0], N)
    z, f = np.zeros(n), np.zeros(n)
    out = []
    for i, k in enumerate(instants):
        parts = {"q": q[k], "v": v[k], "z": z.copy(), "f": f.copy()}
        parts["a"] = tau[k - 1] - hold if k > 0 else np.zeros(n)
        parts["p"] = q[k - N] if k >= N else np.zeros(n)
        for d in range(1, 4):
            parts[f"d{d}"] = u[instants[i - d]] - hold if i >= d else np.zeros(n)
        out.append(np.concatenate([parts[b] for b in blocks]))
        if "p" in blocks:  # the difference velocity (0 at the first instant)
            measured_v = (q[k] - q[k - N]) / T if k >= N else np.zeros(n)
        else:
            measured_v = v[k]
        if "f" in blocks:
            f = f + (-measured_v - f) * (T / (pid.derivative_filter + T))
        z = z - T * q[k]
    return lin, np.array(out)


def _one_period_error(robot, gains, pid, sim, pose, delta):
    lin, x = _states(robot, gains, pid, sim, pose, delta)
    pred = x[2:-1] @ lin.closed.T  # the first instants hold the start-up (no previous sample, empty delay line)
    return float(np.abs(pred - x[3:]).max() / np.abs(x[3:]).max())


CASES = {
    "euler": (PIDConfig(gravity_feedforward=True), SimConfig()),
    "euler, control period 4 ms": (PIDConfig(gravity_feedforward=True, control_period=0.004), SimConfig()),
    "rk4, control period 2 ms": (
        PIDConfig(gravity_feedforward=True, control_period=0.002),
        SimConfig(integrator="rk4"),
    ),
    "derivative filter": (PIDConfig(gravity_feedforward=True, derivative_filter=0.01), SimConfig()),
    "difference velocity and a delay": (
        PIDConfig(gravity_feedforward=True, sensors=SensorConfig(velocity="difference", delay=1)),
        SimConfig(),
    ),
    "actuator lag": (PIDConfig(gravity_feedforward=True, actuator=ActuatorConfig(lag=0.005)), SimConfig()),
}


@pytest.mark.parametrize("case", list(CASES))
def test_the_linear_step_is_the_simulators_step(arm, case):
    pid, sim = CASES[case]
    gains = pidga.Gains.from_vector(np.array([[300, 200, 60, 200, 150, 40.0]]), 2)
    pose = np.array([2.5, 1.0])
    small = _one_period_error(arm, gains, pid, sim, pose, 1e-6)
    # Agreement to about a millionth of the state: what is left is second order or round-off.
    assert small < 2e-6, small


def test_the_linear_step_holds_on_a_six_joint_arm(ur5):
    pose = ur5.home + 0.3
    inertia = np.diag(ur5.mass_matrix(pose))
    gains = pidga.Gains.from_vector(np.column_stack([400 * inertia, 100 * inertia, 20 * inertia]).reshape(1, -1), 6)
    for case in ("euler", "rk4, control period 2 ms", "actuator lag"):
        pid, sim = CASES[case]
        assert _one_period_error(ur5, gains, pid, sim, pose, 1e-6) < 2e-6, case
    # Second order indeed: a hundred times smaller a step, (at least) ten times smaller an error.
    pid, sim = CASES["euler"]
    assert _one_period_error(ur5, gains, pid, sim, pose, 1e-8) < 0.1 * _one_period_error(
        ur5, gains, pid, sim, pose, 1e-6
    )


def test_an_explicit_d_term_too_stiff_for_the_step_is_unstable(ur5):
    # wrist_3 (0.017 kg m^2) under Kd 60 at 1 ms: Kd dt / I = 3.5 > 2, the explicit step's limit.
    gains = pidga.Gains.from_vector(np.array([[800, 300, 60] * 6]), 6)
    p = poles(linearize(ur5, gains, ur5.home + 0.3, PIDConfig(gravity_feedforward=True)))
    assert p.spectral_radius > 1.0 and p.mode_joints[0] == "wrist_3_joint"
    # Simulated, the wrist chatters between its effort limits instead of settling.
    res = pidga.simulate(ur5, gains, pidga.Task.step(ur5.home + 0.3, ur5.home + 0.3 + 1e-6, 0.2))
    wrist = res.tau[0, -50:, 5]
    assert np.ptp(wrist) > 0.5 * ur5.effort_limit[5]
