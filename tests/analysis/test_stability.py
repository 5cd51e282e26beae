"""Gains on the stability boundary are flagged everywhere: the analysis, the long horizon,
``pidga analyze``, ``simulate``, ``tune``, ``verify`` and the report."""

from __future__ import annotations

import json

import numpy as np
import pytest

import pidga
from pidga.analysis.growth import check_growth
from pidga.analysis.stability import Requirements, analyze, task_poses
from pidga.cli import main

# The gains the default 612-generation Panda tune ended with (Kp, Kd as reported in the issue;
# Ki of that order): on the stability boundary of the 1 kHz loop.
BOUNDARY = ",".join(
    f"{kp},{ki},{kd}"
    for kp, ki, kd in zip(
        [795, 2330, 1477, 1434, 65, 81, 10],
        [7768, 3000, 3000, 3000, 100, 100, 10],
        [76, 58, 124, 143, 1.1, 8.1, 1.0],
        strict=True,
    )
)


def cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def boundary(panda):
    return pidga.Gains.from_vector([float(x) for x in BOUNDARY.split(",")], panda.n)


def test_the_default_gains_are_stable_with_margin_and_the_boundary_ones_are_not(panda, boundary):
    preset = pidga.robot_preset(panda)
    ok = analyze(panda, preset.baseline, preset.task)
    assert ok.verdict == "ok" and ok.spectral_radius < 1 and np.all(ok.phase_margin_deg > 45)
    bad = analyze(panda, boundary, preset.task)
    assert bad.verdict == "unstable" and bad.spectral_radius > 1.0
    # The mode at the Nyquist frequency of the 1 kHz loop, on the joints the issue saw grow.
    assert bad.least_damped_hz == pytest.approx(500.0, rel=1e-3)
    assert {"panda_joint1", "panda_joint3"} <= set(bad.mode_joints)
    assert bad.gain_margin_db[0] < 6 and bad.phase_margin_deg[0] < 45
    assert any("phase margin" in f for f in bad.failures)
    # Asking for less does not make an unstable loop ok; asking for more makes a stable one marginal.
    assert analyze(panda, boundary, preset.task, requirements=Requirements(0, 0, 0)).verdict == "unstable"
    strict = analyze(panda, preset.baseline, preset.task, requirements=Requirements(min_phase_margin=120))
    assert strict.verdict == "marginal" and strict.failures


def test_the_poses_run_from_the_start_to_the_target(panda):
    task = pidga.robot_preset(panda).task
    poses = task_poses(task)
    target = task.reference.sample(np.array([task.duration]))[0][0]
    np.testing.assert_allclose(poses[0], task.q0)
    assert any(np.allclose(p, target) for p in poses) and len(poses) >= 3


def test_a_longer_horizon_sees_what_the_tuned_one_does_not(panda, boundary):
    preset = pidga.robot_preset(panda)
    grown = check_growth(panda, pidga.Gains.stack([preset.baseline, boundary]), preset.task, labels=["base", "edge"])
    assert grown[0].verdict == "ok" and grown[0].horizon == pytest.approx(4 * preset.task.duration)
    assert grown[1].verdict != "ok" and grown[1].joints
    assert np.max(grown[1].ratio) > 0.9  # the oscillation of the last second is still there


def test_analyze_command_exit_codes_and_json(capsys):
    code, out, _ = cli(capsys, "analyze", "--robot", "panda", "--json")
    data = json.loads(out)
    assert (
        code == 0
        and data["verdict"] == "ok"
        and set(data["linear"]["joints"]) == {f"panda_joint{i}" for i in range(1, 8)}
    )
    code, out, _ = cli(capsys, "analyze", "--robot", "panda", "--gains", BOUNDARY)
    assert code == 1 and "UNSTABLE" in out and "500 Hz" in out
    code, _, err = cli(capsys, "analyze", "--robot", "panda", "--min-gain-margin", "-3")
    assert code == 2 and "--min-gain-margin" in err and len(err.strip().splitlines()) == 1


def test_simulate_flags_the_boundary_gains(capsys):
    code, out, err = cli(capsys, "simulate", "--robot", "panda", "--gains", BOUNDARY, "--json")
    data = json.loads(out)
    assert code == 4 and data["stability"]["verdict"] == "unstable"
    assert any("UNSTABLE" in w for w in data["warnings"]) and "given gains are UNSTABLE" in err
    code, out, _ = cli(capsys, "simulate", "--robot", "panda")
    assert code == 0 and "OK" in out


