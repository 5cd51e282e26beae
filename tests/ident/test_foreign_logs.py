"""Identification from logs pidga did not design, against known truth (:mod:`tests.ident.standins`):
the model chosen by held-out error, standard errors that hold, refusal where the model cannot be
identified, exact rosbag2 periods."""

from __future__ import annotations

import json

import numpy as np
import pytest

import pidga
from pidga.cli import main
from pidga.ident.fit import IdentConfig, identify
from pidga.ident.log import JointLog, read_log, write_csv, write_rosbag
from pidga.ident.select import CANDIDATES, select
from tests.ident.standins import CASES, coverage, make_log

pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def logs():
    return {case.name: (case, *make_log(case)) for case in CASES}


@pytest.fixture(scope="module")
def chosen(logs):
    return {name: select(urdf, log, IdentConfig()) for name, (_, urdf, _, log) in logs.items()}


def test_a_removed_hand_is_found_as_a_negative_payload(logs, chosen):
    """The Panda without the 0.76 kg hand erd's model carries, along small multi-sines: the
    default model is poor, the removed tool is chosen by held-out error, and the joint terms and
    the missing mass come out right."""
    case, urdf, _, _ = logs["panda-no-hand-multisine"]
    pick = chosen[case.name]
    assert pick.label == "joint terms + removed tool", [c.as_dict() for c in pick.candidates]
    shares = {c.label: c.score for c in pick.candidates if c.result is not None}
    assert shares["joint terms + removed tool"] < 0.2 * shares["joint terms + payload"]
    r = pick.chosen
    assert r.payload is not None and abs(float(r.payload["mass"]) + 0.76) < 0.05 * 0.76
    for j, name in enumerate(urdf.joint_names):
        value = dict(zip(r.names, r.values, strict=True))
        assert abs(value[f"{name}.armature"] - case.truth.armature[j]) <= 0.1 * case.truth.armature[j], name
        assert abs(value[f"{name}.damping"] - case.truth.damping[j]) <= 0.1 * case.truth.damping[j], name


def test_the_truth_lies_within_three_standard_errors(logs, chosen):
    """Over the stand-in set (two arms; multi-sines, point-to-point moves and pidga's
    excitation; a removed hand, a payload, dry friction), at least 90 % of the chosen models'
    identified parameters are within 3 reported standard errors of the truth."""
    z = []
    for name, (case, urdf, _, _) in logs.items():
        z += coverage(chosen[name].chosen, case, urdf)
    z = np.array(z)
    assert z.size >= 50
    assert np.mean(z <= 3) >= 0.9, np.round(np.sort(z), 1)


def test_payload_mass_on_foreign_moves_within_5_percent(logs, chosen):
    case, _, _, _ = logs["ur5-payload-moves"]
    r = chosen[case.name].chosen
    assert chosen[case.name].label == "joint terms + payload"
    assert abs(float(r.payload["mass"]) - case.truth.payload) <= 0.05 * case.truth.payload


