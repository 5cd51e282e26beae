"""Robust tuning: real model variants, scenario draws, aggregation, feasibility first, holdout."""

from __future__ import annotations

import json
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pinocchio as pin
import pytest

import pidga
from pidga.cli import main
from pidga.tuning.config import TuneConfig
from pidga.tuning.constraints import FEASIBILITY_OFFSET, Constraints, feasibility_key, margins, violation
from pidga.tuning.objective import Objective
from pidga.tuning.robust import RobustConfig, RobustCost, combine
from pidga.tuning.scenarios import ModelVariant, ScenarioSpace, draw, latin_hypercube, variant_robot
from pidga.tuning.tune import tune


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_a_payload_variant_is_the_model_with_that_body_added(arm):
    """Checked against Pinocchio directly: the payload's inertia added to the last joint's body."""
    variant = ModelVariant(payload=2.0, payload_com=(0.0, 0.0, 0.05))
    heavy = variant_robot(arm, variant)
    model = arm.model.copy()
    jid = model.getJointId(arm.joint_names[-1])
    # The payload sits in the frame of the link after the last joint (the URDF's child link).
    frame = model.frames[model.getFrameId("link2")] if model.existFrame("link2") else None
    placement = frame.placement if frame is not None else pin.SE3.Identity()
    payload = pin.Inertia(2.0, np.array([0.0, 0.0, 0.05]), np.eye(3) * 2e-6)
    model.inertias[jid] = model.inertias[jid] + placement.act(payload)
    data = model.createData()
    for q in ([0.3, -0.7], [2.0, 1.0]):
        qp = arm.to_pin_q(np.array(q))
        expected_m = pin.crba(model, data, qp)
        expected_m = np.triu(expected_m) + np.triu(expected_m, 1).T
        np.testing.assert_allclose(heavy.mass_matrix(np.array(q)), expected_m, atol=1e-9)
        np.testing.assert_allclose(
            heavy.gravity(np.array(q)), pin.computeGeneralizedGravity(model, data, qp), atol=1e-9
        )


def test_mass_damping_and_friction_scales_edit_the_urdf(ur5):
    z1 = pidga.load_robot("z1")
    lighter = variant_robot(ur5, ModelVariant(mass_scale=0.5))
    np.testing.assert_allclose(lighter.mass_matrix(ur5.home), 0.5 * ur5.mass_matrix(ur5.home), rtol=1e-9)
    rough = variant_robot(z1, ModelVariant(damping_scale=2.0, friction_scale=0.5))
    np.testing.assert_allclose(rough.damping, 2 * z1.damping)
    np.testing.assert_allclose(rough.friction, 0.5 * z1.friction)


def test_latin_hypercube_puts_one_point_in_every_stratum():
    u = latin_hypercube(10, 3, np.random.default_rng(1))
    for d in range(3):
        assert sorted((u[:, d] * 10).astype(int)) == list(range(10))


def test_draws_are_seeded_and_the_holdout_seed_differs(arm):
    space = ScenarioSpace(payload=(0, 3), samples=4, moves=2, seed=5)
    a, b = draw(arm, pidga.paper_task(), space), draw(arm, pidga.paper_task(), space)
    assert [s.name for s in a] == [s.name for s in b] and len(a) == 5 * 3
    assert a[0].name == "nominal task, nominal model" and a[0].variant.nominal
    other = draw(arm, pidga.paper_task(), space, seed=6)
    assert [s.variant for s in other] != [s.variant for s in a]


def test_aggregates_and_deb_order():
    costs = np.array([[1.0, 2.0, 3.0, 10.0]])
    assert combine(costs, "mean")[0] == 4.0 and combine(costs, "worst")[0] == 10.0
    assert combine(costs, "cvar", 0.5)[0] == 6.5
    assert combine(costs, "cvar", 1.0)[0] == combine(costs, "mean")[0]
    one = np.array([[3.5], [1.25]])
    np.testing.assert_array_equal(combine(one, "cvar", 0.2), one[:, 0])
    key = feasibility_key(np.array([5.0, 1e6, 0.1, 0.1]), np.array([0.0, 0.0, 0.2, 0.1]))
    assert key[0] < key[1] < key[3] < key[2]  # feasible by cost, then infeasible by violation
    assert key[3] >= FEASIBILITY_OFFSET


