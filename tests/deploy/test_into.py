"""``pidga export --into``: the gains of one controller updated in a real multi-controller file
(the UR driver's ``ur_controllers.yaml``), every other line kept."""

from __future__ import annotations

import difflib
from pathlib import Path

import numpy as np
import pytest
import yaml

import pidga
from pidga.cli import main

UR = Path(__file__).parent / "data" / "ur_controllers.yaml"
GAINS = ",".join(["500", "50", "20"] * 6)


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _effort_copy(tmp_path: Path) -> tuple[Path, str]:
    """The UR file with its joint_trajectory_controller on an effort interface (the one edit a
    user makes before torque control), as the starting point."""
    text = UR.read_text()
    head = "joint_trajectory_controller:\n  ros__parameters:\n"
    start = text.index(head)
    block = text[start:]
    block = block.replace("    command_interfaces:\n      - position", "    command_interfaces:\n      - effort", 1)
    text = text[:start] + block
    path = tmp_path / "ur_controllers.yaml"
    path.write_text(text)
    return path, text


def test_only_the_named_controllers_gains_change(tmp_path, capsys):
    path, before = _effort_copy(tmp_path)
    code, out, err = run(
        capsys, "export", "--robot", "ur5", "--law", "ros2-jtc", "--gains", GAINS,
        "--into", path, "--name", "joint_trajectory_controller",
    )  # fmt: skip
    assert code == 0, err
    assert "gains of 'joint_trajectory_controller', 6 joints" in out
    after = path.read_text()
    diff = [d for d in difflib.ndiff(before.splitlines(), after.splitlines()) if d[:1] in "+-"]
    assert not [d for d in diff if d.startswith("-")]  # nothing removed or rewritten
    added = [d[2:] for d in diff]
    # The additions form one block: the gains of the six joints, under their $(var tf_prefix) names.
    assert added[0] == "    gains:"
    assert all(line.startswith("      ") for line in added[1:])
    data = yaml.safe_load(after)
    gains = data["joint_trajectory_controller"]["ros__parameters"]["gains"]
    assert list(gains) == [f"$(var tf_prefix){j}" for j in pidga.load_robot("ur5").joint_names]
    first = gains["$(var tf_prefix)shoulder_pan_joint"]
    assert (first["p"], first["i"], first["d"]) == (500.0, 50.0, 20.0)
    assert first["antiwindup_strategy"] == "conditional_integration" and first["i_clamp_max"] == 150.0
    # Every comment and every other controller is as it was.
    assert [ln for ln in after.splitlines() if ln.strip().startswith("#")] == [
        ln for ln in before.splitlines() if ln.strip().startswith("#")
    ]
    old = yaml.safe_load(before)
    for name, entry in old.items():
        if name != "joint_trajectory_controller":
            assert data[name] == entry
    # Updating again replaces the values in place, adding nothing.
    code, _, err = run(
        capsys, "export", "--robot", "ur5", "--law", "ros2-jtc", "--gains", GAINS.replace("500", "400"),
        "--into", path, "--name", "joint_trajectory_controller",
    )  # fmt: skip
    assert code == 0, err
    again = path.read_text()
    changed = [d for d in difflib.ndiff(after.splitlines(), again.splitlines()) if d[:1] in "+-"]
    assert len(changed) == 12 and all(" p: " in d for d in changed)  # six joints' p, old and new


@pytest.mark.parametrize(
    "edit, name, robot, needle",
    [
        (False, "joint_trajectory_controller", "ur5", "commands ['position'], not effort"),
        (True, "no_such_controller", "ur5", "has no controller 'no_such_controller' (has: "),
        (True, "forward_effort_controller", "ur5", "is not a joint_trajectory_controller or pid_controller"),
        (True, "joint_trajectory_controller", "kinova", "has no joint j2s6s200_joint_1"),
    ],
)
def test_what_cannot_be_merged_is_refused_in_one_line(tmp_path, capsys, edit, name, robot, needle):
    path = _effort_copy(tmp_path)[0] if edit else UR
    before = path.read_text()
    gains = GAINS if robot == "ur5" else ",".join(["5", "1", "1"] * 6)
    code, _, err = run(capsys, "export", "--robot", robot, "--law", "ros2-jtc", "--gains", gains,
                       "--into", path, "--name", name)  # fmt: skip
    assert code == 2
    assert needle in err and err.count("\n") == 1
    assert path.read_text() == before  # nothing written


