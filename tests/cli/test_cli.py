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
        (["--control-period", "0.0015"], "--control-period: 0.0015 s is not a whole multiple"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, argv, needle):
    code, out, err = run(capsys, "simulate", *argv)
    assert code == 2
    assert needle in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_tune_json_has_the_documented_fields(capsys):
    code, out, _ = run(capsys, "tune", "--generations", "3", "--json")
    assert code == 0
    data = json.loads(out)
    best = data["best"]
    assert set(best["gains"]) == {"kp", "ki", "kd"} and len(best["gains"]["kp"]) == 2
    assert isinstance(best["fitness"], float)
    assert data["generations"] == 3 and data["evaluations"] == 20 + 2 * 18
    assert isinstance(data["converged"], bool)
    assert len(data["history"]["best"]) == 3
    assert data["baselines"][0]["label"] == "PID1"
    assert data["config"]["population"] == "20" and data["versions"]["pin"]


def test_tune_config_file_and_out_dir(tmp_path, capsys):
    cfg = tmp_path / "run.toml"
    cfg.write_text('population = 8\ngenerations = 2\nseed = 5\nbounds = "kp=0:50"\nquiet = true\n')
    out = tmp_path / "out"
    code, text, _ = run(capsys, "tune", "--config", str(cfg), "--out", str(out), "--generations", "3")
    assert code == 0
    data = json.loads((out / "results.json").read_text())
    assert data["generations"] == 3  # the command line wins over the file
    assert data["evaluations"] == 8 + 2 * 6
    assert max(data["best"]["gains"]["kp"]) <= 50
    for name in ("joint_angles.png", "errors.png", "torques.png", "convergence.png"):
        assert (out / name).stat().st_size > 10_000
    assert not list(out.glob(".*.tmp"))


@pytest.mark.parametrize(
    "content,needle",
    [
        ("populaton = 8\n", "key 'populaton': unknown"),
        ("population = 'many'\n", "--population: 'many' is not a whole number"),
        ("selection = 'best'\n", "must be one of tournament, rank, roulette"),
        ("bounds = '5:1'\n", "low 5 > high 1"),
        ("quiet = 3\n", "must be true or false"),
        ("population = [\n", "is not valid TOML"),
    ],
)
def test_tune_bad_config_files(tmp_path, capsys, content, needle):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(content)
    code, _, err = run(capsys, "tune", "--config", str(cfg))
    assert code == 2 and needle in err and err.count("\n") == 1


def test_tune_ur5_prints_table(capsys):
    code, out, _ = run(capsys, "tune", "--robot", "ur5", "--generations", "2", "--population", "6", "--duration", "1")
    assert code == 0
    assert "tuned gains" in out and "default" in out and "shoulder_pan_joint" in out


def test_reproduce_writes_table_and_figures(tmp_path, capsys):
    code, out, _ = run(capsys, "reproduce", "--generations", "4", "--out", str(tmp_path), "--quiet")
    assert code == 0
    table = (tmp_path / "table.txt").read_text()
    assert "PID1" in table and "paper GA" in table and "pidga" in table
    assert "ISE: PID1 1.59" in table
    for name in ("joint_angles.png", "errors.png", "torques.png", "convergence.png", "results.json"):
        assert (tmp_path / name).exists()


def test_threads_and_workers_options(capsys, tmp_path):
    code, out, _ = run(capsys, "simulate", "--threads", "2", "--json")
    assert code == 0 and json.loads(out)["ise"] == pytest.approx(1.5917, abs=1e-4)
    code, _, err = run(capsys, "simulate", "--threads", "0")
    assert code == 2 and "--threads" in err
    serial = tmp_path / "serial"
    code, _, _ = run(capsys, "tune", "--generations", "3", "--workers", "0", "--quiet", "--out", str(serial))
    assert code == 0
    cfg = tmp_path / "run.toml"
    cfg.write_text('threads = 1\nworkers = "0"\ngenerations = 3\n')
    code, out, _ = run(capsys, "tune", "--config", str(cfg), "--json")
    assert code == 0
    data = json.loads(out)
    assert data["config"]["threads"] == "1" and data["config"]["workers"] == "0"
    assert data["best"]["vector"] == json.loads((serial / "results.json").read_text())["best"]["vector"]


