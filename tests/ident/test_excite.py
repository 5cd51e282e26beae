"""The excitation trajectory and the zero-phase filter."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

import pidga
from pidga.cli import main
from pidga.ident.excite import ExciteConfig, excite, series
from pidga.ident.filtering import derivatives, lowpass


def test_the_filter_delays_nothing_and_differentiates():
    dt = 1e-3
    t = np.arange(0, 10, dt)
    x = np.sin(2 * np.pi * 0.7 * t)[:, None]
    noisy = x + 1e-3 * np.random.default_rng(0).standard_normal(x.shape)
    y = lowpass(noisy, dt, cutoff=10.0)
    inner = slice(500, -500)
    assert np.abs(y - x)[inner].max() < 1e-3  # no phase lag: a causal filter would lag by ~20 ms
    _, v, a = derivatives(noisy, dt, cutoff=10.0)
    w = 2 * np.pi * 0.7
    assert np.abs(v[inner, 0] - w * np.cos(w * t[inner])).max() < 0.02 * w
    assert np.abs(a[inner, 0] + w * w * np.sin(w * t[inner])).max() < 0.05 * w * w
    with pytest.raises(pidga.ConfigError, match="Nyquist"):
        lowpass(x, dt, cutoff=600.0)


def test_the_series_starts_and_ends_at_rest_at_home():
    rng = np.random.default_rng(1)
    coeffs = rng.standard_normal((3, 2, 5))
    home = np.array([0.1, -0.2, 0.3])
    t = np.array([0.0, 10.0, 20.0])
    q, v, a = series(coeffs, home, t, period=10.0)
    assert np.allclose(q, home, atol=1e-12) and np.allclose(v, 0, atol=1e-12) and np.allclose(a, 0, atol=1e-12)
    # The derivatives are the series' own.
    h = 1e-6
    qp, _, _ = series(coeffs, home, np.array([3.0 + h]), 10.0)
    qm, _, _ = series(coeffs, home, np.array([3.0 - h]), 10.0)
    _, v3, _ = series(coeffs, home, np.array([3.0]), 10.0)
    assert np.allclose((qp - qm) / (2 * h), v3, atol=1e-6)


def test_excitation_within_limits_and_well_conditioned():
    robot = pidga.load_robot("ur5")
    ex = excite(robot, ExciteConfig(evaluations=600))
    assert ex.within_limits and ex.condition < 20
    span = robot.upper - robot.lower
    assert np.all(ex.q >= robot.lower + 0.1 * span - 1e-9) and np.all(ex.q <= robot.upper - 0.1 * span + 1e-9)
    assert np.all(np.abs(ex.v) <= 0.9 * robot.velocity_limit + 1e-9)
    assert np.allclose(ex.q[0], robot.home) and np.allclose(ex.q[-1], robot.home, atol=1e-9)
    assert np.allclose(ex.v[[0, -1]], 0, atol=1e-9)
    assert np.all(np.ptp(ex.q, axis=0) > 0.3)  # every joint moves


def test_excite_cli_writes_csv_and_a_joint_trajectory(tmp_path, capsys):
    out = tmp_path / "ex.csv"
    assert main(["excite", "--robot", "ur5", "--out", str(out), "--evaluations", "300", "--periods", "1"]) == 0
    assert "condition number" in capsys.readouterr().out
    header = out.read_text().splitlines()[0].split(",")
    robot = pidga.load_robot("ur5")
    assert header == ["t", *robot.joint_names]
    doc = yaml.safe_load(out.with_suffix(".yaml").read_text())
    assert doc["joint_names"] == list(robot.joint_names)
    times = [p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"] for p in doc["points"]]
    assert np.all(np.diff(times) > 0) and times[-1] == pytest.approx(10.0)
    # The message is a real trajectory_msgs/JointTrajectory: rosbags' own definition takes it.
    rosbags = pytest.importorskip("rosbags.typesys")
    store = rosbags.get_typestore(rosbags.Stores.ROS2_HUMBLE)
    T = store.types
    points = [
        T["trajectory_msgs/msg/JointTrajectoryPoint"](
            positions=np.array(p["positions"]), velocities=np.array(p["velocities"]),
            accelerations=np.array(p["accelerations"]), effort=np.zeros(0),
            time_from_start=T["builtin_interfaces/msg/Duration"](**p["time_from_start"]),
        )
        for p in doc["points"][:5]
    ]  # fmt: skip
    header_msg = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="")
    msg = T["trajectory_msgs/msg/JointTrajectory"](header=header_msg, joint_names=doc["joint_names"], points=points)
    assert len(store.serialize_cdr(msg, "trajectory_msgs/msg/JointTrajectory")) > 100
    # pidga's own --trajectory reads the CSV.
    assert main(["simulate", "--robot", "ur5", "--trajectory", str(out), "--duration", "1"]) == 0
    assert main(["excite", "--robot", "ur5", "--out", str(out)]) == 2  # exists: refused without --force
    assert "--force" in capsys.readouterr().err
