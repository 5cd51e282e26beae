"""A continuous joint turns the way its target turns it: wrapped where the controller wraps
(ros2_control's ``angle_wraparound``), the long way where it does not (a MuJoCo position
actuator given the target angle, Drake's ``PidController``), in pidga and in the engine."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import pidga
from pidga.control.controller import PIDConfig
from pidga.deploy.verify import verify
from pidga.sim.reference import QuinticMove, Setpoint
from pidga.sim.task import Task, wrap_notes
from pidga.tuning.presets import PAPER_URDF

GAINS = pidga.Gains(np.array([[400.0, 400.0]]), np.array([[20.0, 20.0]]), np.array([[60.0, 60.0]]))
#: joint1 made continuous, stepped from 0 to 4 rad: more than pi away.
TARGET = 4.0


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    xml = PAPER_URDF.read_text().replace(
        '<joint name="joint1" type="revolute">', '<joint name="joint1" type="continuous">'
    )
    path = tmp_path_factory.mktemp("wrap") / "continuous_arm.urdf"
    path.write_text(xml)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = pidga.load_robot(str(path))
    assert robot.joint_types[0] == "continuous"
    return robot


def _task() -> Task:
    return Task(q0=np.zeros(2), reference=Setpoint(np.array([TARGET, 0.0])), duration=3.0)


#: Where joint1 ends under each law: the long way (+4) or the short way (4 - 2 pi).
ENDS = {"paper": TARGET, "mjcf-position": TARGET, "ros2-jtc": TARGET - 2 * math.pi}


@pytest.mark.parametrize("law", sorted(ENDS))
def test_a_move_over_pi_is_simulated_and_deployed_the_same(wheel, law):
    controller = PIDConfig(law=law, anti_windup=False)
    v = verify(wheel, GAINS, _task(), controller, pidga.SimConfig(integrator="rk4"), long_horizon=False)
    ours, theirs = v.pidga_result.q[0, -1, 0], v.engine_result.q[0, -1, 0]
    assert abs(ours - ENDS[law]) < 0.3, (law, ours)
    assert abs(theirs - ENDS[law]) < 0.3, (law, theirs)
    assert v.rel_diff < 1e-6, (law, v.rel_diff)


def test_drakes_pid_controller_turns_the_long_way_as_pidga_does(wheel):
    pytest.importorskip("pydrake")
    controller = PIDConfig(anti_windup=False)
    v = verify(wheel, GAINS, _task(), controller, pidga.SimConfig(integrator="rk4"), engine="drake", long_horizon=False)
    assert abs(v.engine_result.q[0, -1, 0] - TARGET) < 0.3
    assert abs(v.pidga_result.q[0, -1, 0] - v.engine_result.q[0, -1, 0]) < 1e-6
    assert v.rel_diff < 1e-4  # Drake's RK5 against pidga's RK4 at the same step


@pytest.mark.parametrize("law", sorted(ENDS))
def test_a_move_over_pi_is_said_with_both_ways(wheel, law):
    (note,) = wrap_notes(wheel, _task(), PIDConfig(law=law))
    assert "joint joint1 is continuous" in note and "+4 rad (the long way)" in note and "-2.28 rad" in note
    assert ("does not wrap" in note) is (law != "ros2-jtc")
    with pytest.warns(pidga.PidgaWarning, match="joint1 is continuous"):
        pidga.simulate(wheel, GAINS, _task(), PIDConfig(law=law))


def test_a_smooth_move_or_a_short_step_says_nothing(wheel):
    smooth = Task(q0=np.zeros(2), reference=QuinticMove(np.zeros(2), np.array([TARGET, 0.0]), 1.0), duration=2.0)
    assert wrap_notes(wheel, smooth, PIDConfig()) == []
    short = Task(q0=np.zeros(2), reference=Setpoint(np.array([3.0, 0.0])), duration=2.0)
    assert wrap_notes(wheel, short, PIDConfig()) == []
