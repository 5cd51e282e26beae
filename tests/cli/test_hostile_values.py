"""Values that used to end in a traceback or need a workaround: one line and exit 2 each, or
simply read."""

from __future__ import annotations

import json

from pidga.cli import glue_negative_values, main


def test_a_negative_value_needs_no_equals_sign(capsys):
    assert glue_negative_values(["simulate", "--gains", "-1,0,2", "--dt", "-1e-3"]) == [
        "simulate",
        "--gains=-1,0,2",
        "--dt=-1e-3",
    ]
    code = main(["simulate", "--q0", "-0.1,0.2", "--duration", "0.2"])
    assert code in (0, 4), capsys.readouterr().err
    capsys.readouterr()


def test_a_model_armature_of_the_wrong_length_is_one_line(tmp_path, capsys):
    scen = tmp_path / "s.toml"
    scen.write_text("[[model]]\narmature = [0.1, 0.2, 0.3]\n")
    code = main(["simulate", "--scenarios", str(scen), "--duration", "0.2"])
    err = capsys.readouterr().err
    assert code == 2 and "has 3 values: give 1 or 2" in err and err.count("\n") == 1, err


def test_a_gain_of_400_digits_is_one_line(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["tune", "--generations", "1", "--population", "4", "--duration", "0.3", "--out", str(out)]) in (0, 4)
    capsys.readouterr()
    doc = json.loads((out / "results.json").read_text())
    doc["best"]["gains"]["kp"][0] = 10**400
    (out / "results.json").write_text(json.dumps(doc))
    code = main(["export", "--results", str(out), "--format", "ros2-jtc"])
    err = capsys.readouterr().err
    assert code == 2 and "are not Kp, Ki, Kd lists of numbers" in err and err.count("\n") == 1, err


def test_a_rosbag_with_broken_metadata_is_one_line(tmp_path, capsys):
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  version: [not, a, number]\n")
    code = main(["identify", "--log", str(bag), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and "cannot read this rosbag2" in err and err.count("\n") == 1, err