def test_constraint_margins_and_violations(arm):
    task = pidga.paper_task()
    gains = pidga.Gains.stack([pidga.paper_preset().baseline, pidga.Gains.from_vector([-100, 0, 0, -100, 0, 0])])
    result = pidga.simulate(arm, gains, task, None, pidga.SimConfig(record=True))
    metrics = pidga.compute_metrics(result)
    c = Constraints(max_overshoot=10.0, max_velocity="auto", max_settling=4.0)
    m = margins(c, arm, metrics)
    np.testing.assert_allclose(m["max_overshoot"][0], 10.0 - metrics.overshoot[0])
    np.testing.assert_allclose(m["max_velocity"][0], arm.velocity_limit - metrics.peak_velocity[0])
    v = violation(c, arm, m)
    assert v[0] > 0 and v[1] > v[0]  # PID1 overshoots 15.6 % and settles late; the diverged one fails all
    with pytest.raises(pidga.ConfigError, match="max_overshoot"):
        Constraints(max_overshoot=-1)


def test_robust_tuning_meets_the_constraint_and_reports_the_holdout(arm):
    preset = pidga.paper_preset()
    robust = RobustConfig(
        ScenarioSpace(payload=(0, 3), samples=2, moves=1),
        "worst",
        constraints=Constraints(max_overshoot=10.0),
        holdout=2,
    )
    result = tune(preset, TuneConfig(preset.lower, preset.upper, ga=pidga.GAConfig(max_generations=8), robust=robust))
    report = result.robust
    rows = report["per_scenario"]["tuned"]
    assert len(rows) == len(report["scenarios"]) == 6
    assert report["summary"]["tuned"]["worst"] == pytest.approx(max(r["cost"] for r in rows))
    assert report["summary"]["tuned"]["feasible"] and all(r["constraints"]["max_overshoot"]["met"] for r in rows)
    assert not report["summary"]["PID1"]["feasible"]  # PID1 overshoots 15.6 %
    held = report["holdout"]
    assert held["seed"] != robust.space.seed and held["scenarios"] != report["scenarios"]
    assert {"nominal", "mean", "worst", "feasible"} <= set(held["tuned"])


def test_nothing_feasible_is_said_and_the_least_violating_gains_come_back(arm):
    preset = pidga.paper_preset()
    robust = RobustConfig(constraints=Constraints(max_settling=0.01))  # no arm settles in 10 ms
    ga = pidga.GAConfig(max_generations=3)
    result = tune(preset, TuneConfig(preset.lower, preset.upper, ga=ga, robust=robust, stability="off"))
    note = next(w for w in result.warnings if "no gains met every constraint" in w)
    assert result.robust["summary"]["tuned"]["violation"] <= result.robust["summary"]["PID1"]["violation"]
    # It says which constraint is missed, where and by how much (a joint that never settles: "never").
    assert "worst: max_settling of joint" in note and "against 0.01" in note and "missed" in note


def test_scenarios_on_an_executor_give_the_serial_costs(arm):
    scenarios = draw(arm, pidga.paper_task(), ScenarioSpace(payload=(0, 2), samples=2))
    config = RobustConfig(constraints=Constraints(max_overshoot=10.0))
    x = np.random.default_rng(0).uniform(0, 100, (6, 6))
    sim = pidga.SimConfig(record=False, integrals=("ise",))
    serial = RobustCost(arm, scenarios, config, pidga.PIDConfig(), sim, Objective())(x)
    with ProcessPoolExecutor(2) as pool:
        spread = RobustCost(arm, scenarios, config, pidga.PIDConfig(), sim, Objective(), pool)(x)
    np.testing.assert_array_equal(serial, spread)


