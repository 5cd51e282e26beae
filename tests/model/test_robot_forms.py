"""Every way a robotics user holds a robot: URDF path or text (with package_dirs), an
example-robot-data name, a pinocchio.Model, a RobotWrapper; anything else is a clear error."""

from __future__ import annotations

import warnings

import example_robot_data as erd
import numpy as np
import pinocchio as pin
import pytest

import pidga
from pidga.model.model_urdf import urdf_from_model


@pytest.fixture(scope="module")
def wrapper():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return erd.load("ur5")


@pytest.mark.parametrize("name", ["ur5", "panda", "kinova"])
def test_a_model_written_as_urdf_has_the_same_dynamics(name):
    model = erd.load(name).model
    again = pin.buildModelFromXML(urdf_from_model(model, name))
    rng = np.random.default_rng(0)
    q = pin.neutral(model)
    for _ in range(3):
        v, tau = rng.normal(size=model.nv), rng.normal(size=model.nv)
        a = pin.aba(model, model.createData(), q, v, tau)
        b = pin.aba(again, again.createData(), q, v, tau)
        np.testing.assert_allclose(b, a, atol=1e-10)
        q = pin.integrate(model, q, 0.1 * v)
    np.testing.assert_array_equal(again.effortLimit, model.effortLimit)
    np.testing.assert_array_equal(again.velocityLimit, model.velocityLimit)


def test_pinocchio_model_and_wrapper_work_like_the_urdf(wrapper, ur5):
    from_model = pidga.load_robot(wrapper.model)
    from_wrapper = pidga.load_robot(wrapper)
    assert from_model.joint_names == ur5.joint_names and from_model.source == "<pinocchio model 'ur5'>"
    np.testing.assert_allclose(from_model.mass_matrix(ur5.home), ur5.mass_matrix(ur5.home), atol=1e-12)
    preset = pidga.robot_preset(ur5)
    expected = pidga.simulate(ur5, preset.baseline, preset.task).ise
    np.testing.assert_allclose(pidga.simulate(from_model, preset.baseline, preset.task).ise, expected, rtol=1e-9)
    np.testing.assert_allclose(pidga.simulate(wrapper.model, preset.baseline, preset.task).ise, expected, rtol=1e-9)
    # workers rebuild it from plain data, as from a URDF
    rebuilt = pidga.load_robot(from_model.spec())
    assert rebuilt.urdf_xml == from_model.urdf_xml and rebuilt.joint_names == from_model.joint_names
    # the viewer draws the wrapper's own geometry; a bare model has none, and says so
    from pidga.outputs.viewer import geometry_model

    assert len(geometry_model(from_wrapper).geometryObjects) == len(wrapper.visual_model.geometryObjects)
    assert from_wrapper.full_model is wrapper.model
    with pytest.raises(pidga.PidgaError, match="no geometry to draw: pass visual_model="):
        geometry_model(from_model)


def test_urdf_text_with_package_dirs(ur5, tmp_path):
    robot = pidga.load_robot(ur5.urdf_xml, package_dirs=[tmp_path])
    assert robot.package_dirs == (str(tmp_path),) and robot.joint_names == ur5.joint_names


@pytest.mark.parametrize("thing", [42, None, {"urdf": "x"}, np.zeros(3)])
def test_anything_else_is_a_robot_error_in_one_line(thing):
    with pytest.raises(pidga.RobotError) as info:
        pidga.load_robot(thing)
    text = str(info.value)
    assert "is not a robot pidga can load" in text and "\n" not in text and len(text) < 300


def test_simulate_with_something_that_is_not_a_robot_is_a_robot_error():
    with pytest.raises(pidga.RobotError, match="not a robot"):
        pidga.simulate(object(), pidga.Gains.from_vector([1, 0, 0]), pidga.paper_task())


def test_one_home_pose_rule_for_every_form():
    import example_robot_data as erd

    import pidga

    wrapper = erd.load("panda")
    by_name, by_wrapper, by_model = (pidga.load_robot(s) for s in ("panda", wrapper, wrapper.model))
    assert np.allclose(by_name.home, by_wrapper.home) and np.allclose(by_name.home, by_model.home)
    assert by_name.home[3] == pytest.approx(-2.35619)  # the SRDF's reference posture, not zeros
    a, b = pidga.robot_preset(by_name), pidga.robot_preset(by_wrapper)
    ise = [pidga.simulate(p.robot, p.baseline, p.task).integrals["ise"].sum() for p in (a, b)]
    assert ise[0] == pytest.approx(ise[1], rel=1e-9)  # was 0.01034 vs 0.01167


def test_tune_takes_the_presets_bounds_and_gives_gains_by_joint():
    import pidga

    preset = pidga.paper_preset()
    result = pidga.tune(preset, pidga.TuneConfig(ga=pidga.GAConfig(population=6, max_generations=2)))
    table = result.by_joint
    assert list(table) == list(preset.robot.joint_names)
    assert table["joint1"]["kp"] == pytest.approx(float(result.gains.kp[0, 0]))
    with pytest.raises(pidga.ConfigError, match="both lower and upper"):
        pidga.TuneConfig(lower=preset.lower)
