"""pidga's simulation checked in MuJoCo, and the export/verify/import commands end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

import pidga
from pidga.cli import main
from pidga.control.controller import PIDConfig
from pidga.deploy.verify import verify
from pidga.optim.ga import GeneticAlgorithm

pytest.importorskip("mujoco")

PAPER_GA = pidga.Gains.from_vector([97.47, 98.05, 13.46, 98.52, 70.24, 12.15], 2)


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("which", ["pid1", "paper-ga"])
def test_mujoco_agrees_on_the_paper_arm(arm, integrator, which):
    gains = pidga.paper_preset().baseline if which == "pid1" else PAPER_GA
    v = verify(arm, gains, pidga.paper_task(), sim=pidga.SimConfig(integrator=integrator))
    # Euler: two first-order schemes (pidga's staggered start) differ by O(dt); RK4 with the
    # torque held over a step is the same computation in both engines.
    assert v.ok and v.rel_diff < (1e-2 if integrator == "euler" else 1e-9)
    assert v.model_check["mass_matrix"] < 1e-12 and v.model_check["gravity"] < 1e-12
    summary = v.as_dict()
    assert summary["rel_diff"] == v.rel_diff and summary["ok"] is True
    assert abs(summary["engine_ise"] - summary["pidga_ise"]) == pytest.approx(v.rel_diff * summary["pidga_ise"])


@pytest.mark.parametrize("law", ["ros2-jtc", "mjcf-position"])
def test_sampled_and_actuator_laws_agree_exactly_under_rk4(arm, law):
    """RK4 with the torque held over a step is what both engines do: only round-off differs."""
    v = verify(arm, PAPER_GA, pidga.paper_task(), PIDConfig(law=law), pidga.SimConfig(integrator="rk4"))
    assert v.rel_diff < 1e-6
    if law == "mjcf-position":
        assert any("own position actuators, parsed from pidga" in n for n in v.notes)


def test_a_position_actuator_on_a_moving_reference_agrees_to_round_off(ur5):
    """MuJoCo holds ``ctrl`` over an RK4 step and evaluates its position actuator at every
    stage; pidga's ``mjcf-position`` law does the same (it evaluated the target at the stage
    times, and held the torque: 0.78 % off on the UR5's default move, first order in dt)."""
    preset = pidga.robot_preset(ur5)
    law = PIDConfig(law="mjcf-position")
    v = verify(ur5, preset.baseline, preset.task, law, pidga.SimConfig(integrator="rk4"), long_horizon=False)
    assert v.rel_diff < 1e-9


def test_mujoco_agrees_on_a_ur5(ur5):
    preset = pidga.robot_preset(ur5)
    v = verify(ur5, preset.baseline, preset.task, sim=pidga.SimConfig(integrator="rk4"))
    assert v.ok and v.rel_diff < 1e-6 and v.model_check["mass_matrix"] < 1e-12


def test_verify_refuses_what_it_does_not_cover(arm):
    with pytest.raises(pidga.ConfigError, match="gravity"):
        verify(arm, PAPER_GA, pidga.paper_task(), PIDConfig(gravity_feedforward=True))
    with pytest.raises(pidga.ConfigError, match="engine"):
        verify(arm, PAPER_GA, pidga.paper_task(), engine="bullet")


def test_ga_seed_population_is_in_the_first_generation():
    seeds = np.array([[0.25, 0.5], [0.75, 0.125]])
    ga = GeneticAlgorithm(np.zeros(2), np.ones(2), rng=np.random.default_rng(0), initial=seeds)
    np.testing.assert_array_equal(ga.ask()[:2], seeds)
    plain = GeneticAlgorithm(np.zeros(2), np.ones(2), rng=np.random.default_rng(0))
    np.testing.assert_array_equal(
        plain.ask()[2:],
        GeneticAlgorithm(np.zeros(2), np.ones(2), rng=np.random.default_rng(0), initial=seeds).ask()[2:],
    )
    with pytest.raises(pidga.ConfigError, match="outside the bounds"):
        GeneticAlgorithm(np.zeros(2), np.ones(2), initial=[[2.0, 0.0]])


