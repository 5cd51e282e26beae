from __future__ import annotations

import json

import pytest

from pidga.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_simulate_default_is_the_paper_with_pid1(capsys):
    code, out, _ = run(capsys, "simulate", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["ise"] == pytest.approx(1.59, abs=0.01)
    assert data["diverged"] is False
    assert set(data["metrics"]) == {"joint1", "joint2"}
    assert data["gains"]["kp"] == [30.0, 32.0]
    assert data["task"]["q0"] == pytest.approx([3.14159265, 1.57079633])


def test_simulate_paper_ga_gains_table(capsys):
    code, out, _ = run(capsys, "simulate", "--gains", "97.47,98.05,13.46,98.52,70.24,12.15")
    assert code == 0
    assert "total ISE 0.42" in out


def test_simulate_ur5_runs_as_is(capsys):
    code, out, _ = run(capsys, "simulate", "--robot", "ur5", "--duration", "1", "--json")
    assert code == 0
    data = json.loads(out)
    assert len(data["metrics"]) == 6 and data["diverged"] is False


def test_simulate_q0_with_pi_expressions(capsys):
    code, out, _ = run(capsys, "simulate", "--q0", "pi, pi/2", "--target", "pi/2 pi", "--json", "--integrator", "rk4")
    assert code == 0 and json.loads(out)["ise"] == pytest.approx(1.5929, abs=1e-3)


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["--gains", "1,2,3"], "--gains: needs 6 values"),
        (["--gains", "1,2,x,4,5,6"], "--gains: 'x' is not a number"),
        (["--dt", "0"], "--dt: must be > 0"),
        (["--dt", "10"], "longer than the duration"),
        (["--q0", "1"], "--q0: needs 2 values"),
        (["--target", "0,9"], "outside its limits"),
        (["--robot", "no_such_robot"], "not an example-robot-data robot"),
        (["--robot", "missing.urdf"], "missing.urdf: no such file"),
        (["--robot", "ur5", "--joints", "elbow_joint,bogus"], "joint 'bogus'"),
        (["--control-period", "0.0015"], "control_period"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, argv, needle):
    code, out, err = run(capsys, "simulate", *argv)
    assert code == 2
    assert needle in err
    assert err.count("\n") == 1 and "Traceback" not in err
