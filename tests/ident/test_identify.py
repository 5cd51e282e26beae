"""Identification on a stand-in real robot: a MuJoCo UR5 with armature, damping, dry friction
and a payload that pidga is not told, driven along pidga's excitation under a PID at 1 kHz and
logged with encoder quantization and effort noise."""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest

import pidga
from pidga.cli import main
from pidga.deploy.standin import StandIn, record, standin_robot
from pidga.ident.excite import ExciteConfig, excite
from pidga.ident.log import JointLog, read_log, write_csv, write_rosbag

pytest.importorskip("mujoco")

TRUTH = StandIn(
    armature=(0.30, 0.30, 0.15, 0.04, 0.04, 0.04),
    damping=(4.0, 4.0, 2.0, 0.8, 0.8, 0.8),
    friction=(2.0, 2.0, 1.5, 0.5, 0.5, 0.5),
    payload=1.5,
    payload_com=(0.0, 0.03, 0.05),
)


@pytest.fixture(scope="module")
def standin():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", pidga.PidgaWarning)
        urdf = pidga.load_robot("ur5")
        truth = standin_robot(urdf, TRUTH)
        ex = excite(urdf, ExciteConfig(evaluations=600))
        log = record(truth, ex.t, ex.q, ex.v, pidga.default_gains(truth, bandwidth=30.0))
    return urdf, truth, ex, log


class Identified(NamedTuple):
    """``pidga identify``'s output for a log: its folder, ``identified.json`` and printed report."""

    folder: Path
    doc: dict
    text: str


@pytest.fixture(scope="module")
def from_csv(standin, tmp_path_factory) -> Identified:
    """``pidga identify`` on the stand-in's log written as a CSV, made once for the tests that
    only read its output."""
    import contextlib
    import io

    folder = tmp_path_factory.mktemp("csv")
    write_csv(standin[3], folder / "log.csv")
    out, err = io.StringIO(), io.StringIO()
    identified = folder / "identified"
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["identify", "--robot", "ur5", "--log", str(folder / "log.csv"), "--out", str(identified)])
    assert code == 0, err.getvalue()
    return Identified(identified, json.loads((identified / "identified.json").read_text()), out.getvalue())


def _identify(tmp_path, capsys, log_path, *extra):
    out = tmp_path / "identified"
    code = main(["identify", "--robot", "ur5", "--log", str(log_path), "--out", str(out), *extra])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return out, json.loads((out / "identified.json").read_text()), captured.out


def test_the_standin_is_identified_within_10_percent(standin, from_csv):
    urdf = standin[0]
    out, doc, text = from_csv
    params = doc["parameters"]
    for j, name in enumerate(urdf.joint_names):
        for kind in ("armature", "damping"):
            entry = params[kind][name]
            true = getattr(TRUTH, kind)[j]
            assert abs(entry["value"] - true) <= 0.1 * true, (name, kind, entry, true)
            assert 0 < entry["std"] < 0.1 * true
        assert params["armature"][name]["unit"] == "kg*m^2" and params["damping"][name]["unit"] == "N*m*s/rad"
    mass = params["payload"]["mass"]["value"]
    assert abs(mass - TRUTH.payload) <= 0.1 * TRUTH.payload
    assert np.allclose(params["payload"]["com"]["value"], TRUTH.payload_com, atol=0.01)
    fit = doc["fit"]
    assert fit["condition_number"] > 1 and fit["holdout_samples"] > 50
    for name in urdf.joint_names:  # the held-out residual is small against the effort it explains
        assert fit["rms_residual_holdout"][name] < 0.1 * fit["rms_effort_holdout"][name]
    assert "payload on wrist_3_link" in text and "condition number" in text
    report = (out / "report.html").read_text()
    assert "data:image/png;base64" in report and "&plusmn;" in report
    # The folder loads as a robot, with the armature, friction and payload identified.
    robot = pidga.load_robot(out)
    assert np.allclose(robot.armature, [params["armature"][n]["value"] for n in urdf.joint_names])
    assert np.allclose(robot.damping, [params["damping"][n]["value"] for n in urdf.joint_names])
    assert robot.joint_inertia(robot.home)[0] > urdf.joint_inertia(urdf.home)[0] + 0.27


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_the_same_from_a_rosbag2(standin, from_csv, tmp_path, capsys, storage):
    pytest.importorskip("rosbags")
    urdf, _, _, log = standin
    csv_doc = from_csv.doc
    bag = write_rosbag(log, tmp_path / "bag", storage=storage)
    _, from_bag, _ = _identify(tmp_path / "b", capsys, bag)
    for kind in ("armature", "damping", "friction"):
        for name in urdf.joint_names:
            a, b = csv_doc["parameters"][kind][name]["value"], from_bag["parameters"][kind][name]["value"]
            assert b == pytest.approx(a, rel=1e-3, abs=1e-6)
    assert from_bag["parameters"]["payload"]["mass"]["value"] == pytest.approx(
        csv_doc["parameters"]["payload"]["mass"]["value"], rel=1e-3
    )