def test_verify_fails_the_boundary_gains_in_mujoco(capsys):
    pytest.importorskip("mujoco")
    code, out, _ = cli(capsys, "verify", "--robot", "panda", "--gains", BOUNDARY, "--json")
    data = json.loads(out)
    # The engines agree on what happens, and what happens is a sustained oscillation.
    assert code == 1 and data["agree"] and not data["ok"]
    assert data["growth"]["verdict"] != "ok" and data["stability"]["verdict"] == "unstable"
    code, out, _ = cli(capsys, "verify", "--robot", "panda")
    assert code == 0 and "PASS" in out


def test_tune_reports_the_verdict_in_results_and_report(tmp_path, capsys):
    out = tmp_path / "run"
    code, text, err = cli(
        capsys, "tune", "--robot", "panda", "--generations", "2", "--population", "6", "--baseline", BOUNDARY,
        "--out", out, "--no-replay",
    )  # fmt: skip
    data = json.loads((out / "results.json").read_text())
    assert set(data["stability"]) == {"tuned", "baseline"}
    assert data["stability"]["baseline"]["verdict"] == "unstable"
    assert "baseline gains are UNSTABLE" in err and "UNSTABLE" in text
    tuned = data["stability"]["tuned"]
    failing = tuned["linear"]["verdict"] == "unstable" or tuned["growth"]["verdict"] != "ok"
    assert code == (4 if failing else 0)
    html = (out / "report.html").read_text()
    assert "<h2>Stability</h2>" in html and "UNSTABLE" in html


def test_a_pd_is_not_unstable_for_its_idle_integral(panda):
    """With Ki = 0 the integral only accumulates the error (a sink state, eigenvalue exactly
    1): no mode of the loop. franka_ros2's joint-impedance PD gains are stable with margin."""
    import pidga
    from pidga.analysis.screen import Screen

    pd = pidga.Gains.from_vector([600, 0, 30] * 4 + [250, 0, 10, 150, 0, 10, 50, 0, 5], panda.n)
    preset = pidga.robot_preset(panda)
    s = pidga.analysis.stability.analyze(panda, pd, preset.task)
    assert s.verdict == "ok" and s.spectral_radius < 1
    # The search's screen agrees, and under MuJoCo's position law (Ki zeroed for every joint).
    x = pd.to_vector()
    assert Screen(panda, preset.task)(x).stable[0]
    law = pidga.PIDConfig(law="mjcf-position")
    assert Screen(panda, preset.task, law)(preset.baseline.to_vector()).stable[0]


def test_encoder_chatter_is_not_a_limit_cycle_but_a_real_one_still_is(panda, boundary, capsys):
    """A quantized loop chatters by a count or two about its target forever: a joint whose
    position stays within CHATTER_COUNTS counts over the last window counts as still (PID1 on
    a 4096-count encoder, velocity by difference, one period of delay, was called MARGINAL,
    exit 4); the boundary gains' limit cycle moves the joints by far more and still fails."""
    from pidga.analysis.growth import CHATTER_COUNTS
    from pidga.control.sensors import SensorConfig

    code, out, err = cli(capsys, "simulate", "--encoder-counts", "4096", "--velocity", "difference", "--delay", "1",
                         "--json")  # fmt: skip
    growth = json.loads(out)["stability"]["growth"]
    assert code == 0 and growth["verdict"] == "ok", err
    assert growth["chatter_counts"] == CHATTER_COUNTS and all(j["chatter"] for j in growth["joints"].values())
    exact = json.loads(cli(capsys, "simulate", "--json")[1])["stability"]["growth"]
    assert exact["chatter_counts"] is None and not any(j["chatter"] for j in exact["joints"].values())
    controller = pidga.PIDConfig(sensors=SensorConfig(encoder_counts=4096, velocity="difference", delay=1))
    preset = pidga.robot_preset(panda)
    grown = check_growth(panda, pidga.Gains.stack([preset.baseline, boundary]), preset.task, controller,
                         labels=["base", "edge"])  # fmt: skip
    assert grown[1].verdict != "ok" and grown[1].joints
    failing = [panda.joint_names.index(j) for j in grown[1].joints]
    assert grown[1].chatter is not None and not grown[1].chatter[failing].any()
