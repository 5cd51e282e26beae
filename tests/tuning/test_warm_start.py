"""A robust CMA-ES run begins at the nominal optimum (pidga.tuning.warm_start)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

import pidga
from pidga.exceptions import ConfigError
from pidga.optim.cmaes import CMAES, CMAESConfig
from pidga.tuning import warm_start
from pidga.tuning.config import TuneConfig
from pidga.tuning.constraints import Constraints
from pidga.tuning.robust import RobustConfig
from pidga.tuning.scenarios import ScenarioSpace
from pidga.tuning.tune import make_cost, new_optimizer, tune


def _preset() -> pidga.Preset:
    preset = pidga.paper_preset()
    return replace(preset, task=pidga.Task.step(preset.task.q0, preset.task.reference.target, 1.0))


def _config(preset: pidga.Preset, warm: bool = True) -> TuneConfig:
    space = ScenarioSpace(payload=(0.0, 2.0), samples=2, seed=3)
    robust = RobustConfig(space, "worst", constraints=Constraints(max_overshoot=10.0), warm_start=warm)
    return TuneConfig(preset.lower, preset.upper, robust=robust, stability="off",
                      optimizer=CMAESConfig(population=8, max_generations=5, stall_generations=0))  # fmt: skip


def test_start_at_places_the_first_run_and_only_before_it_begins():
    lower, upper = np.zeros(4), np.array([1.0, 2.0, 4.0, 8.0])
    opt = CMAES(lower, upper, CMAESConfig(population=6), np.random.default_rng(0))
    x = np.array([0.25, 1.5, 1.0, 6.0])
    with pytest.raises(ConfigError, match="sigma0"):
        opt.start_at(x, 0.0)
    with pytest.raises(ConfigError, match="4 finite gains"):
        opt.start_at(x[:3], 0.1)
    opt.start_at(x, 0.05, {"from": "test"})
    np.testing.assert_allclose(opt._es.mean, x / upper)
    assert opt._es.sigma == 0.05 and opt.start == {"from": "test"}
    samples = opt.ask()
    assert np.all(np.abs(samples / upper - x / upper) < 0.5)  # around the start, not anywhere
    with pytest.raises(ConfigError, match="before the first generation"):
        opt.start_at(x, 0.1)


def test_the_robust_run_begins_where_the_nominal_tune_ends():
    preset = _preset()
    config = _config(preset)
    result = tune(preset, config)
    start = result.robust["warm_start"]  # type: ignore[index]
    # The nominal phase on its own: the same gains, cost and generations.
    phase = warm_start.nominal_config(config)
    assert phase.robust is None and phase.optimizer.restarts == 0 and phase.optimizer.max_generations == 5
    opt = new_optimizer(phase)
    alone = warm_start.nominal_start(make_cost(preset.robot, preset.task, phase), opt)
    assert start["gains"] == alone.gains.tolist() and start["cost"] == alone.cost
    assert start["generations"] == alone.generations == 5 and start["sigma0"] == warm_start.SIGMA0
    cold = tune(preset, _config(preset, warm=False))
    assert cold.robust["warm_start"] is None  # type: ignore[index]
    assert not np.array_equal(cold.ga.best, result.ga.best)


def test_the_command_line_says_so_and_cold_start_turns_it_off(tmp_path, capsys):
    from pidga.cli import main

    common = ["tune", "--payload", "0:2", "--samples", "2", "--optimizer", "cmaes", "--generations", "3",
              "--population", "6", "--duration", "0.5", "--no-replay"]  # fmt: skip
    assert main([*common, "--out", str(tmp_path / "warm")]) == 0
    assert "begun at the nominal optimum: 3 generations on the nominal task" in capsys.readouterr().out
    assert "begun at the nominal optimum (3 generations" in (tmp_path / "warm" / "report.html").read_text()
    warm = json.loads((tmp_path / "warm" / "results.json").read_text())
    assert warm["robust"]["warm_start"]["generations"] == 3
    assert main([*common, "--out", str(tmp_path / "cold"), "--cold-start", "--quiet"]) == 0
    cold = json.loads((tmp_path / "cold" / "results.json").read_text())
    assert cold["robust"]["warm_start"] is None
    assert "nominal optimum" not in capsys.readouterr().out
