from __future__ import annotations

import numpy as np
import pytest

import pidga
from pidga.optim.ga import GAConfig
from pidga.tuning.config import TuneConfig
from pidga.tuning.objective import Objective
from pidga.tuning.presets import PAPER_GA
from pidga.tuning.tune import tune


def _config(preset, generations, seed=0, **kw):
    return TuneConfig(lower=preset.lower, upper=preset.upper, seed=seed, ga=GAConfig(max_generations=generations), **kw)


def test_paper_tuning_beats_the_papers_gains():
    preset = pidga.paper_preset()
    result = tune(preset, _config(preset, 40))
    paper = pidga.simulate(preset.robot, pidga.Gains.from_vector(PAPER_GA), preset.task).ise[0]
    assert result.best.cost < paper
    assert result.best.cost < result.baselines[0].cost  # PID1
    assert result.baselines[0].label == "PID1"
    assert np.all(result.best.gains.kp <= 100) and np.all(result.best.gains.kp >= 0)
    assert result.ga.evaluations == 20 + 39 * 18
    # The reported cost is the ISE of the reported gains on the task.
    again = pidga.simulate(preset.robot, result.best.gains, preset.task).ise[0]
    assert result.best.cost == pytest.approx(again, rel=1e-12)


def test_same_seed_same_tuning():
    preset = pidga.paper_preset()
    a = tune(preset, _config(preset, 5, seed=11))
    b = tune(preset, _config(preset, 5, seed=11))
    np.testing.assert_array_equal(a.best.gains.to_vector(), b.best.gains.to_vector())


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_example_robot_tuning_beats_default_baseline_within_limits(name):
    robot = pidga.load_robot(name)
    preset = pidga.robot_preset(robot)
    result = tune(preset, _config(preset, 8))
    assert result.best.cost < result.baselines[0].cost
    peaks = [result.best.metrics["joints"][j]["peak_torque"] for j in robot.joint_names]
    assert np.all(np.array(peaks) <= robot.effort_limit + 1e-9)


def test_objective_penalties_and_divergence_grading():
    robot = pidga.paper_robot()
    task = pidga.paper_task()
    gains = pidga.Gains.from_vector(np.array([[30, 20, 12, 32, 30, 22], [1e6, 0, 1e6, 1e6, 0, 1e6]]))
    res = pidga.simulate(robot, gains, task, pidga.PIDConfig(saturate=False), pidga.SimConfig(record=False))
    plain = Objective()(res)
    assert plain[0] == pytest.approx(res.ise[0])
    assert 1e6 < plain[1] <= 2e6  # diverged, graded by survival
    with_effort = Objective(effort_weight=1e-3)(res)
    assert with_effort[0] > plain[0]
    with_os = Objective(overshoot_weight=0.01)(res)
    assert with_os[0] > plain[0]
    # Two failures: the one that survived longer costs less.
    early = pidga.SimResult(
        **{**res.__dict__, "diverged_time": np.array([0.0, 0.01]), "diverged": np.array([True, True])}
    )
    late = pidga.SimResult(
        **{**res.__dict__, "diverged_time": np.array([0.0, 4.0]), "diverged": np.array([True, True])}
    )
    assert Objective()(late)[1] < Objective()(early)[1]


def test_objective_rejects_unknown_metric():
    with pytest.raises(pidga.ConfigError, match="objective: must be one of ise, iae, itae, itse"):
        Objective(metric="mse")


def test_bounds_shape_and_order_checked():
    preset = pidga.paper_preset()
    with pytest.raises(pidga.ConfigError, match="low 5 > high 1"):
        TuneConfig(lower=np.full((2, 3), 5.0), upper=np.ones((2, 3)))
    with pytest.raises(pidga.ConfigError, match="bounds"):
        tune(preset, TuneConfig(lower=np.zeros((3, 3)), upper=np.ones((3, 3))))
