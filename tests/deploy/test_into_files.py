"""``pidga export --into`` on the user's own file: only the lines of the gains it sets change,
byte for byte elsewhere, on upstream files kept as test data (franka_ros2's ``controllers.yaml``,
the UR driver's ``ur_controllers.yaml``, ros2_control_demos' ``rrbot_controllers.yaml``); the
file's mode, link and anchors are kept or the edit is refused."""

from __future__ import annotations

import difflib
import os
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

import pidga
from pidga.cli import main
from pidga.control.controller import PIDConfig
from pidga.deploy.export import gain_set
from pidga.deploy.ros2_into import merge_ros2
from pidga.exceptions import ConfigError

DATA = Path(__file__).parent / "data"


def _source(robot, distro="jazzy"):
    n = robot.n
    gains = pidga.Gains(np.full((1, n), 97.5), np.full((1, n), 9.0), np.full((1, n), 13.5))
    return replace(gain_set(robot, gains, PIDConfig(law="ros2-jtc", distro=distro)), dt=0.001)


@pytest.fixture(scope="module")
def panda():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return pidga.load_robot("panda")


def _changed(before: str, after: str) -> tuple[list[str], list[str]]:
    """(lines removed or rewritten, lines added) between two texts, line ends included."""
    a, b = before.splitlines(keepends=True), after.splitlines(keepends=True)
    diff = list(difflib.ndiff(a, b))
    return [d[2:] for d in diff if d.startswith("- ")], [d[2:] for d in diff if d.startswith("+ ")]


def test_franka_flow_gains_are_set_on_their_own_lines_only(panda, tmp_path):
    """franka_ros2's gains are one flow mapping per joint with Humble's ``i_clamp``; the Jazzy
    merge sets each on its line, removes ``i_clamp`` (Jazzy's JTC does not read it) and says so;
    every other byte, the whitespace-only line 27 too, is kept."""
    path = tmp_path / "controllers.yaml"
    path.write_bytes((DATA / "franka_controllers.yaml").read_bytes())
    before = path.read_text()
    text, fmt, name, notes = merge_ros2(path, _source(panda), None, "jazzy")
    assert (fmt, name) == ("ros2-jtc", "joint_trajectory_controller")  # the one effort JTC of the file
    removed, added = _changed(before, text)
    assert len(removed) == len(added) == 7
    assert all(line.startswith("      panda_joint") and ": { p:" in line for line in added)
    kept = [line for line in before.splitlines(keepends=True) if line not in removed]
    assert [line for line in text.splitlines(keepends=True) if line not in added] == kept
    blank = before.splitlines().index("    ")  # a whitespace-only line of the upstream file
    assert text.splitlines()[blank] == "    "
    gains = yaml.safe_load(text)["joint_trajectory_controller"]["ros__parameters"]["gains"]
    g = gains["panda_joint1"]
    assert (g["p"], g["i"], g["d"]) == (97.5, 9.0, 13.5) and "i_clamp" not in g
    assert g["antiwindup_strategy"] == "conditional_integration" and g["u_clamp_max"] == 87.0
    assert any("removed keys of the old gains" in n and "i_clamp (panda_joint1" in n for n in notes)
    # Merged again: the same file, nothing stale left, nothing added twice.
    path.write_text(text)
    again, _, _, notes2 = merge_ros2(path, _source(panda), None, "jazzy")
    assert again == text and not any("removed" in n for n in notes2)


def test_humble_keeps_franka_i_clamp_and_drops_what_humble_does_not_read(panda, tmp_path):
    path = tmp_path / "controllers.yaml"
    path.write_bytes((DATA / "franka_controllers.yaml").read_bytes())
    text, *_ = merge_ros2(path, _source(panda, "humble"), None, "humble")
    g = yaml.safe_load(text)["joint_trajectory_controller"]["ros__parameters"]["gains"]["panda_joint7"]
    assert g["i_clamp"] == 12.0 and "i_clamp_max" not in g and g["angle_wraparound"] is False
    # Back to Jazzy: Humble's keys go.
    path.write_text(text)
    text, _, _, notes = merge_ros2(path, _source(panda), None, "jazzy")
    g = yaml.safe_load(text)["joint_trajectory_controller"]["ros__parameters"]["gains"]["panda_joint7"]
    assert "i_clamp" not in g and "angle_wraparound" not in g and g["i_clamp_max"] == 12.0
    assert any("angle_wraparound" in n for n in notes)


