"""MJCF files checked as URDFs are: physics no arm has, shapes that are no arm, and
``<include>``s resolved the same way for Pinocchio (tuning) and MuJoCo (verify), inside the
model's folder only. Each refusal is one line naming the file and what is wrong, exit 2."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

import pidga
from pidga.cli import main

ARM = (Path(__file__).parent / "data" / "menagerie_style_arm.xml").read_text()


def _cli(path: Path, capsys) -> tuple[int, str]:
    code = main(["simulate", "--robot", str(path), "--duration", "0.2"])
    return code, capsys.readouterr().err


@pytest.mark.parametrize(
    ("old", "new", "words"),
    [
        ('mass="2.0"', 'mass="0"', 'mass="0" (must be finite and > 0)'),
        ('mass="2.0"', 'mass="-1"', 'mass="-1" (must be finite and > 0)'),
        ('armature="0.02"', 'armature="nan"', 'armature="nan"'),
        ('damping="0.2"', 'damping="-1"', 'damping="-1"'),
        ('damping="1"', 'damping="1" frictionloss="nan"', 'frictionloss="nan"'),
        ('<joint name="joint2"/>', '<joint name=""/>', "a joint with an empty name"),
    ],
)
def test_physics_no_arm_has_is_one_line(tmp_path, capsys, old, new, words):
    path = tmp_path / "arm.xml"
    path.write_text(ARM.replace(old, new, 1))
    code, err = _cli(path, capsys)
    assert code == 2 and words in err and err.count("pidga: error:") == 1, err


def test_an_empty_mujoco_is_one_line(tmp_path, capsys):
    path = tmp_path / "empty.xml"
    path.write_text("<mujoco/>")
    code, err = _cli(path, capsys)
    assert code == 2 and "has no <worldbody>" in err and err.count("\n") == 1, err


def test_a_doctype_does_not_make_it_a_urdf(tmp_path):
    path = tmp_path / "arm.xml"
    path.write_text("<!DOCTYPE mujoco>\n" + ARM)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = pidga.load_robot(str(path))
    assert robot.mjcf_xml and robot.joint_names == ("joint1", "joint2", "joint3")


def test_too_many_joints_or_defaults_too_deep_are_refused(tmp_path, capsys):
    bodies = "".join(f'<body name="b{k}"><joint name="j{k}"/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>'
                     for k in range(500)) + "</body>" * 500  # fmt: skip
    path = tmp_path / "many.xml"
    path.write_text(f"<mujoco><worldbody>{bodies}</worldbody></mujoco>")
    code, err = _cli(path, capsys)
    assert code == 2 and "has 500 joints" in err
    nested = "<default>" * 5000 + "</default>" * 5000
    path.write_text(f"<mujoco>{nested}<worldbody/></mujoco>")
    code, err = _cli(path, capsys)
    assert code == 2 and "nests <default> classes deeper than" in err


def _split(folder: Path, include: str) -> Path:
    """The arm with its wrist body in another file, included."""
    start = ARM.index('          <body name="link3"')
    end = ARM.index("          </body>", start) + len("          </body>\n")
    (folder / "wrist.xml").write_text("<mujoco>\n" + ARM[start:end] + "</mujoco>\n")
    path = folder / "arm.xml"
    path.write_text(ARM[:start] + f'          <include file="{include}"/>\n' + ARM[end:])
    return path


def test_an_include_inside_the_folder_is_read_as_mujoco_reads_it(tmp_path):
    path = _split(tmp_path, "wrist.xml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = pidga.load_robot(str(path))
        whole = pidga.load_robot(str(Path(__file__).parent / "data" / "menagerie_style_arm.xml"))
    assert robot.joint_names == whole.joint_names  # the wrist's joint is there, as in MuJoCo
    import numpy as np

    np.testing.assert_allclose(robot.mass_matrix(whole.home), whole.mass_matrix(whole.home), rtol=1e-12)
    mujoco = pytest.importorskip("mujoco")
    model = mujoco.MjModel.from_xml_path(str(path))
    assert model.njnt == robot.n


@pytest.mark.parametrize("where", ["../outside/wrist.xml", "ABSOLUTE"])
def test_an_include_outside_the_folder_is_refused(tmp_path, capsys, where):
    inside = tmp_path / "model"
    inside.mkdir()
    outside = tmp_path / "outside"
    outside.mkdir()
    _split(outside, "wrist.xml")
    name = str(outside / "wrist.xml") if where == "ABSOLUTE" else where
    path = _split(inside, name)
    code, err = _cli(path, capsys)
    assert code == 2 and "outside the model's folder" in err and err.count("\n") == 1, err


def test_permission_errors_are_one_line(tmp_path, capsys):
    import os

    if os.geteuid() == 0:
        # root reads anything: a folder that is a file stands in for a path the user cannot use
        blocker = tmp_path / "file"
        blocker.write_text("x")
        code = main(["excite", "--robot", "paper", "--out", str(blocker / "x.csv"), "--evaluations", "10"])
    else:
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        code = main(["excite", "--robot", "paper", "--out", str(locked / "x.csv"), "--evaluations", "10"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("pidga: error:") and "Traceback" not in err, err
    # Whatever command meets a path it may not use, the error is one line naming it.
    import argparse

    from pidga.cli import export

    def denied(args: argparse.Namespace) -> int:
        raise PermissionError(13, "Permission denied", "/somewhere/controllers.yaml")

    parser_func = export.run
    export.run = denied
    try:
        from pidga import cli

        for command in ("export",):
            code = cli.main([command, "--format", "ros2-jtc", "--gains", "1,0,1,1,0,1"])
    finally:
        export.run = parser_func
    err = capsys.readouterr().err
    assert code == 2 and err == "pidga: error: Permission denied: /somewhere/controllers.yaml\n", err


def test_excite_keeps_an_existing_yaml_and_refuses_a_huge_trajectory(tmp_path, capsys):
    (tmp_path / "x.yaml").write_text("mine\n")
    code = main(["excite", "--robot", "paper", "--out", str(tmp_path / "x.csv"), "--evaluations", "10"])
    err = capsys.readouterr().err
    assert code == 2 and "x.yaml exists" in err and (tmp_path / "x.yaml").read_text() == "mine\n"
    code = main(["excite", "--robot", "paper", "--out", str(tmp_path / "y.csv"), "--period", "1e9"])
    err = capsys.readouterr().err
    assert code == 2 and "samples, more than" in err
