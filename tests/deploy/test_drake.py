"""The exported Drake file on the real ``drake`` package: a MultibodyPlant of the paper's arm and
of the UR5 runs the task with the file's controller, and its ISE is pidga's (RK4).

pydrake has no RK4 integrator: Drake integrates the plant and its continuous PidController with
its fifth-order Runge-Kutta in fixed steps of pidga's step (the reference evaluated at every
stage), pidga with RK4; both are far more accurate than the tolerance at 1 ms. The errors are
sampled once a step and integrated by the trapezoidal rule, as pidga's ISE is.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import pidga
from pidga.deploy.export import export_gains, gain_set
from pidga.sim.task import default_task

pydrake = pytest.importorskip("pydrake", reason="the drake package (a test extra) is not installed here")

from pydrake.multibody.parsing import Parser  # noqa: E402
from pydrake.multibody.plant import MultibodyPlant  # noqa: E402

from pidga.deploy.drake_run import plant_urdf, run_exported  # noqa: E402

NO_WINDUP = pidga.PIDConfig(anti_windup=False)


def _reversed_actuators(robot) -> str:
    """The robot's URDF for Drake with its transmissions declared in the reverse joint order."""
    root = ET.fromstring(plant_urdf(robot))
    for old in root.findall("transmission"):
        root.remove(old)
    for name in reversed(robot.joint_names):
        t = ET.SubElement(root, "transmission", name=f"t_{name}")
        ET.SubElement(t, "type").text = "transmission_interface/SimpleTransmission"
        ET.SubElement(ET.SubElement(t, "joint", name=name), "hardwareInterface").text = "EffortJointInterface"
        a = ET.SubElement(t, "actuator", name=f"m_{name}")
        ET.SubElement(a, "mechanicalReduction").text = "1"
    return ET.tostring(root, encoding="unicode")


def drake_ise(robot, gains, task, dt, reverse=False):
    text, _ = export_gains("drake", gain_set(robot, gains, NO_WINDUP))
    run = run_exported(robot, text, task, dt, urdf=_reversed_actuators(robot) if reverse else None)
    return np.asarray(run.integrals["ise"])[0], robot.n


@pytest.mark.parametrize("name", ["paper", "ur5"])
def test_the_exported_controller_on_a_drake_plant_gives_pidgas_ise(name, arm, ur5):
    robot = arm if name == "paper" else ur5
    if name == "paper":
        gains = pidga.Gains.from_vector([97.47, 98.05, 13.46, 98.52, 70.24, 12.15], 2)
        task, dt = pidga.paper_task(), 1e-3
    else:
        gains = pidga.robot_preset(ur5).baseline
        task, dt = default_task(ur5, duration=1.5), 1e-3  # a moving reference
    mine = pidga.simulate(robot, gains, task, NO_WINDUP, pidga.SimConfig(dt=dt, integrator="rk4"))
    ise = np.asarray(mine.integrals["ise"])[0]
    theirs, actuated = drake_ise(robot, gains, task, dt)
    assert actuated == robot.n
    np.testing.assert_allclose(theirs.sum(), ise.sum(), rtol=1e-6)
    np.testing.assert_allclose(theirs, ise, rtol=1e-5, atol=1e-12)


def test_actuators_in_another_order_do_not_matter(ur5):
    gains = pidga.robot_preset(ur5).baseline
    task = default_task(ur5, duration=1.0)
    forward, _ = drake_ise(ur5, gains, task, 1e-3)
    backward, _ = drake_ise(ur5, gains, task, 1e-3, reverse=True)
    np.testing.assert_allclose(backward, forward, rtol=1e-9)


def test_anti_windup_gains_are_refused_unless_forced(arm):
    gains = pidga.Gains.from_vector([97.47, 98.05, 13.46, 98.52, 70.24, 12.15], 2)
    with pytest.raises(pidga.ConfigError, match="no anti-windup.*--force"):
        export_gains("drake", gain_set(arm, gains, pidga.PIDConfig()))
    _, notes = export_gains("drake", gain_set(arm, gains, pidga.PIDConfig()), force=True)
    assert any("anti-windup" in n for n in notes)


def test_a_plant_without_the_actuators_is_refused_in_one_line(arm):
    gains = pidga.Gains.from_vector([97.47, 98.05, 13.46, 98.52, 70.24, 12.15], 2)
    text, _ = export_gains("drake", gain_set(arm, gains, NO_WINDUP))
    file: dict = {}
    exec(compile(text, "drake_pid.py", "exec"), file)
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(plant_urdf(arm), "urdf")
    file["weld_base"](plant)
    plant.Finalize()
    with pytest.raises(ValueError, match=r"no actuator for \['joint1', 'joint2'\]: call add_actuators"):
        file["make_pid_controller"](plant)