def test_ur_driver_file_gets_one_gains_block_and_its_missing_update_rate_said(tmp_path):
    ur5 = pidga.load_robot("ur5")
    text = (DATA / "ur_controllers.yaml").read_text()
    head = "joint_trajectory_controller:\n  ros__parameters:\n"
    start = text.index(head)
    text = text[:start] + text[start:].replace("      - position", "      - effort", 1)
    path = tmp_path / "ur_controllers.yaml"
    path.write_text(text)
    merged, _, name, notes = merge_ros2(path, _source(ur5), "joint_trajectory_controller", "jazzy")
    removed, added = _changed(text, merged)
    assert removed == [] and added[0] == "    gains:\n" and len(added) == 1 + 6 * 10
    assert any("sets no controller_manager update_rate: the gains assume 1000 Hz" in n for n in notes)
    # The file has more than one effort controller for these joints? Only this one after the edit.
    merged2, _, chosen, _ = merge_ros2(path, _source(ur5), None, "jazzy")
    assert chosen == "joint_trajectory_controller" and merged2 == merged


def test_ros2_control_demos_file_is_refused_until_it_fits_then_spliced(tmp_path, capsys):
    """example_1's JTC commands positions and reads only positions: refused, naming what is
    wrong; on effort with position and velocity states, a gains block is added and nothing else
    changes."""
    arm = pidga.paper_robot()
    original = (DATA / "rrbot_controllers.yaml").read_text()
    path = tmp_path / "rrbot_controllers.yaml"
    path.write_text(original)
    name = "joint_trajectory_position_controller"
    with pytest.raises(ConfigError, match="commands \\['position'\\], not effort"):
        merge_ros2(path, _source(arm), name, "jazzy")
    effort = original.replace("    command_interfaces:\n      - position", "    command_interfaces:\n      - effort")
    path.write_text(effort)
    with pytest.raises(ConfigError, match="reads no velocity state"):
        merge_ros2(path, _source(arm), name, "jazzy")
    fitting = effort.replace("    state_interfaces:\n      - position\n", "    state_interfaces:\n      - position\n"
                             "      - velocity\n")  # fmt: skip
    path.write_text(fitting)
    code = main(["export", "--robot", "paper", "--law", "ros2-jtc", "--gains", "97.5,9,13.5,97.5,9,13.5",
                 "--dt", "0.001", "--into", str(path)])  # fmt: skip
    out, err = capsys.readouterr()
    assert code == 0, err
    assert f"gains of '{name}', the one controller of the file that commands these joints by effort" in out
    assert "update_rate 10 Hz, the gains were tuned at 1000 Hz" in err
    removed, added = _changed(fitting, path.read_text())
    assert removed == [] and added[0] == "    gains:\n"


@pytest.fixture()
def small(tmp_path):
    """A file of the user's with what a dump would rewrite: ``key :``, ``.NAN``, a flow list,
    a whitespace-only line, CRLF line ends and a BOM."""
    text = (
        "\ufeffcontroller_manager:\r\n  ros__parameters:\r\n    update_rate : 1000\r\n"
        "    jtc:\r\n      type: joint_trajectory_controller/JointTrajectoryController\r\n  \r\n"
        "other:\r\n  ros__parameters:\r\n    limit: .NAN\r\n    list: [1, 2,   3]\r\n"
        "jtc:\r\n  ros__parameters:\r\n    joints: [joint1, joint2]\r\n    command_interfaces: [effort]\r\n"
        "    state_interfaces: [position, velocity]\r\n    gains:\r\n"
        "      joint1:\r\n        p: 1.0  # hand-tuned\r\n        i_clamp: 1.\r\n        antiwindup: true\r\n"
        "      joint2: {p: 2.0, d: 0.1}\r\n"
    )
    path = tmp_path / "controllers.yaml"
    path.write_bytes(text.encode("utf-8"))
    return path


