"""Exports read back by their consumers' parsers, imports mapped by joint name, round trips."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

import pidga
from pidga.control.controller import PIDConfig
from pidga.deploy.export import NO_LIMIT, export_gains, gain_set
from pidga.deploy.importer import read_gains

GAINS = pidga.Gains(np.array([[97.5, 98.5]]), np.array([[98.0, 70.2]]), np.array([[13.5, 12.2]]))


def ros2(arm, fmt="ros2-jtc", distro="jazzy", **controller):
    source = gain_set(arm, GAINS, PIDConfig(law="ros2-jtc", distro=distro, **controller))
    text, notes = export_gains(fmt, source, dt=0.001)
    return yaml.safe_load(text), text, notes


@pytest.mark.parametrize("distro", ["jazzy", "kilted"])
def test_jtc_yaml_has_the_keys_newer_distros_read(arm, distro):
    data, _, notes = ros2(arm, distro=distro, ff_velocity_scale=0.5, i_clamp=0.2)
    assert notes == []
    params = data["joint_trajectory_controller"]["ros__parameters"]
    assert params["type"] == "joint_trajectory_controller/JointTrajectoryController"
    assert params["joints"] == list(arm.joint_names)
    assert params["command_interfaces"] == ["effort"]
    assert params["state_interfaces"] == ["position", "velocity"]
    assert data["controller_manager"]["ros__parameters"]["update_rate"] == 1000
    for j, joint in enumerate(arm.joint_names):
        g = params["gains"][joint]
        assert (g["p"], g["i"], g["d"]) == (GAINS.kp[0, j], GAINS.ki[0, j], GAINS.kd[0, j])
        limit = arm.effort_limit[j]
        assert g["u_clamp_max"] == limit and g["u_clamp_min"] == -limit
        assert g["i_clamp_max"] == pytest.approx(0.2 * limit) and g["i_clamp_min"] == pytest.approx(-0.2 * limit)
        assert g["antiwindup_strategy"] == "conditional_integration"
        assert g["ff_velocity_scale"] == 0.5
        assert "i_clamp" not in g


def test_jtc_yaml_for_humble_uses_its_symmetric_clamp(arm):
    data, _, _ = ros2(arm, distro="humble")
    g = data["joint_trajectory_controller"]["ros__parameters"]["gains"][arm.joint_names[0]]
    assert g["i_clamp"] == arm.effort_limit[0]
    assert not {"i_clamp_max", "u_clamp_max", "antiwindup_strategy"} & set(g)


def test_no_anti_windup_and_no_limit_are_written_as_such(arm):
    data, text, _ = ros2(arm, anti_windup=False)
    g = data["joint_trajectory_controller"]["ros__parameters"]["gains"][arm.joint_names[0]]
    assert g["antiwindup_strategy"] == "none"
    data, text, _ = ros2(arm, saturate=False)
    g = data["joint_trajectory_controller"]["ros__parameters"]["gains"][arm.joint_names[0]]
    assert g["u_clamp_max"] == NO_LIMIT and g["antiwindup_strategy"] == "none"
    assert "stands for none" in text


def test_pid_controller_yaml(arm):
    data, _, _ = ros2(arm, fmt="ros2-pid")
    params = data["pid_controller"]["ros__parameters"]
    assert params["dof_names"] == list(arm.joint_names)
    assert params["command_interface"] == "effort"
    assert params["reference_and_state_interfaces"] == ["position", "velocity"]
    assert params["gains"][arm.joint_names[1]]["p"] == GAINS.kp[0, 1]
    humble, _, _ = ros2(arm, fmt="ros2-pid", distro="humble")
    assert humble["pid_controller"]["ros__parameters"]["gains"][arm.joint_names[0]]["antiwindup"] is False


def test_a_format_running_another_law_is_refused_unless_forced(arm):
    source = gain_set(arm, GAINS, PIDConfig())  # the paper's law
    with pytest.raises(pidga.ConfigError, match="tuned for law 'paper'.*humble.*--force"):
        export_gains("ros2-jtc", source, distro="humble")
    with pytest.raises(pidga.ConfigError, match="tuned for law 'paper'"):
        export_gains("ros2-jtc", gain_set(arm, GAINS, PIDConfig(), integrator="rk4"))  # continuous, not sampled
    with pytest.raises(pidga.ConfigError, match="tuned for law 'paper'"):
        export_gains("ros2-pid", gain_set(arm, GAINS, PIDConfig(derivative="measurement")))
    jazzy = gain_set(arm, GAINS, PIDConfig(law="ros2-jtc"))
    with pytest.raises(pidga.ConfigError, match="humble"):
        export_gains("ros2-jtc", jazzy, distro="humble")
    _, notes = export_gains("mjcf", source, force=True)
    assert any("will not behave as simulated" in n for n in notes)
    assert any("no integral term" in n and "Ki=98" in n for n in notes)


@pytest.mark.parametrize("fmt, law", [("ros2-jtc", "ros2-jtc"), ("ros2-pid", "ros2-jtc"), ("mjcf", "mjcf-position")])
def test_exports_read_back_as_the_same_gains(arm, tmp_path, fmt, law):
    text, _ = export_gains(fmt, gain_set(arm, GAINS, PIDConfig(law=law)))
    path = tmp_path / ("gains.xml" if fmt == "mjcf" else "gains.yaml")
    path.write_text(text)
    back = read_gains(path, arm.joint_names)
    np.testing.assert_array_equal(back.kp, GAINS.kp)
    np.testing.assert_array_equal(back.kd, GAINS.kd)
    np.testing.assert_array_equal(back.ki, np.zeros_like(GAINS.ki) if fmt == "mjcf" else GAINS.ki)


def test_mjcf_export_drives_mujoco_as_pidga_simulates_it(arm):
    """The exported file, included into a MuJoCo model of the same URDF, tracks the step as
    pidga's "mjcf-position" law does (MuJoCo's RK4 and pidga's agree to the round-off of the
    MJCF text round trip)."""
    mujoco = pytest.importorskip("mujoco")
    from pidga.deploy.mjcf import dynamics_urdf

    task = pidga.paper_task()
    text, _ = export_gains("mjcf", gain_set(arm, GAINS, PIDConfig(law="mjcf-position")))
    mjcf = mujoco.MjSpec.from_string(dynamics_urdf(arm)).to_xml()
    mjcf = mjcf.replace("</mujoco>", '<include file="pidga_actuators.xml"/></mujoco>')
    model = mujoco.MjModel.from_xml_string(mjcf, {"pidga_actuators.xml": text.encode()})
    assert model.nu == arm.n
    model.opt.timestep = 0.001
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_LIMIT) | int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    data = mujoco.MjData(model)
    adr = [model.joint(j).qposadr[0] for j in arm.joint_names]
    data.qpos[adr] = task.q0
    target = np.asarray(task.reference.target)
    data.ctrl[:] = target
    steps = int(round(task.duration / 0.001))
    errors = np.zeros((steps + 1, arm.n))
    for k in range(steps + 1):
        errors[k] = target - data.qpos[adr]
        mujoco.mj_step(model, data)
    theirs = float(np.trapezoid(errors**2, dx=0.001, axis=0).sum())
    ours = pidga.simulate(arm, GAINS, task, PIDConfig(law="mjcf-position"), pidga.SimConfig(integrator="rk4"))
    assert theirs == pytest.approx(float(ours.ise[0]), rel=1e-3)


@pytest.mark.parametrize("robot", ["arm", "ur5"])
def test_the_paper_law_is_jazzys_pid_without_an_integral_clamp(robot, request):
    """Why paper-law gains export to Jazzy/Kilted unchanged (the UR5's default task saturates,
    so the anti-windup strategies are compared too)."""
    r = request.getfixturevalue(robot)
    preset = pidga.paper_preset() if robot == "arm" else pidga.robot_preset(r)
    task, gains = preset.task, preset.baseline
    for sim, period in ((pidga.SimConfig(), None), (pidga.SimConfig(integrator="rk4"), 0.002)):
        paper = pidga.simulate(r, gains, task, PIDConfig(control_period=period), sim)
        jazzy = pidga.simulate(r, gains, task, PIDConfig(law="ros2-jtc", i_clamp=1e9, control_period=period), sim)
        np.testing.assert_allclose(jazzy.ise, paper.ise, rtol=1e-12)
    data = yaml.safe_load(export_gains("ros2-jtc", gain_set(r, gains, PIDConfig()), dt=0.001)[0])
    g = data["joint_trajectory_controller"]["ros__parameters"]["gains"][r.joint_names[0]]
    assert g["i_clamp_max"] == NO_LIMIT and g["antiwindup_strategy"] == "conditional_integration"


JTC = """
arm_controller:
  ros__parameters:
    joints: [joint1, joint2]
    gains:
      joint1: {p: 30.0, i: 1.0, d: 6}
      joint2: {p: 32, d: 7.0}
