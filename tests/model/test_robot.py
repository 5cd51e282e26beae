from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pidga
from tests.paper_model import coriolis, gravity, mass_matrix


def test_paper_arm_matches_closed_form(arm, rng):
    data = arm.model.createData()
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 2)
        v = rng.uniform(-3, 3, 2)
        np.testing.assert_allclose(arm.mass_matrix(q), mass_matrix(q), atol=1e-5)
        np.testing.assert_allclose(arm.gravity(q), gravity(q), atol=1e-9)
        # RNEA with zero acceleration minus gravity is the velocity term C(q, v) v.
        c = pin.rnea(arm.model, data, q, v, np.zeros(2)) - arm.gravity(q)
        np.testing.assert_allclose(c, coriolis(q, v), atol=1e-5)


def test_paper_typo_is_not_what_pinocchio_gives(arm):
    q, v = np.array([0.3, 1.1]), np.array([1.5, -0.7])
    data = arm.model.createData()
    c = pin.rnea(arm.model, data, q, v, np.zeros(2)) - arm.gravity(q)
    typo = -5.0 * 0.34 * 0.34 * np.sin(q[1]) * v[0] * v[1]
    assert abs(c[1] - typo) > 0.1


def test_paper_arm_limits_do_not_bind(arm):
    assert np.all(arm.effort_limit >= 1000)
    assert arm.joint_types == ("revolute", "revolute")


def test_panda_fingers_locked_by_default(panda):
    assert panda.n == 7
    assert all("finger" not in name for name in panda.joint_names)
    assert set(panda.locked) == {"panda_finger_joint1", "panda_finger_joint2"}
    # Home is the SRDF's reference posture, inside the limits.
    assert np.all(panda.home >= panda.lower) and np.all(panda.home <= panda.upper)


def test_choose_and_lock_joints(ur5):
    robot = pidga.load_robot("ur5", joints=["shoulder_lift_joint", "elbow_joint"], locked={"wrist_1_joint": 0.3})
    assert robot.joint_names == ("shoulder_lift_joint", "elbow_joint")
    assert robot.locked["wrist_1_joint"] == pytest.approx(0.3)
    assert robot.model.nv == 2


def test_unknown_joint_lists_valid_ones():
    with pytest.raises(pidga.JointError, match="valid: .*shoulder_pan_joint"):
        pidga.load_robot("ur5", joints=["shoulder_pan_joint", "nope"])


def test_unknown_example_robot_suggests_close_names():
    with pytest.raises(pidga.RobotError, match="did you mean .*panda"):
        pidga.load_robot("pandda")


def test_continuous_joints_map_to_cos_sin(kinova, rng):
    assert kinova.has_continuous and kinova.nq == 9 and kinova.n == 6
    q = rng.uniform(-3, 3, (5, kinova.n))
    q[:, kinova.continuous] = np.arctan2(np.sin(q[:, kinova.continuous]), np.cos(q[:, kinova.continuous]))
    np.testing.assert_allclose(kinova.from_pin_q(kinova.to_pin_q(q)), q, atol=1e-12)
    # Stepping joint coordinates by v*dt is what pin.integrate does on Pinocchio's configuration.
    v = rng.normal(size=kinova.n)
    stepped = kinova.to_pin_q(q[0] + 0.01 * v)
    np.testing.assert_allclose(stepped, pin.integrate(kinova.model, kinova.to_pin_q(q[0]), 0.01 * v), atol=1e-12)


def test_urdf_text_and_path_give_same_model(arm):
    from_text = pidga.load_robot(arm.urdf_xml)
    assert from_text.source == "<urdf string>"
    np.testing.assert_allclose(from_text.mass_matrix([0.2, 0.4]), arm.mass_matrix([0.2, 0.4]))


def test_damping_and_friction_read_from_urdf():
    z1 = pidga.load_robot("z1")
    np.testing.assert_allclose(z1.damping, [1, 2, 1, 1, 1, 1])
    np.testing.assert_allclose(z1.friction, [1, 2, 1, 1, 1, 1])


def test_scale_link_mass_changes_dynamics(arm):
    heavier = pidga.load_robot(pidga.scale_link_mass(arm.urdf_xml, "link2", 2.0))
    q = np.array([0.4, 0.3])
    np.testing.assert_allclose(heavier.mass_matrix(q)[1, 1], 2 * arm.mass_matrix(q)[1, 1], rtol=1e-5)


@pytest.mark.filterwarnings("ignore::pidga.PidgaWarning")
def test_a_link_named_like_a_joint_loads_and_keeps_its_geometry_frames():
    """example-robot-data's SO-100 has a link and a joint both called 'gripper'."""
    robot = pidga.load_robot("so100")
    assert "gripper" not in robot.joint_names and "gripper" in robot.locked
    assert "gripper" in [f.name for f in robot.full_model.frames if f.type == pin.FrameType.BODY]
    preset = pidga.robot_preset(robot)
    assert not pidga.simulate(robot, preset.baseline, preset.task).diverged.any()


def test_inertia_round_off_is_tolerated_against_the_robots_scale():
    """Tiago's antenna link has eigenvalues [-3.5e-8, 3.5e-8, 9.1e-8] kg*m^2: URDF rounding."""
    robot = pidga.load_robot("tiago_no_hand")
    assert robot.n > 0


def test_example_robot_data_loader_giving_another_robot_is_caught():
    with pytest.warns(pidga.PidgaWarning, match="a 'ur5'; pidga loads ur3_robot.urdf"):
        ur3 = pidga.load_robot("ur3")
    ur5 = pidga.load_robot("ur5")
    assert ur3.name == "ur3" and ur3.source == "ur3"
    assert not np.allclose(ur3.mass_matrix(ur3.home), ur5.mass_matrix(ur5.home))


def test_repr_is_one_line_with_name_joints_and_source(ur5):
    text = repr(ur5)
    assert "\n" not in text and len(text) < 300
    assert text.startswith("Robot(name='ur5'") and "shoulder_pan_joint" in text and "source='ur5'" in text