def test_what_a_dump_would_rewrite_is_kept_byte_for_byte(small):
    before = small.read_bytes().decode("utf-8")
    text, _, _, notes = merge_ros2(small, _source(pidga.paper_robot()), "jtc", "jazzy")
    assert text.startswith("\ufeff") and "\r\n" in text and "\n" not in text.replace("\r\n", "")
    for kept in ("update_rate : 1000", "limit: .NAN", "list: [1, 2,   3]", "\r\n  \r\n", "p: 97.5  # hand-tuned"):
        assert kept in text, kept
    assert "i_clamp: 1." not in text and "antiwindup: true" not in text
    assert any("i_clamp (joint1)" in n and "antiwindup (joint1)" in n for n in notes)
    removed, _ = _changed(before, text)
    assert sorted(r.strip() for r in removed) == sorted(
        ["p: 1.0  # hand-tuned", "i_clamp: 1.", "antiwindup: true", "joint2: {p: 2.0, d: 0.1}"]
    )
    data = yaml.safe_load(text.lstrip("\ufeff"))
    assert data["jtc"]["ros__parameters"]["gains"]["joint2"]["i_clamp_max"] > 0


def _cli_into(path: Path, capsys) -> tuple[int, str]:
    code = main(["export", "--robot", "paper", "--law", "ros2-jtc", "--gains", "97.5,9,13.5,97.5,9,13.5",
                 "--into", str(path), "--name", "jtc"])  # fmt: skip
    return code, capsys.readouterr().err


def test_a_read_only_file_is_refused_and_left_as_it_was(small, capsys):
    before = small.read_bytes()
    os.chmod(small, 0o444)
    code, err = _cli_into(small, capsys)
    assert code == 2 and "is read-only (mode 0444)" in err and err.count("\n") == 1
    assert small.read_bytes() == before and (small.stat().st_mode & 0o777) == 0o444


def test_a_link_stays_a_link_and_the_mode_is_kept(small, tmp_path, capsys):
    os.chmod(small, 0o640)
    link = tmp_path / "link.yaml"
    link.symlink_to(small.name)
    code, err = _cli_into(link, capsys)
    assert code == 0, err
    assert link.is_symlink() and os.readlink(link) == small.name
    assert "p: 97.5" in small.read_text() and (small.stat().st_mode & 0o777) == 0o640


def test_gains_shared_through_an_anchor_are_refused(tmp_path):
    text = (
        "a:\n  ros__parameters:\n    type: joint_trajectory_controller/JointTrajectoryController\n"
        "    joints: [joint1, joint2]\n    command_interfaces: [effort]\n    state_interfaces: [position, velocity]\n"
        "    gains: &shared\n      joint1: {p: 1.0}\n      joint2: {p: 1.0}\n"
        "b:\n  ros__parameters:\n    type: joint_trajectory_controller/JointTrajectoryController\n"
        "    joints: [joint1, joint2]\n    command_interfaces: [position]\n    gains: *shared\n"
    )
    path = tmp_path / "c.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match="through a YAML anchor \\(&shared\\)"):
        merge_ros2(path, _source(pidga.paper_robot()), "a", "jazzy")


@pytest.mark.parametrize(
    ("content", "words"),
    [
        (b"\x00\x01binary", "is a binary file"),
        (b"jtc:\n  ros__parameters:\n    type: JointTrajectoryController\n    joints: [joint1, joint2]\n"
         b"    command_interfaces: [effort]\n    state_interfaces: [position, velocity]\n    gains: [1, 2]\n",
         "gains that are CommentedSeq"),
        (b"jtc:\n  ros__parameters:\n    type: JointTrajectoryController\n    joints: [joint1, joint2]\n"
         b"    command_interfaces: [effort]\n    state_interfaces: [position, velocity]\n    gains:\n      joint1: 5\n",
         "gains.joint1 is int 5, not a mapping"),
        (b"controller_manager:\n  ros__parameters:\n    update_rate: fast\n"
         b"jtc:\n  ros__parameters:\n    type: JointTrajectoryController\n    joints: [joint1, joint2]\n"
         b"    command_interfaces: [effort]\n    state_interfaces: [position, velocity]\n",
         "update_rate is 'fast', not a number"),
        (b"- 1\n- 2\n", "no mapping at its top"),
    ],
)  # fmt: skip
def test_bad_files_are_one_line(tmp_path, capsys, content, words):
    path = tmp_path / "c.yaml"
    path.write_bytes(content)
    code, err = _cli_into(path, capsys)
    assert code == 2 and words in err and err.count("\n") == 1, err
    assert path.read_bytes() == content