@pytest.mark.parametrize(
    "extra", [("--payload", "0:2", "--samples", "2"), ("--moves", "1"), ()], ids=["payload", "moves", "nominal"]
)
def test_simulate_json_is_exactly_one_document(capsys, extra):
    """With scenarios too, stdout holds one JSON document (the table was a second one)."""
    code, out, _ = run(capsys, "simulate", "--robot", "ur5", "--duration", "0.5", "--json", *extra)
    assert code in (0, 4)
    data = json.loads(out)  # raises on "Extra data"
    if extra:
        assert data["scenarios"] is not None
    else:
        assert data["scenarios"] is None


def test_export_refuses_to_overwrite_a_file_without_force(capsys, tmp_path):
    target = tmp_path / "mine.yaml"
    target.write_text("# the user's own file\n")
    gains = "97.5,98,13.5,98.5,70.2,12.2"
    code, _, err = run(capsys, "export", "--format", "ros2-jtc", "--law", "ros2-jtc", "--gains", gains,
                       "--out", str(target))  # fmt: skip
    assert code == 2 and "exists: pass --force" in err and err.count("\n") == 1
    assert target.read_text() == "# the user's own file\n"
    code, out, _ = run(capsys, "export", "--format", "ros2-jtc", "--law", "ros2-jtc", "--gains", gains,
                       "--out", str(target), "--force")  # fmt: skip
    assert code == 0 and "joint_trajectory_controller:" in target.read_text()


def test_widen_bounds_with_per_joint_bounds_widens_each_bound_once():
    """A JOINT.TERM bound given and hit is widened in place, not given twice (the re-run then
    failed with "'joint1.kp' is given twice" after the first stage), with short numbers."""
    import argparse

    import numpy as np

    from pidga.cli.options import parse_bounds
    from pidga.cli.tune import widened_bounds

    preset = __import__("pidga").paper_preset()
    robot = preset.robot
    lower, upper = np.zeros((2, 3)), np.full((2, 3), 100.0)
    upper[0, 0], upper[1, 2] = 5.0, 1.0 / 0.7  # joint1.kp 0:5, joint2.kd 0:1.42857...
    config = argparse.Namespace(lower=lower, upper=upper)
    problem = argparse.Namespace(preset=preset)
    x = np.array([5.0, 50.0, 50.0, 50.0, 50.0, 1.0 / 0.7])  # both on their upper bound
    args = argparse.Namespace(bounds="joint1.kp=0:5,joint2.kd=0:1.4285714285714286")
    text = widened_bounds(args, problem, config, x)
    assert text.count("joint1.kp=") == 1 and "joint1.kp=0:20" in text
    assert "joint2.kd=0:5.71429" in text  # six significant digits
    lo, hi = parse_bounds(text, robot.n, joint_names=robot.joint_names)  # the re-run's parse
    assert hi[0, 0] == 20.0


def test_max_generations_is_the_same_option_as_generations(capsys, tmp_path):
    """One name for one setting: the library's ``GAConfig(max_generations=)`` is also
    ``--max-generations`` on the command line (``--generations`` stays)."""
    code = main(["tune", "--generations", "2", "--population", "4", "--json", "--workers", "0"])
    first = json.loads(capsys.readouterr().out)
    code2 = main(["tune", "--max-generations", "2", "--population", "4", "--json", "--workers", "0"])
    second = json.loads(capsys.readouterr().out)
    assert code == code2 == 0 and first["generations"] == second["generations"] == 2
    assert first["best"] == second["best"]