def test_tune_for_ros2_export_and_verify_the_run(tmp_path, capsys):
    out = tmp_path / "run"
    code, _, err = run(
        capsys,
        "tune",
        "--law",
        "ros2-jtc",
        "--distro",
        "humble",
        "--generations",
        "3",
        "--out",
        out,
        "--export",
        "ros2-jtc,ros2-pid",
        "--quiet",
    )
    assert code == 0, err
    data = json.loads((out / "results.json").read_text())
    assert data["controller"]["law"] == "ros2-jtc" and data["controller"]["distro"] == "humble"
    assert data["limits"]["effort"] == [1000.0, 1000.0]
    jtc = yaml.safe_load((out / "joint_trajectory_controller.yaml").read_text())
    gains = jtc["joint_trajectory_controller"]["ros__parameters"]["gains"]
    assert gains["joint1"]["p"] == data["best"]["gains"]["kp"][0] and "i_clamp" in gains["joint1"]
    # export from the run: its law is known, so another distro is refused and the same one written
    code, _, err = run(capsys, "export", "--results", out, "--format", "ros2-jtc", "--distro", "jazzy")
    assert code == 2 and "humble" in err and len(err.strip().splitlines()) == 1
    code, text, _ = run(capsys, "export", "--results", out, "--format", "ros2-pid")
    assert code == 0 and "dof_names" in text
    code, _, err = run(capsys, "export", "--results", out, "--format", "ros2-jtc", "--robot", "ur5")
    assert code == 2 and "--robot" in err
    # verify the run in MuJoCo: its law and task are taken from results.json
    code, text, _ = run(capsys, "verify", "--results", out, "--json")
    report = json.loads(text)
    assert code == 0 and report["ok"] and report["law"] == "ros2-jtc"
    assert report["pidga_ise"] == pytest.approx(data["best"]["metrics"]["ise"], rel=1e-9)
    code, text, _ = run(capsys, "verify", "--results", out, "--tolerance", "0")
    assert code == 1 and "FAIL" in text


def test_default_run_exports_to_jazzy_and_verifies(tmp_path, capsys):
    out = tmp_path / "d"
    assert run(capsys, "tune", "--out", out, "--generations", "2", "--quiet")[0] == 0
    code, text, err = run(capsys, "export", "--results", out, "--format", "ros2-jtc", "--distro", "jazzy")
    assert code == 0, err
    params = yaml.safe_load(text)["joint_trajectory_controller"]["ros__parameters"]
    assert sorted(params["gains"]) == ["joint1", "joint2"] == params["joints"]
    code, text, _ = run(capsys, "verify", "--engine", "mujoco", "--json")
    report = json.loads(text)
    assert code == 0 and report["ok"] and report["rel_diff"] < 0.005
    assert {"pidga_ise", "engine_ise", "rel_diff", "ok"} <= set(report)


def test_baseline_from_a_file_is_the_baseline_and_the_warm_start(tmp_path, capsys):
    path = tmp_path / "mine.yaml"
    path.write_text(
        "c:\n  ros__parameters:\n    gains:\n      joint1: {p: 60, i: 20, d: 10}\n      joint2: {p: 50, i: 10, d: 8}\n"
    )
    code, out, err = run(
        capsys, "tune", "--baseline-from", path, "--seed-population", "--generations", "1", "--json", "--seed", "3"
    )
    assert code == 0, err
    assert "warm start" in err
    data = json.loads(out)
    base = data["baselines"][0]
    assert base["label"] == "from mine.yaml" and base["gains"]["kp"] == [60.0, 50.0]
    assert data["best"]["fitness"] <= base["fitness"]  # the seed was in the evaluated generation
    code, _, err = run(capsys, "tune", "--baseline-from", path, "--seed-population", "--bounds", "kp=0:40")
    assert code == 2 and "joint joint1 kp = 60" in err