def test_into_writes_the_keys_of_the_distro(tmp_path, capsys):
    path, _ = _effort_copy(tmp_path)
    out = tmp_path / "humble.yaml"
    code, _, err = run(
        capsys, "export", "--robot", "ur5", "--law", "ros2-jtc", "--distro", "humble", "--gains", GAINS,
        "--into", path, "--name", "joint_trajectory_controller", "--out", out,
    )  # fmt: skip
    assert code == 0, err
    g = yaml.safe_load(out.read_text())["joint_trajectory_controller"]["ros__parameters"]["gains"]
    entry = g["$(var tf_prefix)elbow_joint"]
    assert entry["i_clamp"] == 150.0 and "i_clamp_max" not in entry and "angle_wraparound" in entry
    np.testing.assert_array_equal([entry["p"], entry["i"], entry["d"]], [500.0, 50.0, 20.0])


MENAGERIE_STYLE = """<mujoco model="two_link">
  <!-- In Menagerie's style: gains in a default class, actuators inherit them. -->
  <default>
    <default class="arm">
      <joint armature="0.1" damping="1"/>
      <general dyntype="none" biastype="affine" gainprm="4500" biasprm="0 -4500 -450" forcerange="-87 87"/>
    </default>
  </default>
  <worldbody>
    <body name="link1">
      <joint name="joint1" class="arm" axis="0 0 1"/>
      <geom type="capsule" size="0.05" fromto="0 0 0 0.5 0 0" mass="1"/>
      <body name="link2" pos="0.5 0 0">
        <joint name="joint2" class="arm" axis="0 0 1"/>
        <geom type="capsule" size="0.05" fromto="0 0 0 0.5 0 0" mass="1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <general class="arm" name="actuator1" joint="joint1"/>
    <position name='actuator2' joint='joint2' kp='10' kv='1' forcerange="-50 50"/>
  </actuator>
</mujoco>
"""


def test_mjcf_into_sets_only_the_servo_gains(tmp_path, capsys):
    import mujoco

    path = tmp_path / "arm.xml"
    path.write_text(MENAGERIE_STYLE)
    code, out, err = run(capsys, "export", "--law", "mjcf-position", "--gains", "97.5,0,13.5,98.5,0,12.2",
                         "--into", path)  # fmt: skip
    assert code == 0, err
    after = path.read_text()
    changed = [d for d in difflib.ndiff(MENAGERIE_STYLE.splitlines(), after.splitlines()) if d[:1] in "+-"]
    assert len(changed) == 4 and all("actuator" in d for d in changed)  # the two actuator lines
    model = mujoco.MjModel.from_xml_string(after)
    a1, a2 = model.actuator("actuator1"), model.actuator("actuator2")
    assert a1.gainprm[0] == 97.5 and list(a1.biasprm[:3]) == [0.0, -97.5, -13.5]
    assert a2.gainprm[0] == 98.5 and list(a2.biasprm[:3]) == [0.0, -98.5, -12.2]
    assert list(a1.forcerange) == [-87.0, 87.0] and list(a2.forcerange) == [-50.0, 50.0]  # kept
    assert "kp='98.5'" in after  # its own quotes


def test_mjcf_into_refuses_a_joint_without_a_servo_and_another_law(tmp_path, capsys):
    path = tmp_path / "arm.xml"
    path.write_text(MENAGERIE_STYLE.replace('    <general class="arm" name="actuator1" joint="joint1"/>\n', ""))
    code, _, err = run(capsys, "export", "--law", "mjcf-position", "--gains", "97.5,0,13.5,98.5,0,12.2",
                       "--into", path)  # fmt: skip
    assert code == 2 and "has no position actuator on joint1" in err
    code, _, err = run(capsys, "export", "--gains", "97.5,1,13.5,98.5,1,12.2", "--into", path)  # paper law
    assert code == 2 and "--force" in err
