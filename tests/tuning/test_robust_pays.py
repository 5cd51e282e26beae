"""Robust gains against plain-URDF gains on a stand-in arm: a payload inside the robust range
and armature pidga is not told (issue: robust gains for 0-2 kg lost to gains tuned for no
payload at all, because the margin screen asked the full margins of the 2 kg model too)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import pidga
from pidga.deploy.standin import StandIn, standin_robot
from pidga.optim.methods import CMAESConfig
from pidga.sim.metrics import compute_metrics
from pidga.tuning.config import TuneConfig
from pidga.tuning.robust import RobustConfig
from pidga.tuning.scenarios import ScenarioSpace


@pytest.fixture(scope="module")
def case():
    preset = pidga.paper_preset()
    task = pidga.Task.step(preset.task.q0, preset.task.reference.target, 1.0)
    preset = replace(preset, task=task)
    robot = preset.robot
    truth = StandIn(armature=(0.02, 0.01), damping=tuple(robot.damping), friction=tuple(robot.friction), payload=1.2)
    real = standin_robot(robot, truth)
    # Bounds wide enough that the gains are not all on the paper's [0, 100] box.
    lower, upper = np.zeros((2, 3)), np.array([[5000.0, 500.0, 500.0]] * 2)
    search = CMAESConfig(population=10, max_generations=150, stall_generations=0)
    plain = TuneConfig(lower=lower, upper=upper, optimizer=search, stability="margins", seed=0)
    space = ScenarioSpace(payload=(0.0, 2.0), samples=3, seed=0)
    robust = replace(plain, robust=RobustConfig(space))
    return preset, real, plain, robust


def _ise(robot, gains, task):
    result = pidga.simulate(robot, gains, task, pidga.PIDConfig(), pidga.SimConfig(record=True))
    return float(compute_metrics(result).ise.sum())


def test_robust_gains_do_at_least_as_well_as_plain_ones_on_the_real_arm(case):
    """Measured: 0.10961 against 0.10978 (plain); the Panda figures are in docs/robust.md."""
    preset, real, plain, robust = case
    g_plain = pidga.tune(preset, plain).best.gains
    g_robust = pidga.tune(preset, robust).best.gains
    assert _ise(real, g_robust, preset.task) <= _ise(real, g_plain, preset.task)


def test_margins_on_the_nominal_model_only_by_default(case):
    """The screen asks the margins of the nominal model and stability of every scenario model;
    margins_on='every' asks the margins of every one (and the verdict says on how many)."""
    from pidga.analysis.screen import Screen
    from pidga.tuning.robust import RobustCost
    from pidga.tuning.scenarios import draw

    preset, _, _, robust = case
    assert robust.robust.margins_on == "nominal" and robust.robust.margin_models == 1
    assert replace(robust.robust, margins_on="every").margin_models is None
    scenarios = draw(preset.robot, preset.task, robust.robust.space)
    models = RobustCost(preset.robot, scenarios, robust.robust, pidga.PIDConfig(), pidga.SimConfig(),
                        pidga.Objective()).models  # fmt: skip
    x = np.random.default_rng(0).uniform(preset.lower.ravel(), preset.upper.ravel(), (16, 6))
    nominal = Screen(models[0], preset.task, margins=True)(x)
    first = Screen(models, preset.task, margins=True, margin_models=1)(x)
    every = Screen(models, preset.task, margins=True)(x)
    both = first.stable
    np.testing.assert_array_equal(first.phase_margin[both], nominal.phase_margin[both])
    assert np.all(every.phase_margin[both] <= first.phase_margin[both])
    with pytest.raises(pidga.ConfigError, match="margins_on"):
        RobustConfig(margins_on="all")


def test_the_report_says_what_robustness_bought():
    from pidga.cli.tune_report import bought

    row = {"nominal": 1.0, "mean": 2.0, "feasible": True}
    robust = {"summary": {"tuned": {**row, "worst": 3.0}, "tuned on nominal": {**row, "worst": 4.0}},
              "holdout": {"tuned": {**row, "worst": 3.6}, "tuned on nominal": {**row, "worst": 4.5}}}  # fmt: skip
    assert bought(robust) == [
        "what robustness bought: robust gains: held-out worst 3.6; nominal gains: 4.5 (20 % lower)"
    ]
    robust["holdout"] = None
    assert bought(robust)[0].endswith("scenario worst 3; nominal gains: 4 (25 % lower)")
    assert bought({"summary": {"tuned": {**row, "worst": 3.0}}}) == []  # no nominal tune: nothing said


def test_compare_nominal_prints_the_line(capsys):
    from pidga.cli import main

    code = main(["tune", "--payload", "0:2", "--samples", "2", "--holdout", "1", "--compare-nominal",
                 "--generations", "3", "--population", "6", "--no-replay"])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0 and "what robustness bought: robust gains: held-out worst" in out