def test_jobs_are_split_so_that_every_thread_has_work_and_the_rows_come_back_in_order():
    from pidga.tuning.jobs import merge_jobs, split_jobs

    rows = np.arange(10)
    # One scenario on every row (a racing round on the active set's first scenario): four pieces.
    pieces, origin = split_jobs([(0, rows)], [1.0], 4)
    assert [len(r) for _, r in pieces] == [3, 2, 3, 2] and origin == [0, 0, 0, 0]
    np.testing.assert_array_equal(np.concatenate([r for _, r in pieces]), rows)
    # A long job beside short ones is halved; jobs already no more than a fair share are not.
    pieces, origin = split_jobs([(0, rows[:2]), (1, rows), (2, rows[:1])], [1.0, 2.0, 1.0], 4)
    assert origin == [0, 1, 1, 2] and [len(r) for _, r in pieces] == [2, 5, 5, 1]
    assert split_jobs([(0, rows[:1])], [1.0], 4)[1] == [0]  # one row cannot be split
    results = [(r.astype(float), -r.astype(float), r % 2 == 0) for _, r in pieces]
    merged = merge_jobs(results, origin)
    np.testing.assert_array_equal(merged[1][0], rows.astype(float))
    np.testing.assert_array_equal(merged[1][1], -rows.astype(float))
    np.testing.assert_array_equal(merged[1][2], rows % 2 == 0)


def test_scenario_rows_on_threads_are_the_serial_ones(arm):
    """Split into pieces for two threads, the per-scenario rows are bit for bit the serial ones,
    for a whole generation and for a racing round of one scenario on a few rows."""
    from pidga.tuning.distributed import thread_pool

    scenarios = draw(arm, pidga.paper_task(), ScenarioSpace(payload=(0, 2), samples=2))
    config = RobustConfig(constraints=Constraints(max_overshoot=10.0))
    x = np.random.default_rng(0).uniform(0, 100, (7, 6))
    sim = pidga.SimConfig(record=False, integrals=("ise",), threads=1)
    serial = RobustCost(arm, scenarios, config, pidga.PIDConfig(), sim, Objective())
    pool = thread_pool(2)
    try:
        spread = RobustCost(arm, scenarios, config, pidga.PIDConfig(), sim, Objective(), pool)
        for jobs in ([(s, np.arange(7)) for s in range(3)], [(1, np.array([0, 3, 5, 6]))], [(2, np.arange(7))]):
            for (c0, v0, _), (c1, v1, _) in zip(serial.run(x, jobs), spread.run(x, jobs), strict=True):
                np.testing.assert_array_equal(c0, c1)
                np.testing.assert_array_equal(v0, v1)
    finally:
        pool.shutdown(wait=True)


def test_cli_robust_run_and_trajectory(tmp_path, capsys):
    argv = ["--payload", "0:2", "--samples", "2", "--max-overshoot", "12", "--holdout", "1", "--aggregate", "cvar:0.5"]
    code, out, err = run(capsys, "tune", *argv, "--generations", "3", "--json", "--workers", "0")
    assert code == 0, err
    data = json.loads(out)["robust"]
    assert data["aggregate"] == "cvar:0.5" and data["constraints"] == {"max_overshoot": [12.0, 12.0]}
    assert len(data["scenarios"]) == 3 and data["holdout"]["scenarios"]
    csv = tmp_path / "traj.csv"
    t = np.linspace(0, 1, 21)
    csv.write_text("t,joint2,joint1\n" + "".join(f"{x},{np.pi + 0.2 * x},{np.pi - 0.3 * x}\n" for x in t))
    code, out, err = run(capsys, "simulate", "--trajectory", csv, "--q0", "pi,pi")
    assert code in (0, 3), err
    assert "trajectory traj.csv, nominal model" in out


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--payload", "3:1"], "--payload"),
        (["--aggregate", "median"], "--aggregate"),
        (["--holdout", "2"], "--holdout"),
        (["--mass-scale", "0.9:1.1", "--samples", "0"], "samples"),
        (["--max-torque", "lots"], "--max-torque"),
        (["--trajectory", "/nonexistent.csv"], "no such file"),
    ],
)
def test_bad_scenario_options_are_one_line(capsys, argv, needle):
    code, _, err = run(capsys, "tune", "--generations", "1", *argv)
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1