def test_a_log_that_cannot_identify_the_model_writes_no_folder(logs, tmp_path, capsys):
    """Positions logged in degrees: no candidate explains the efforts; refused, nothing written."""
    _, urdf, _, log = logs["panda-multisine"]
    degrees = JointLog(log.t, np.degrees(log.q), log.tau, None, log.joint_names, "degrees")
    write_csv(degrees, tmp_path / "deg.csv")
    out = tmp_path / "id"
    code = main(["identify", "--robot", "panda", "--log", str(tmp_path / "deg.csv"), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 1 and "not written" in err and not out.exists(), err
    code = main(["identify", "--robot", "panda", "--log", str(tmp_path / "deg.csv"), "--out", str(out), "--force"])
    assert code == 0 and (out / "identified.json").is_file()


def test_a_parameter_held_at_its_bound_is_not_identified(logs, tmp_path, capsys):
    _, urdf, _, log = logs["panda-multisine"]  # no dry friction: some friction estimates are negative
    write_csv(log, tmp_path / "log.csv")
    out = tmp_path / "id"
    code = main(["identify", "--robot", "panda", "--log", str(tmp_path / "log.csv"), "--out", str(out)])
    text = capsys.readouterr().out
    assert code == 0
    doc = json.loads((out / "identified.json").read_text())
    held = [(j, e) for j, e in doc["parameters"]["friction"].items() if e.get("identified") is False]
    assert held, doc["parameters"]["friction"]
    assert all(e["std"] is None for _, e in held) and "not identified: bound" in text and "+- 0 " not in text
    assert doc["model"]["chosen"] and len(doc["model"]["candidates"]) == len(CANDIDATES)
    assert "Model chosen by held-out error" in (out / "report.html").read_text()


def test_rosbag2_unix_stamps_give_the_exact_period(logs, tmp_path):
    _, urdf, _, log = logs["panda-multisine"]
    write_rosbag(log, tmp_path / "bag", start_ns=1_734_567_890_123_456_789)
    read = read_log(tmp_path / "bag", urdf.joint_names)
    assert read.dt == pytest.approx(1e-3, rel=1e-12, abs=0) and not read.notes
    np.testing.assert_allclose(read.t, log.t, rtol=0, atol=1e-12)


def test_uneven_stamps_are_resampled_and_said(logs, tmp_path):
    _, urdf, _, log = logs["panda-multisine"]
    jitter = log.t + np.random.default_rng(0).uniform(-2e-4, 2e-4, log.t.size) * (np.arange(log.t.size) > 0)
    uneven = JointLog(jitter, log.q, log.tau, None, log.joint_names, "uneven")
    write_csv(uneven, tmp_path / "u.csv")
    read = read_log(tmp_path / "u.csv", urdf.joint_names)
    (note,) = read.notes
    assert "uneven stamps" in note and "resampled onto a uniform" in note


def test_forcing_params_keeps_one_model(logs):
    _, urdf, _, log = logs["ur5-payload-moves"]
    r = identify(urdf, log, IdentConfig(params=("armature", "damping")))
    assert not any(n.startswith("payload") for n in r.names)
    assert pidga.Robot  # the library's names stay importable beside the selection


def test_a_tool_is_identified_as_a_rigid_body(logs, chosen, tmp_path):
    """A 3 kg tool with its own inertia (0.03, 0.03, 0.004 kg*m^2) on the UR5's flange: as a
    point mass its inertia would go into the wrist armature; the rigid payload is chosen, its
    mass and moments come out, and the identified robot is the stand-in's."""
    case, urdf, truth, _ = logs["ur5-tool-excite"]
    pick = chosen[case.name]
    assert pick.label == "joint terms + rigid payload", [c.as_dict() for c in pick.candidates]
    r = pick.chosen
    assert abs(float(r.payload["mass"]) - 3.0) < 0.05 * 3.0
    moments = np.sort(np.linalg.eigvalsh(np.asarray(r.payload["inertia"])))
    np.testing.assert_allclose(moments, np.sort(case.truth.payload_inertia), rtol=0.1)
    value = dict(zip(r.names, r.values, strict=True))
    for j, name in enumerate(urdf.joint_names):
        assert abs(value[f"{name}.armature"] / case.truth.armature[j] - 1) < 0.1, name
    from pidga.ident.store import write_folder

    write_folder(tmp_path / "tool", urdf, r, "tool log")
    identified = pidga.load_robot(str(tmp_path / "tool"))
    q = urdf.home + 0.3
    np.testing.assert_allclose(identified.mass_matrix(q), truth.mass_matrix(q), rtol=0.02, atol=2e-3)


@pytest.mark.parametrize("name", [c.name for c in CASES])
def test_well_excited_joint_terms_within_10_percent(logs, chosen, name):
    """Every armature, damping and friction of the chosen model that the log excites (not held
    at a bound, standard error below a tenth of the estimate) is within 10 % of the truth."""
    from pidga.ident.select import weak

    case, urdf, _, _ = logs[name]
    r = chosen[name].chosen
    loose = set(weak(r))
    checked = 0
    for key, value, std in zip(r.names, r.values, r.std, strict=True):
        joint, _, kind = key.partition(".")
        if kind not in ("armature", "damping", "friction") or key in r.at_zero or key in loose or std > 0.1 * value:
            continue
        truth = getattr(case.truth, kind)[urdf.joint_names.index(joint)]
        assert abs(value - truth) <= 0.1 * truth, (key, value, std, truth)
        checked += 1
    assert checked >= urdf.n  # at least the armature of every joint, or as many terms