"""


def test_import_maps_by_name_and_defaults_absent_terms_to_zero(arm, tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(JTC)
    g = read_gains(path, arm.joint_names)
    np.testing.assert_array_equal(g.kp, [[30.0, 32.0]])
    np.testing.assert_array_equal(g.ki, [[1.0, 0.0]])
    reordered = read_gains(path, tuple(reversed(arm.joint_names)))
    np.testing.assert_array_equal(reordered.kp, [[32.0, 30.0]])


@pytest.mark.parametrize(
    "text, needle",
    [
        (
            JTC.replace("joint2: {p: 32, d: 7.0}", "elbow: {p: 32}").replace("joint2]", "elbow]"),
            "joint 'elbow', which is not a controlled joint",
        ),
        (JTC.replace("      joint2: {p: 32, d: 7.0}\n", "").replace(", joint2]", "]"), "no gains for joint 'joint2'"),
        (JTC.replace("      joint2: {p: 32, d: 7.0}\n", ""), "lists joint 'joint2' but gives it no gains"),
        ("a: [1, 2", "not valid YAML"),
        ("arm_controller:\n  ros__parameters:\n    joints: [joint1]\n", "no controller with 'gains'"),
        (JTC + JTC.replace("arm_controller", "other"), "several controllers"),
        (JTC.replace("p: 30.0", "p: fast"), "joint1.p must be a finite number"),
        ("<mujoco><actuator><motor joint='joint1'/></actuator></mujoco>", "no <position>"),
    ],
)
def test_import_mistakes_are_one_line_errors(arm, tmp_path, capsys, text, needle):
    from pidga.cli import main

    path = tmp_path / "gains.yaml"
    path.write_text(text)
    with pytest.raises(pidga.ConfigError, match=needle):
        read_gains(path, arm.joint_names)
    code = main(["tune", "--baseline-from", str(path), "--generations", "1"])
    err = capsys.readouterr().err
    assert code == 2 and needle.split("'")[0] in err and len(err.strip().splitlines()) == 1


def test_every_float_round_trips_through_the_ros2_file(arm, tmp_path):
    """YAML 1.1 (PyYAML) reads 1e-05 as a string: pidga writes 1.0e-05, and reads a hand-written
    1e3 as the number ROS 2 reads."""
    tiny = pidga.Gains(np.array([[1e-05, 2.5e-12]]), np.array([[1e20, 3.0]]), np.array([[0.1, 1e-7]]))
    text, _ = export_gains("ros2-jtc", gain_set(arm, tiny, PIDConfig(law="ros2-jtc")))
    path = tmp_path / "gains.yaml"
    path.write_text(text)
    back = read_gains(path, arm.joint_names)
    for term in ("kp", "ki", "kd"):
        np.testing.assert_array_equal(getattr(back, term), getattr(tiny, term))
    assert "1.0e-05" in text
    path.write_text(text.replace("p: 1.0e-05", "p: 1e3"))
    assert read_gains(path, arm.joint_names).kp[0, 0] == 1000.0