def test_scenario_file(tmp_path, capsys):
    path = tmp_path / "s.toml"
    scenario_file = """
payload = "0:1"
samples = 1
max-overshoot = 20
[[task]]
target = [1.5, 3.0]
[[task]]
q0 = [3.0, 1.5]
target = [1.0, 2.5]
duration = 3
"""
    path.write_text(scenario_file)
    code, out, err = run(capsys, "simulate", "--scenarios", path)
    assert code == 0, err
    assert "task 2, model 1" in out and "max_overshoot" in out
    path.write_text("payloads = 3\n")
    code, _, err = run(capsys, "simulate", "--scenarios", path)
    assert code == 2 and "unknown" in err


@pytest.mark.parametrize(
    "argv, csv, needle",
    [
        (["--payload", "0:1", "--payload-frame", "nosuch"], None, "'nosuch' is not a link"),
        (["--payload", "-1:2"], None, "--payload"),
        (["--mass-scale", "1.1:0.9"], None, "--mass-scale"),
        ([], "t,joint1\n0,3\n1,3\n", "no column for joint 'joint2'"),
        ([], "t,joint1,joint2\n0,3,1.5\n0,3,1.5\n1,3,1.5\n", "strictly increasing"),
        ([], "t,joint1,joint2\n0,3,1.5\n1,9,1.5\n", "row 3: joint 'joint1' = 9 is outside its limits"),
    ],
)
def test_bad_scenarios_name_the_field_in_one_line(tmp_path, capsys, argv, csv, needle):
    if csv is not None:
        path = tmp_path / "bad.csv"
        path.write_text(csv)
        argv = [*argv, "--trajectory", str(path)]
    code, _, err = run(capsys, "tune", "--generations", "1", "--workers", "0", *argv)
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, err


def test_the_scenario_batch_equals_each_scenario_simulated_on_its_own(arm):
    scenarios = draw(arm, pidga.paper_task(), ScenarioSpace(payload=(0, 2), mass_scale=(0.9, 1.1), samples=2, moves=1))
    x = np.random.default_rng(3).uniform(0, 100, (5, 6))
    sim = pidga.SimConfig(record=False, integrals=("ise",))
    costs, _ = RobustCost(arm, scenarios, RobustConfig(), pidga.PIDConfig(), sim, Objective()).rows(x)
    for s_index, scenario in enumerate(scenarios):
        alone = pidga.simulate(
            variant_robot(arm, scenario.variant), pidga.Gains.from_vector(x, 2), scenario.task, None, sim
        )
        np.testing.assert_array_equal(costs[:, s_index], Objective()(alone))


def test_view_shows_the_nominal_scenario_beside_the_worst(tmp_path, capsys):
    html = tmp_path / "spread.html"
    code, out, err = run(capsys, "view", "--payload", "0:3", "--samples", "2", "--html", html)
    assert code == 0, err
    assert "worst of 3 scenarios" in out and html.stat().st_size > 10_000
    text = html.read_text()
    assert "nominal" in text and "worst: nominal task, model" in text


def test_listed_models_payload_offset_and_sinusoid_tasks(tmp_path, capsys, arm):
    path = tmp_path / "s.toml"
    path.write_text(
        "payload-com = [0.0, 0.0, 0.1]\n"
        "[[model]]\npayload = 1.5\npayload_com = [0.0, 0.0, 0.05]\n"
        "[[model]]\nmass_scale = 1.2\nfriction_scale = 2\n"
        "[[task]]\namplitude = [0.2, 0.1]\nfrequency = [0.5, 1.0]\nduration = 2\n"
        "[[task]]\ntarget = [1.5, 3.0]\n"
    )
    code, out, err = run(capsys, "simulate", "--scenarios", path)
    assert code == 0, err
    assert "task 1, model 1 (payload 1.5 kg)" in out and "task 2, model 2 (mass x1.2, friction x2)" in out
    # an offset payload weighs more on the joint than one at the joint's origin
    near = variant_robot(arm, ModelVariant(payload=1.5))
    far = variant_robot(arm, ModelVariant(payload=1.5, payload_com=(0.0, 0.0, 0.2)))
    q = np.array([np.pi / 2, 0.3])
    assert abs(far.gravity(q)[1]) > abs(near.gravity(q)[1])
    path.write_text("[[model]]\npayload = -1\n")
    code, _, err = run(capsys, "simulate", "--scenarios", path)
    assert code == 2 and "payload" in err and len(err.strip().splitlines()) == 1
