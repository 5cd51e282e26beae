"""Every fixed-base arm example-robot-data ships, with pidga's defaults: a physical task, limits
reported, warnings that matter, and no traceback anywhere."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import pidga
from pidga.cli import main
from pidga.sim.task import LIMIT_MARGIN, acceleration_limits

#: Fixed-base robots of example-robot-data (and the SO-100/101 arms it marks as floating).
ARMS = [
    "alex_nub_hands", "alex_sake_hands", "asr_twodof", "baxter", "bravo7_gripper", "bravo7_no_ee",
    "double_pendulum", "double_pendulum_continuous", "double_pendulum_simple", "finger_edu", "kinova",
    "panda", "panda_collision", "so100", "so101", "talos_arm", "tiago", "tiago_dual", "tiago_no_hand",
    "tiago_pro", "ur10", "ur10_limited", "ur3", "ur3_gripper", "ur3_limited", "ur5", "ur5_gripper",
    "ur5_limited", "xarm7", "z1",
]  # fmt: skip
#: Refused, rightly: a link inertia that violates the triangle inequality by far more than rounding.
REFUSED = ["alex_psyonic_hands", "allegro_left_hand", "allegro_right_hand"]


def load(name: str) -> pidga.Robot:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", pidga.PidgaWarning)
        return pidga.load_robot(name)


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("name", ARMS)
def test_default_task_respects_position_velocity_and_acceleration_limits(name):
    robot = load(name)
    task = pidga.robot_preset(robot).task
    t = np.linspace(0.0, task.duration, 4001)
    q, v = task.reference.sample(t)
    a = np.gradient(v, t, axis=0)
    assert np.all(q >= robot.lower - 1e-12) and np.all(q <= robot.upper + 1e-12)
    assert np.all(np.abs(v) <= LIMIT_MARGIN * robot.velocity_limit * (1 + 1e-3) + 1e-12)
    accel = acceleration_limits(robot, [task.q0, task.reference.target])
    assert np.all(np.abs(a) <= LIMIT_MARGIN * accel * 1.01 + 1e-9)
    assert np.all(np.isfinite(robot.effort_limit))  # a default bound where the URDF gives none


@pytest.mark.parametrize("name", ARMS)
def test_simulate_and_a_short_tune_report_velocities_without_a_traceback(name, capsys):
    code, out, err = run(capsys, "simulate", "--robot", name, "--duration", "0.3", "--json")
    # 4: the default gains are unstable at the default step on some arms (z1, talos_arm, tiago:
    # a wrist mode near the Nyquist frequency), or drift over the long horizon (bravo7's joint2
    # cannot hold gravity): said, with the reason, rather than "ok".
    assert code in (0, 3, 4), err
    data = json.loads(out)
    if code != 3:
        stab = data["stability"]
        assert (code == 4) == (stab["linear"]["verdict"] == "unstable" or stab["growth"]["verdict"] != "ok"), err
    joint = next(iter(data["metrics"].values()))
    assert {"peak_velocity", "velocity_limit", "velocity_ratio", "effort_limit"} <= set(joint)
    assert isinstance(data["warnings"], list) and "Traceback" not in err
    code, out, err = run(
        capsys, "tune", "--robot", name, "--duration", "0.2", "--generations", "1", "--population", "4",
        "--workers", "0", "--json",
    )  # fmt: skip
    # One generation of four random gain sets from the search box: on many arms those gains
    # are unstable at the 1 kHz loop, and the run says so (exit 4) rather than "ok".
    assert code in (0, 3, 4), err
    data = json.loads(out)
    tuned = data["stability"]["tuned"]
    if code != 3:  # 3: the tuned gains diverged in the run itself
        assert (code == 4) == (tuned["linear"]["verdict"] == "unstable" or tuned["growth"]["verdict"] != "ok"), err
    if code == 4:
        assert "tuned gains are UNSTABLE" in err or "tuned gains are MARGINAL" in err
    assert "peak_velocity" in next(iter(data["best"]["metrics"]["joints"].values()))
    assert isinstance(data["warnings"], list)


@pytest.mark.parametrize("name", REFUSED)
def test_real_inertia_violations_are_refused_in_one_line(name, capsys):
    code, _, err = run(capsys, "simulate", "--robot", name)
    assert code == 2 and "physically impossible inertia" in err and len(err.strip().splitlines()) == 1


def test_a_diverging_run_says_so_and_suggests_a_step(capsys):
    """At dt = 50 ms every individual of the box [80, 100] diverges (simulated: the screen
    off): the warning gives the stable step from the stiffest closed-loop mode (which works),
    and the run exits 3."""
    argv = ("tune", "--bounds", "80:100", "--generations", "2", "--json", "--workers", "0", "--stability", "off")
    code, out, err = run(capsys, *argv, "--dt", "0.05")
    data = json.loads(out)
    assert code == 3 and "no gain set stayed stable" in err
    first = [w for w in data["warnings"] if "first generation diverged" in w]
    assert first and "try --dt 0.002" in first[0]
    code, out, _ = run(capsys, *argv, "--dt", "0.002")
    assert code == 0 and json.loads(out)["best"]["metrics"]["diverged"] is False


def test_gains_on_a_bound_and_unsettled_joints_are_warned(capsys):
    code, out, _ = run(
        capsys, "tune", "--bounds", "0:5", "--generations", "3", "--json", "--workers", "0", "--stability", "off"
    )
    data = json.loads(out)
    assert code == 0
    assert any("on their search bounds" in w and "upper 5" in w and "the bound given" in w for w in data["warnings"])
    assert any("not settled" in w for w in data["warnings"])
