"""An identified robot's folder, edited by hand or by something else: every field checked, one
line naming it; applied only to the robot it was identified for."""

from __future__ import annotations

import json
import shutil

import pytest

from pidga.cli import main
from pidga.deploy.standin import StandIn
from pidga.tuning.presets import PAPER_URDF
from tests.ident.standins import Case, make_log

pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    from pidga.ident.log import write_csv

    tmp = tmp_path_factory.mktemp("identified")
    case = Case("paper", str(PAPER_URDF), StandIn((0.05, 0.02), (0.5, 0.2), (0.0, 0.0)), "multisine", seconds=8.0)
    _, _, log = make_log(case)
    write_csv(log, tmp / "log.csv")
    out = tmp / "arm"
    assert main(["identify", "--robot", str(PAPER_URDF), "--log", str(tmp / "log.csv"), "--out", str(out)]) == 0
    return out


def _edited(folder, tmp_path, edit):
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    doc = json.loads((copy / "identified.json").read_text())
    edit(doc)
    (copy / "identified.json").write_text(json.dumps(doc))
    return copy


def _armature(doc):
    return doc["parameters"]["armature"]


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (lambda d: d.__setitem__("parameters", [1, 2]), "'parameters' must be a table"),
        (lambda d: d.__setitem__("parameters", None), "'parameters' must be a table"),
        (lambda d: d["parameters"].__setitem__("armature", [0.1, 0.2]), "'parameters.armature' must map"),
        (lambda d: _armature(d)["joint1"].__setitem__("value", 10**400), "joint1.value' must be a finite number"),
        (lambda d: _armature(d)["joint1"].__setitem__("value", -0.1), "joint1.value' must be >= 0"),
        (lambda d: _armature(d)["joint1"].__setitem__("std", "big"), "joint1.std' must be a number >= 0 or null"),
        (lambda d: _armature(d)["joint1"].__setitem__("std", -1), "joint1.std' must be a number >= 0 or null"),
        (lambda d: _armature(d).__setitem__("elbow", {"value": 0.1}), "names elbow, which is not one of"),
        (lambda d: d["robot"].__setitem__("joints", 7), "'robot.joints' must be a list"),
        (lambda d: d["robot"].__setitem__("package_dirs", 5), "'robot.package_dirs' must be a list"),
    ],
)
def test_a_hand_edited_folder_is_one_line(folder, tmp_path, capsys, edit, words):
    copy = _edited(folder, tmp_path, edit)
    for argv in (["simulate", "--robot", str(copy), "--duration", "0.1"],
                 ["tune", "--robot", str(PAPER_URDF), "--scenarios-from", str(copy), "--generations", "1",
                  "--population", "4", "--out", str(tmp_path / "run")]):  # fmt: skip
        code = main(argv)
        err = capsys.readouterr().err
        assert code == 2 and words in err and err.count("pidga: error:") == 1, (argv[0], err)


def test_scenarios_from_another_robot_are_refused(folder, tmp_path, capsys):
    code = main(["tune", "--robot", "ur5", "--scenarios-from", str(folder), "--generations", "1", "--population", "4",
                 "--out", str(tmp_path / "run")])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "was identified for the joints joint1, joint2" in err, err


def test_a_number_of_5000_digits_is_one_line(folder, tmp_path, capsys):
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    text = (copy / "identified.json").read_text()
    doc = json.loads(text)
    value = json.dumps(doc["parameters"]["armature"]["joint1"]["value"])
    (copy / "identified.json").write_text(text.replace(value, "1" * 5000, 1))
    code = main(["simulate", "--robot", str(copy), "--duration", "0.1"])
    err = capsys.readouterr().err
    assert code == 2 and "cannot be read (ValueError" in err and err.count("\n") == 1, err
