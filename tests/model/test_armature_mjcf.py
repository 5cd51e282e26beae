"""Armature everywhere (one effective-inertia helper, checked against MuJoCo's qM) and MJCF robots."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import pidga
from pidga.exceptions import JointError, RobotError
from pidga.model.robot import load_robot

DATA = Path(__file__).parent / "data"
ARM = DATA / "menagerie_style_arm.xml"


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", pidga.PidgaWarning)
        yield


def _mujoco_mass(xml_path: str | None, q: np.ndarray, urdf: str | None = None, armature=None) -> np.ndarray:
    mujoco = pytest.importorskip("mujoco")
    if urdf is not None:
        spec = mujoco.MjSpec.from_string(urdf)
        for name, a in (armature or {}).items():
            spec.joint(name).armature = a
        model = spec.compile()
    else:
        model = mujoco.MjModel.from_xml_path(xml_path)
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    return full


def test_panda_wrist_inertia_counts_the_armature_once():
    plain = load_robot("panda")
    geared = load_robot("panda", armature=0.1)
    q = geared.home
    # Pinocchio's CRBA holds the armature: joint 7's effective inertia is its link's plus 0.1,
    # not plus 0.2 (the double count the issue measured: 0.2067 against 0.1067).
    assert geared.joint_inertia(q)[6] == pytest.approx(plain.joint_inertia(q)[6] + 0.1, rel=1e-12)
    assert geared.joint_inertia(q)[6] == pytest.approx(0.1067, abs=5e-4)
    from pidga.tuning.presets import DEFAULT_BANDWIDTH

    gains = pidga.default_gains(geared)  # Kd = 3 w m, m the effective inertia counted once
    assert gains.kd[0, 6] == pytest.approx(3 * DEFAULT_BANDWIDTH * geared.joint_inertia(q)[6], rel=1e-12)


def test_joint_inertia_matches_mujoco_qM_with_armature():
    from pidga.deploy.mjcf import dynamics_urdf

    robot = load_robot("ur5", armature=[0.3, 0.3, 0.15, 0.04, 0.04, 0.04])
    q = np.array([0.3, -1.1, 1.4, -0.5, 0.9, 0.2])
    theirs = _mujoco_mass(None, q, dynamics_urdf(robot), dict(zip(robot.joint_names, robot.armature, strict=True)))
    assert np.abs(theirs - robot.mass_matrix(q)).max() < 1e-12 * np.abs(theirs).max() + 1e-14
    assert np.allclose(robot.joint_inertia(q), np.diag(theirs), rtol=1e-12, atol=1e-14)


def test_armature_in_the_dynamics_bounds_and_step():
    plain, geared = load_robot("panda"), load_robot("panda", armature=0.1)
    q = plain.home
    tau = np.zeros(plain.n)
    a_plain = pin.aba(plain.model, plain.model.createData(), q, np.zeros(plain.n), tau + 1.0)
    a_geared = pin.aba(geared.model, geared.model.createData(), q, np.zeros(plain.n), tau + 1.0)
    assert not np.allclose(a_plain, a_geared)
    p_plain, p_geared = pidga.robot_preset(plain), pidga.robot_preset(geared)
    # The wrist's Kd bound, set by the margins at its lightest inertia, grows with it (Kp and Ki
    # stay at the effort caps).
    assert p_geared.upper[6, 2] > 5 * p_plain.upper[6, 2]
    assert p_geared.dt >= p_plain.dt
    # Simulated with the armature: the same gains move the heavier wrist less far at first.
    task = pidga.Task.step(q, q + 0.1, 0.2)
    g = pidga.default_gains(plain)
    r_plain = pidga.simulate(plain, g, task)
    r_geared = pidga.simulate(geared, g, task)
    assert abs(r_geared.q[0, 20, 6] - q[6]) < abs(r_plain.q[0, 20, 6] - q[6])


def test_armature_forms_and_errors():
    model = pin.buildModelFromUrdf(str(Path(pidga.tuning.presets.PAPER_URDF)))
    model.armature[:] = [0.05, 0.02]
    robot = load_robot(model)  # no longer refused
    assert robot.armature.tolist() == [0.05, 0.02]
    again = load_robot(robot.spec())
    assert again.armature.tolist() == [0.05, 0.02]
    assert load_robot(model, armature={"joint2": 0.5}).armature.tolist() == [0.05, 0.5]
    with pytest.raises(JointError, match="armature.*needs 1 value or 2"):
        load_robot(model, armature=[1, 2, 3])
    with pytest.raises(JointError, match="joint1.*>= 0"):
        load_robot(model, armature=[-1, 0])
    with pytest.raises(JointError, match="nope.*not a controlled joint"):
        load_robot(model, armature={"nope": 1.0})


def test_armature_scenarios(tmp_path):
    from pidga.tuning.scenarios import ModelVariant, ScenarioSpace, draw, variant_robot

    robot = load_robot("ur5", armature=0.1)
    v = variant_robot(robot, ModelVariant(armature_scale=2.0))
    assert np.allclose(v.armature, 0.2)
    v = variant_robot(robot, ModelVariant(armature=(0.0, 0.1, 0.2, 0.3, 0.4, 0.5)))
    assert v.armature.tolist() == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
    scenarios = draw(robot, pidga.default_task(robot), ScenarioSpace(armature_scale=(0.5, 2.0), samples=4))
    scales = [s.variant.armature_scale for s in scenarios]
    assert scales[0] == 1.0 and len(set(scales)) == 5 and min(scales[1:]) >= 0.5 and max(scales) <= 2.0
    assert np.allclose(variant_robot(robot, scenarios[1].variant).armature, 0.1 * scales[1])


def test_cli_armature_option_and_scenario_file(tmp_path, capsys):
    from pidga.cli import main

    assert main(["simulate", "--robot", "ur5", "--armature", "0.2", "--duration", "0.3", "--json"]) == 0
    geared = capsys.readouterr().out
    assert main(["simulate", "--robot", "ur5", "--duration", "0.3", "--json"]) == 0
    assert capsys.readouterr().out != geared
    assert main(["simulate", "--robot", "ur5", "--armature", "1,2", "--duration", "0.3"]) == 2
    assert "armature" in capsys.readouterr().err
    f = tmp_path / "s.toml"
    f.write_text("[[model]]\narmature = 0.3\n[[model]]\narmature_scale = 2.0\n")
    assert main(["simulate", "--robot", "ur5", "--armature", "0.1", "--scenarios", str(f), "--duration", "0.3"]) == 0
    out = capsys.readouterr().out
    assert "armature 0.3" in out and "armature x2" in out
    f.write_text('[[model]]\narmature = "heavy"\n')
    assert main(["simulate", "--robot", "ur5", "--scenarios", str(f), "--duration", "0.3"]) == 2
    assert "armature" in capsys.readouterr().err


def test_menagerie_style_mjcf_loads_with_its_joint_properties():
    robot = load_robot(ARM)
    assert robot.joint_names == ("joint1", "joint2", "joint3")
    assert robot.armature.tolist() == [0.1, 0.1, 0.02]  # default classes resolved
    assert robot.damping.tolist() == [1.0, 1.0, 0.2]
    assert robot.effort_limit.tolist() == [87.0, 87.0, 12.0]  # actuator force ranges
    assert robot.home.tolist() == [0.2, -0.6, 0.9]  # the "home" keyframe
    assert robot.upper.tolist() == [2.9, 2.9, 3.0]
    q = np.array([0.3, -0.2, 0.5])
    theirs = _mujoco_mass(str(ARM), q)
    assert np.abs(theirs - robot.mass_matrix(q)).max() < 1e-12
    assert robot.geometry is not None and robot.mjcf_xml
    text = load_robot(ARM.read_text())  # MJCF text, by its root element
    assert np.allclose(text.mass_matrix(q), robot.mass_matrix(q))
    assert load_robot(robot.spec()).mjcf_xml == robot.mjcf_xml


def test_mjcf_without_ranges_meshes_or_inertials(tmp_path):
    f = tmp_path / "free.xml"
    f.write_text(
        '<mujoco model="free"><compiler angle="radian"/><worldbody>'
        '<body name="l1" pos="0 0 0.1"><joint name="a" axis="0 1 0"/>'
        '<geom type="capsule" size="0.02" fromto="0 0 0 0.3 0 0" mass="1"/><body name="l2" pos="0.3 0 0">'
        '<joint name="b" axis="0 1 0" range="-1.5 1.5"/>'
        '<geom type="box" size="0.1 0.02 0.02" pos="0.1 0 0" mass="0.5"/>'
        '</body></body></worldbody><actuator><motor joint="a" gear="10" ctrlrange="-1 1"/>'
        '<motor joint="b" ctrlrange="-2 2"/></actuator></mujoco>'
    )
    robot = load_robot(f)
    assert robot.joint_types == ("continuous", "revolute")  # a hinge without a range is unbounded
    assert robot.effort_limit.tolist() == [10.0, 2.0]  # a motor's ctrlrange times its gear
    result = pidga.simulate(robot, pidga.default_gains(robot), pidga.default_task(robot))
    assert not result.diverged[0]


def test_bad_mjcf_is_one_clear_error(tmp_path):
    f = tmp_path / "bad.xml"
    f.write_text("<mujoco><worldbody><body><joint name='x' type='ball'/></body></worldbody>")
    with pytest.raises(RobotError, match="bad.xml"):
        load_robot(f)


def test_mjcf_robot_tunes_and_verifies_against_mujoco_to_round_off(tmp_path, capsys):
    pytest.importorskip("mujoco")
    from pidga.cli import main

    out = tmp_path / "run"
    code = main(["tune", "--robot", str(ARM), "--generations", "3", "--population", "8", "--integrator", "rk4",
                 "--out", str(out)])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    capsys.readouterr()
    assert main(["verify", "--results", str(out / "results.json"), "--tolerance", "1e-9"]) == 0
    text = capsys.readouterr().out
    assert "the robot's own MJCF file" in text and "armature set to pidga's: joint1 0.1" in text
    assert "PASS" in text