def test_verify_cli_bad_input_is_one_line(capsys):
    code, _, err = run(capsys, "verify", "--gains", "1,2,3")
    assert code == 2 and "needs 6 values" in err and len(err.strip().splitlines()) == 1
    code, _, err = run(capsys, "verify", "--tolerance", "-1")
    assert code == 2 and "--tolerance" in err


def _short_ros2_run(tmp_path, capsys):
    """A two-generation ros2-jtc tune of the paper's arm with its JTC export, in ``tmp_path/run``."""
    from pidga.cli import main

    out = tmp_path / "run"
    code = main(["tune", "--law", "ros2-jtc", "--generations", "2", "--population", "4", "--workers", "0",
                 "--out", str(out), "--export", "ros2-jtc"])  # fmt: skip
    assert code == 0
    capsys.readouterr()
    return out


def test_verify_of_a_deployed_file_reports_a_hand_edit(tmp_path, capsys):
    import re

    from pidga.cli import main

    out = _short_ros2_run(tmp_path, capsys)
    deployed = out / "joint_trajectory_controller.yaml"
    check = ["verify", "--results", str(out), "--gains-from", str(deployed), "--min-phase-margin", "0",
             "--min-gain-margin", "0", "--integrator", "rk4"]  # fmt: skip
    assert main(check) == 0
    text = capsys.readouterr().out
    assert "PASS" in text and "tolerance 0.1 %" in text  # RK4's default tolerance
    deployed.write_text(re.sub(r"(\n        p: )[0-9.e+-]+", r"\g<1>55.5", deployed.read_text(), count=1))
    assert main(check) == 1
    text = capsys.readouterr().out
    assert re.search(r"FAIL: the deployed joint1 kp is 55.5, the run's [0-9.]+ \([+-][0-9.]+ %\)", text)


def test_a_joint_past_its_limits_in_the_engine_fails(tmp_path):
    """The paper's arm with joint2's range cut to end just past its target (pi): PID1's
    overshoot carries it past 3.2 rad, which on a robot is a hit on the stop."""
    import math

    text = pidga.paper_robot().urdf_xml.replace('upper="6.283185307179586" effort="1000"', 'upper="3.2" effort="1000"')
    path = tmp_path / "short_range.urdf"
    path.write_text(text)
    robot = pidga.load_robot(path)
    assert math.isclose(robot.upper[1], 3.2)
    gains = pidga.Gains.from_vector([30.0, 20.0, 12.0, 32.0, 30.0, 22.0], 2)  # PID1
    v = verify(robot, gains, pidga.paper_task(), sim=pidga.SimConfig(integrator="rk4"))
    assert v.agree and not v.ok
    assert any(f.startswith("joint2 leaves its limits [-6.283, 3.2] in mujoco") for f in v.failures)
    assert v.as_dict()["outside_limits"] == list(v.outside)


def test_verify_of_a_robust_run_checks_every_scenario(tmp_path, capsys):
    import json

    from pidga.cli import main

    out = tmp_path / "robust"
    code = main(["tune", "--robot", "ur5", "--mass-scale", "0.9:1.1", "--samples", "2", "--moves", "1",
                 "--generations", "2", "--population", "4", "--duration", "1.0", "--workers", "0",
                 "--out", str(out)])  # fmt: skip
    assert code in (0, 4)
    capsys.readouterr()
    code = main(["verify", "--results", str(out), "--integrator", "rk4", "--json", "--min-phase-margin", "0",
                 "--min-gain-margin", "0"])  # fmt: skip
    data = json.loads(capsys.readouterr().out)
    # 2 tasks (nominal, 1 move) x 3 models (nominal, 2 variants), the first checked above.
    assert len(data["scenarios"]) == 5 and all("ISE differs by 0.000 %" in s for s in data["scenarios"])
    assert any("model 2 (mass" in s for s in data["scenarios"])
    assert code == (0 if data["ok"] else 1)