def test_euler_differs_from_drake_to_first_order(arm):
    """pidga's semi-implicit Euler against Drake's accurate run: the ISE difference halves with
    the step (0.32 % at 1 ms on the paper's arm, 0.16 % at 0.5 ms)."""
    gains = pidga.Gains.from_vector([97.47, 98.05, 13.46, 98.52, 70.24, 12.15], 2)
    task = pidga.paper_task()
    reference, _ = drake_ise(arm, gains, task, 1e-3)
    gaps = []
    for dt in (1e-3, 5e-4):
        mine = pidga.simulate(arm, gains, task, NO_WINDUP, pidga.SimConfig(dt=dt, integrator="euler"))
        gaps.append(abs(float(np.sum(mine.integrals["ise"])) - reference.sum()) / reference.sum())
    assert 1e-3 < gaps[0] < 1e-2
    assert 1.7 < gaps[0] / gaps[1] < 2.3


def test_verify_runs_the_exported_drake_file(tmp_path, capsys):
    import re

    from pidga.cli import main

    out = tmp_path / "run"
    code = main(["tune", "--no-anti-windup", "--generations", "2", "--population", "4", "--workers", "0",
                 "--out", str(out), "--export", "drake"])  # fmt: skip
    assert code == 0
    capsys.readouterr()
    deployed = out / "drake_pid.py"
    check = ["verify", "--results", str(out), "--engine", "drake", "--gains-from", str(deployed),
             "--integrator", "rk4", "--min-phase-margin", "0", "--min-gain-margin", "0"]  # fmt: skip
    assert main(check) == 0
    text = capsys.readouterr().out
    assert "Drake runs the exported file" in text and "PASS: ISE differs by 0.000 % (tolerance 0.1 %)" in text
    # One gain changed by hand: the file still runs, and the difference is said.
    deployed.write_text(re.sub(r"KP = np.array\(\[[0-9.e+-]+", "KP = np.array([55.5", deployed.read_text()))
    assert main(check) == 1
    assert re.search(r"FAIL: the deployed joint1 kp is 55.5, the run's", capsys.readouterr().out)


@pytest.fixture(scope="module")
def panda():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return pidga.load_robot("panda")


@pytest.mark.parametrize("name", ["panda", "mjcf"])
def test_the_exported_file_runs_on_the_users_own_urdf_with_its_locked_joints_welded(name, panda):
    """erd's Panda: its fingers are locked by pidga (finger1 at 0.001 m) and coupled by a
    ``<mimic>``, which Drake parses as a constraint a continuous plant refuses; the file's
    ``weld_locked`` welds them where pidga held them, and the run is pidga's under RK4. The same
    for an MJCF arm (pidga's URDF reading of it)."""
    if name == "panda":
        robot = panda
        assert robot.locked and "mimic" in plant_urdf(robot)
    else:
        robot = pidga.load_robot(str(Path(__file__).parents[1] / "model" / "data" / "menagerie_style_arm.xml"))
    gains = pidga.robot_preset(robot).baseline
    task, dt = default_task(robot, duration=0.6), 1e-3
    mine = pidga.simulate(robot, gains, task, NO_WINDUP, pidga.SimConfig(dt=dt, integrator="rk4"))
    theirs, _ = drake_ise(robot, gains, task, dt)
    np.testing.assert_allclose(theirs.sum(), np.asarray(mine.integrals["ise"])[0].sum(), rtol=1e-5)


def test_a_locked_joint_left_free_is_refused_naming_it(panda):
    text, _ = export_gains("drake", gain_set(panda, pidga.robot_preset(panda).baseline, NO_WINDUP))
    file: dict = {}
    exec(compile(text, "drake_pid.py", "exec"), file)
    assert file["LOCKED"] == {"panda_finger_joint1": 0.001, "panda_finger_joint2": 0.0} and file["COUPLERS"] == 1
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(plant_urdf(panda), "urdf")
    for constraint in plant.GetConstraintIds():
        plant.RemoveConstraint(constraint)
    file["weld_base"](plant)
    file["add_actuators"](plant)
    plant.Finalize()
    with pytest.raises(ValueError, match=r"'panda_finger_joint1', 'panda_finger_joint2'\] held \(call weld_locked"):
        file["make_pid_controller"](plant)
