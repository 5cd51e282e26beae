"""Names that reach a generated file are escaped for that file's language (issue: code injection
through a robot or joint name): the files parse to exactly the names given, and nothing else."""

from __future__ import annotations

import ast
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml

import pidga
from pidga.deploy.export import export_gains
from pidga.deploy.gainset import GainSet

HOSTILE_ROBOT = 'arm"""\n__import__("os").system("echo pwned")\n"""-->\n<evil/>\nkey: [1'
HOSTILE_JOINTS = ('j1"/><inject x="1', "j2\n  evil: [1]\n")


def _source(law: str, **kw) -> GainSet:
    gains = pidga.Gains(np.array([[10.0, 20.0]]), np.array([[1.0, 2.0]]), np.array([[0.5, 0.7]]))
    return GainSet(HOSTILE_JOINTS, gains, law=law, effort_limit=np.array([50.0, 60.0]), robot=HOSTILE_ROBOT, **kw)


@pytest.mark.parametrize("fmt", ["ros2-jtc", "ros2-pid"])
def test_ros2_files_read_back_as_exactly_the_names(fmt):
    text, _ = export_gains(fmt, _source("ros2-jtc"))
    data = yaml.safe_load(text)
    name = "joint_trajectory_controller" if fmt == "ros2-jtc" else "pid_controller"
    assert set(data) == {"controller_manager", name}  # no injected top-level key
    params = data[name]["ros__parameters"]
    listed = params["joints"] if fmt == "ros2-jtc" else params["dof_names"]
    assert tuple(listed) == HOSTILE_JOINTS and tuple(params["gains"]) == HOSTILE_JOINTS
    assert "evil" not in params and "key" not in data


def test_mjcf_reads_back_as_exactly_the_names():
    text, _ = export_gains("mjcf", _source("mjcf-position"))
    root = ET.fromstring(text)  # one well-formed document
    assert [a.get("joint") for a in root.iter("position")] == list(HOSTILE_JOINTS)
    assert root.find(".//inject") is None and root.find(".//evil") is None


def test_the_drake_file_runs_no_injected_code(tmp_path):
    text, _ = export_gains("drake", _source("paper", anti_windup=False))
    tree = ast.parse(text)  # valid Python
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "__import__"]
    assert not calls  # the robot name stays inside comments
    names = {t.id for n in tree.body if isinstance(n, ast.Assign) for t in n.targets if isinstance(t, ast.Name)}
    assert {"JOINTS", "KP", "KI", "KD", "EFFORT_LIMIT", "BASE"} <= names
    joints = next(n.value for n in tree.body if isinstance(n, ast.Assign) and n.targets[0].id == "JOINTS")
    assert tuple(ast.literal_eval(joints)) == HOSTILE_JOINTS


def test_a_controller_name_that_is_not_a_ros_name_is_refused():
    with pytest.raises(pidga.ConfigError, match="not a ROS 2 controller name"):
        export_gains("ros2-jtc", _source("ros2-jtc"), name="c:\n  evil: [1")
