"""One arm, one default task, however it is given: an example-robot-data name or its URDF file
by path (erd's home pose either way), a URDF with velocity limits or an MJCF file without (timed
for the stated default speed)."""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import pidga
from pidga.model.sources import example_robot, example_robot_at
from pidga.sim.task import DEFAULT_VELOCITY_ROTATION

ARM = Path(__file__).parent / "data" / "menagerie_style_arm.xml"


def _load(source):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return pidga.load_robot(source)


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_an_erd_urdf_by_path_is_the_named_robot(name):
    path, *_ = example_robot(name)
    assert example_robot_at(path) == name
    by_name, by_path = _load(name), _load(path)
    np.testing.assert_array_equal(by_name.home, by_path.home)
    a, b = pidga.default_task(by_name), pidga.default_task(by_path)
    np.testing.assert_array_equal(a.q0, b.q0)
    np.testing.assert_array_equal(a.reference.target, b.reference.target)
    assert a.reference.move_time == b.reference.move_time and a.duration == b.duration


def test_a_urdf_elsewhere_is_no_erd_robot(tmp_path):
    path, *_ = example_robot("ur5")
    copy = tmp_path / "ur5.urdf"
    copy.write_text(Path(path).read_text())
    assert example_robot_at(copy) is None


def test_an_mjcf_arm_without_velocity_limits_is_timed_for_the_stated_speed(tmp_path):
    mjcf = _load(str(ARM))
    assert not np.isfinite(mjcf.velocity_limit).any()
    root = ET.fromstring(mjcf.urdf_xml)
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if limit is not None:
            limit.set("velocity", repr(DEFAULT_VELOCITY_ROTATION))
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(ET.tostring(root, encoding="unicode"))
    limited = _load(str(urdf))
    assert np.all(limited.velocity_limit == DEFAULT_VELOCITY_ROTATION)
    a, b = pidga.default_task(mjcf), pidga.default_task(limited)
    assert a.reference.move_time == b.reference.move_time > 0.5  # not the shortest move any more