@pytest.mark.parametrize("controller", [PIDConfig(), PIDConfig(derivative_filter=0.01)], ids=["plain", "filtered"])
def test_the_continuous_law_that_was_tuned_runs_at_every_rk4_stage_in_mujoco(arm, controller):
    """Under RK4 the paper's law is continuous: MuJoCo runs it at every stage of its own RK4
    (mjcb_control), the integral and filter as actuator activations, so the run checked is the
    run tuned, not a once-per-step sample of it."""
    v = verify(arm, PAPER_GA, pidga.paper_task(), controller, pidga.SimConfig(integrator="rk4"), long_horizon=False)
    tuned = pidga.simulate(arm, PAPER_GA, pidga.paper_task(), controller, pidga.SimConfig(integrator="rk4"))
    assert v.pidga["ise_total"] == pytest.approx(float(tuned.ise[0]), rel=1e-15)  # pidga's side: the tuned run
    assert v.rel_diff < 1e-12
    assert any("every stage of MuJoCo's RK4" in n for n in v.notes)
    assert not any("sampled once per step" in n for n in v.notes)


def test_verify_of_a_deployed_file_checks_its_clamps_too(tmp_path, capsys):
    import re

    from pidga.cli import main

    out = _short_ros2_run(tmp_path, capsys)
    deployed = out / "joint_trajectory_controller.yaml"
    text = deployed.read_text()
    text = re.sub(r"i_clamp_max: [0-9.e+]+", "i_clamp_max: 0.0", text, count=1)  # the integral off
    text = text.replace('        antiwindup_strategy: "conditional_integration"\n', "", 1)
    deployed.write_text(text)
    check = ["verify", "--results", str(out), "--gains-from", str(deployed), "--min-phase-margin", "0",
             "--min-gain-margin", "0"]  # fmt: skip
    assert main(check) == 1
    report = capsys.readouterr().out
    assert "FAIL: joint_trajectory_controller: joint1's i_clamp_max is 0.0, the run's 1000.0" in report
    assert "FAIL: joint_trajectory_controller: joint1 has no antiwindup_strategy" in report


def test_verify_runs_a_deployed_mjcf_files_own_actuators(tmp_path, arm, capsys):
    """Under the position law MuJoCo runs the deployed file's actuators as written: a force
    range tightened by hand in the file changes MuJoCo's run, and verify sees it."""
    from pidga.cli import main
    from pidga.deploy.export import export_gains, gain_set

    gains = pidga.Gains.from_vector([97.47, 0.0, 13.46, 98.52, 0.0, 12.15], 2)
    text, _ = export_gains("mjcf", gain_set(arm, gains, PIDConfig(law="mjcf-position")))
    deployed = tmp_path / "pidga_actuators.xml"
    deployed.write_text(text)
    check = ["verify", "--law", "mjcf-position", "--gains-from", str(deployed), "--integrator", "rk4",
             "--min-phase-margin", "0", "--min-gain-margin", "0"]  # fmt: skip
    assert main(check) == 0
    assert "parsed from the deployed MJCF file" in capsys.readouterr().out
    deployed.write_text(text.replace('forcerange="-1000.0 1000.0"', 'forcerange="-20.0 20.0"'))
    assert main(check) == 1
    assert "FAIL: ISE differs by" in capsys.readouterr().out


def test_a_half_uninstalled_mujoco_gives_the_install_hint(tmp_path):
    import subprocess
    import sys

    fake = tmp_path / "mujoco"
    fake.mkdir()
    (fake / "__init__.py").write_text("")  # what is left after a broken uninstall
    code = "from pidga.deploy.mjcf import import_mujoco\nimport_mujoco()"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={**__import__('os').environ,
                          "PYTHONPATH": str(tmp_path)}, timeout=120)  # fmt: skip
    assert done.returncode != 0 and "is incomplete (no MjSpec" in done.stderr and "pip install mujoco" in done.stderr
    assert "AttributeError" not in done.stderr