def test_a_joint_that_did_not_move_is_named_and_refused(standin, tmp_path, capsys):
    urdf, _, _, log = standin
    q = log.q.copy()
    q[:, 2] = q[0, 2]
    write_csv(JointLog(log.t, q, log.tau, None, log.joint_names, "still"), tmp_path / "still.csv")
    code = main(["identify", "--robot", "ur5", "--log", str(tmp_path / "still.csv"), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and "elbow_joint did not move" in err and "armature" in err
    assert not (tmp_path / "o" / "identified.json").exists()


def test_parameters_the_log_cannot_tell_apart_are_refused(standin, tmp_path, capsys):
    # Only the last wrist identified, with a payload on its own link: a mass on the joint's axis
    # makes no torque about it, so the payload's mass is not identifiable from this joint alone.
    urdf, _, _, log = standin
    j = urdf.n - 1
    one = JointLog(log.t, log.q[:, j : j + 1], log.tau[:, j : j + 1], None, (urdf.joint_names[j],), "wrist only")
    write_csv(one, tmp_path / "wrist.csv")
    args = ["identify", "--robot", "ur5", "--joints", urdf.joint_names[j], "--log", str(tmp_path / "wrist.csv"),
            "--out", str(tmp_path / "o")]  # fmt: skip
    code = main([*args, "--params", "armature,damping,friction,payload"])
    err = capsys.readouterr().err
    assert code == 2 and "payload.mass, payload.my" in err and "not excited" in err  # my: along the axis
    # Chosen by held-out error, the payload model is one that cannot be fit, and says why.
    code = main(args)
    out = capsys.readouterr().out
    assert "joint terms + payload" in out and "not fit: " in out and "* joint terms " in out


def test_gains_tuned_on_the_identified_model_do_as_well_as_on_the_truth(standin, from_csv):
    from pidga.deploy.mujoco_run import run_mujoco

    urdf, truth, _, _ = standin
    out = from_csv.folder
    ise = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", pidga.PidgaWarning)
        for label, model in (("urdf", urdf), ("identified", pidga.load_robot(out)), ("truth", truth)):
            preset = pidga.robot_preset(model)
            config = pidga.TuneConfig(
                lower=preset.lower, upper=preset.upper, sim=pidga.SimConfig(dt=preset.dt), seed=0,
                ga=pidga.GAConfig(max_generations=20, stall_generations=20), optimizer=None,
            )  # fmt: skip
            gains = pidga.tune(preset, config).gains
            res, _, _ = run_mujoco(truth, gains, preset.task, pidga.PIDConfig(), pidga.SimConfig(dt=preset.dt))
            ise[label] = float(res.integrals["ise"].sum()) if not res.diverged[0] else np.inf
    assert abs(ise["identified"] / ise["truth"] - 1) < 0.1, ise
    assert ise["urdf"] > 1.05 * ise["truth"], ise  # the plain URDF's gains are measurably worse there


def test_robust_scenarios_centred_on_the_identification(from_csv, capsys):
    from pidga.ident.store import scenario_ranges

    out = from_csv.folder
    robot = pidga.load_robot(out)
    ranges = scenario_ranges(out, robot)
    assert ranges["armature_scale"][0] < 1 < ranges["armature_scale"][1] < 1.2
    lo, hi = ranges["payload"]
    assert lo < 0 < hi and hi < 0.2  # about the carried payload, +-2 standard errors
    code = main(["simulate", "--robot", str(out), "--scenarios-from", str(out), "--samples", "3", "--duration", "0.5"])
    text = capsys.readouterr().out
    assert code == 0 and "armature x" in text and "payload" in text


def test_log_errors_name_the_problem(tmp_path, capsys):
    f = tmp_path / "bad.csv"
    f.write_text("t,a.position\n0,1\n0.001,1\n")
    assert main(["identify", "--robot", "ur5", "--log", str(f), "--out", str(tmp_path / "o")]) == 2
    assert "no column 'shoulder_pan_joint.position'" in capsys.readouterr().err
    with pytest.raises(pidga.ConfigError, match="gap"):
        t = np.r_[np.arange(50) * 1e-3, 1.0 + np.arange(50) * 1e-3]
        cols = {f"{j}.{k}": np.zeros(100) for j in ("a",) for k in ("position", "effort")}
        from pidga.ident.log import _assemble

        _assemble(t, cols, ("a",), "gappy")
    assert main(["identify", "--robot", "ur5", "--log", str(tmp_path / "none.csv"), "--out", str(tmp_path / "o")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_jittered_stamps_are_put_on_a_uniform_grid(standin):
    urdf, _, _, log = standin
    rng = np.random.default_rng(0)
    t = log.t + rng.uniform(-2e-4, 2e-4, log.t.size)
    t[0] = 0.0
    cols = {f"{j}.position": log.q[:, i] for i, j in enumerate(urdf.joint_names)}
    cols |= {f"{j}.effort": log.tau[:, i] for i, j in enumerate(urdf.joint_names)}
    from pidga.ident.log import _assemble

    out = _assemble(t, cols, urdf.joint_names, "jitter")
    assert np.allclose(np.diff(out.t), out.dt) and abs(out.dt - 1e-3) < 1e-5


def test_read_log_reads_what_write_csv_writes(standin, tmp_path):
    _, _, _, log = standin
    path = write_csv(JointLog(log.t, log.q, log.tau, log.q * 0, log.joint_names, "x"), tmp_path / "l.csv")
    back = read_log(path, log.joint_names)
    assert np.array_equal(back.q, log.q) and np.array_equal(back.tau, log.tau) and back.v is not None


def test_links_whose_urdf_masses_are_off_are_scaled_back_and_stay_physical(tmp_path, capsys):
    from dataclasses import replace

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", pidga.PidgaWarning)
        urdf = pidga.load_robot("ur5")
        heavy = replace(TRUTH, payload=0.0, mass_scale=1.15)  # every link 15 % heavier than its URDF
        truth = standin_robot(urdf, heavy)
        ex = excite(urdf, ExciteConfig(evaluations=400, periods=1))
        log = record(truth, ex.t, ex.q, ex.v, pidga.default_gains(truth, bandwidth=30.0))
    write_csv(log, tmp_path / "log.csv")
    # Without the links' masses the fit is poor, and says so.
    code = main(["identify", "--robot", "ur5", "--log", str(tmp_path / "log.csv"), "--out", str(tmp_path / "a"),
                 "--params", "armature,damping,friction"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 1 and "held-out residual is above 10%" in err and "not written" in err, err
    assert not (tmp_path / "a").exists()
    # Chosen by held-out error: the links' masses.
    code = main(["identify", "--robot", "ur5", "--log", str(tmp_path / "log.csv"), "--out", str(tmp_path / "auto")])
    text = capsys.readouterr().out
    assert code == 0 and "chosen: joint terms + link masses" in text, text
    out, doc, text = _identify(
        tmp_path / "b", capsys, tmp_path / "log.csv", "--params", "armature,damping,friction,inertial"
    )
    scales = doc["parameters"]["mass_scale"]
    assert scales["shoulder_pan_joint"]["kept"]  # its body acts only through Izz: the armature's column
    for name in urdf.joint_names[1:]:
        assert abs(scales[name]["value"] - 1.15) < 0.02, scales
    for j, name in enumerate(urdf.joint_names):
        assert abs(doc["parameters"]["armature"][name]["value"] / heavy.armature[j] - 1) < 0.1
    robot = pidga.load_robot(out)  # the links scaled in robot.urdf: a physical model
    rng = np.random.default_rng(0)
    for q in rng.uniform(-2, 2, (3, urdf.n)):
        assert np.allclose(robot.gravity(q), truth.gravity(q), rtol=0.02, atol=0.05)
        assert np.allclose(robot.mass_matrix(q), truth.mass_matrix(q), rtol=0.03, atol=0.01)
    assert main(["identify", "--robot", "ur5", "--log", str(tmp_path / "log.csv"), "--out", str(tmp_path / "c"),
                 "--params", "payload,inertial"]) == 2  # fmt: skip
    assert "payload or inertial" in capsys.readouterr().err
