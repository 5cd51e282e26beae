"""The target controllers' laws: control_toolbox's PID per ROS 2 distribution, MuJoCo's position
actuator, and how PIDConfig refuses options a law's controller does not have."""

from __future__ import annotations

import numpy as np
import pytest

import pidga
from pidga.control.controller import PIDConfig
from pidga.control.laws import ros2_law

DT = 0.001


def step(legacy, conditional=True, *, kp=0.0, ki=1.0, kd=0.0, e=1.0, i_term=0.0, limit=10.0, i_clamp=1e9):
    return ros2_law(kp, ki, kd, e, i_term, 0.0, 0.0, 0.0, True, legacy, conditional, True, limit, i_clamp, DT)


def test_humble_updates_the_integral_before_the_command():
    u, i_term = step(legacy=True)
    assert i_term == pytest.approx(DT) and u == pytest.approx(DT)


def test_jazzy_commands_with_the_previous_integral():
    u, i_term = step(legacy=False)
    assert u == 0.0 and i_term == pytest.approx(DT)


def test_humble_clamps_the_contribution_not_the_state():
    u, i_term = step(legacy=True, i_term=5.0, i_clamp=2.0)
    assert u == pytest.approx(2.0)  # contribution clamped
    assert i_term == pytest.approx(5.0 + DT)  # state keeps growing (no anti-windup in Humble's JTC)


def test_jazzy_clamps_the_integral_state():
    _, i_term = step(legacy=False, i_term=5.0, i_clamp=2.0)
    assert i_term == 2.0


def test_conditional_integration_stops_while_saturated_the_same_way():
    u, i_term = step(legacy=False, kp=100.0, e=1.0, i_term=0.5, limit=10.0)
    assert u == 10.0 and i_term == 0.5  # saturated, error pushing further: frozen
    u, i_term = step(legacy=False, conditional=False, kp=100.0, e=1.0, i_term=0.5, limit=10.0)
    assert u == 10.0 and i_term == pytest.approx(0.5 + DT)  # strategy none: integrates on
    # Saturated by the D term while the error pulls back: the integral keeps integrating.
    u, i_term = ros2_law(0.0, 1.0, 100.0, -1.0, 0.5, 1.0, 0.0, 0.0, True, False, True, True, 10.0, 1e9, DT)
    assert u == 10.0 and i_term == pytest.approx(0.5 - DT)


def test_velocity_feedforward_is_added_and_clipped():
    u, _ = ros2_law(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0, 0.0, True, False, True, True, 2.0, 1.0, DT)
    assert u == 2.0


def test_jazzy_is_the_paper_law_when_no_clamp_acts(arm):
    """On the paper's task nothing saturates: jazzy's PID sampled every step is the paper's
    discrete law, so the two ISEs agree closely; Humble's integral runs one step ahead."""
    task = pidga.paper_task()
    gains = pidga.paper_preset().baseline
    ise = {
        law: float(pidga.simulate(arm, gains, task, PIDConfig(law=law, distro=d)).ise[0])
        for law, d in (("paper", "jazzy"), ("ros2-jtc", "jazzy"), ("ros2-jtc", "humble"))
    }
    assert ise["ros2-jtc"] == pytest.approx(ise["paper"], rel=2e-3)


def test_humble_and_jazzy_differ(arm):
    task = pidga.paper_task()
    gains = pidga.paper_preset().baseline
    a = pidga.simulate(arm, gains, task, PIDConfig(law="ros2-jtc", distro="humble")).ise[0]
    b = pidga.simulate(arm, gains, task, PIDConfig(law="ros2-jtc", distro="jazzy")).ise[0]
    assert a != b and a == pytest.approx(b, rel=0.01)


def test_mjcf_position_drops_the_integral(arm):
    task = pidga.paper_task()
    g = pidga.paper_preset().baseline
    no_i = pidga.Gains(g.kp, np.zeros_like(g.ki), g.kd)
    a = pidga.simulate(arm, g, task, PIDConfig(law="mjcf-position")).ise[0]
    b = pidga.simulate(arm, no_i, task, PIDConfig(law="mjcf-position")).ise[0]
    assert a == b


def test_mjcf_position_tuning_fixes_ki_at_zero(arm):
    preset = pidga.paper_preset()
    cfg = pidga.TuneConfig(lower=preset.lower, upper=preset.upper, controller=PIDConfig(law="mjcf-position"))
    assert np.all(cfg.lower[:, 1] == 0) and np.all(cfg.upper[:, 1] == 0)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"law": "pid"}, "law"),
        ({"law": "ros2-jtc", "distro": "foxy"}, "distro"),
        ({"law": "ros2-jtc", "derivative": "measurement"}, "derivative"),
        ({"law": "ros2-jtc", "gravity_feedforward": True}, "gravity_feedforward"),
        ({"law": "mjcf-position", "control_period": 0.002}, "control_period"),
        ({"law": "ros2-jtc", "i_clamp": -1.0}, "i_clamp"),
    ],
)
def test_options_a_law_does_not_have_are_refused(kwargs, field):
    with pytest.raises(pidga.ConfigError) as info:
        PIDConfig(**kwargs)
    assert info.value.field == field


@pytest.mark.parametrize("distro, ahead", [("humble", False), ("jazzy", True), ("kilted", True)])
def test_velocity_feedforward_reads_the_reference_one_period_ahead_from_jazzy_on(ur5, distro, ahead):
    """Jazzy's and Kilted's JTC add ``ff_velocity_scale * command_next_.velocities``, the
    trajectory sampled at ``t + period`` (joint_trajectory_controller.cpp of 4.42.1 and 5.17.0);
    Humble's adds ``state_desired_.velocities``, at ``t``. With zero gains the torque is the
    feed-forward alone."""
    task = pidga.default_task(ur5, duration=0.4)
    period = 2e-3
    law = PIDConfig(law="ros2-jtc", distro=distro, ff_velocity_scale=1.0, control_period=period)
    zero = pidga.Gains.from_vector(np.zeros(3 * ur5.n), ur5.n)
    result = pidga.simulate(ur5, zero, task, law, pidga.SimConfig(dt=DT, record=True))
    instants = np.arange(0, len(result.t) - 2, 2)  # every control period (2 steps)
    t = result.t[instants]
    _, v_now = task.reference.sample(t)
    _, v_next = task.reference.sample(np.minimum(t + period, result.t[-1]))
    expected = np.clip(v_next if ahead else v_now, -ur5.effort_limit, ur5.effort_limit)
    np.testing.assert_allclose(result.tau[0][instants], expected, rtol=0, atol=1e-12)
    assert not np.allclose(v_now, v_next)  # the move is under way: the two readings differ
