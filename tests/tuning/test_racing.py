"""Scenario racing on an active set: the GA keeps the same individuals with the same costs as
when every individual is simulated on every scenario, for fewer rollouts."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

import pidga
from pidga.optim.ga import GAConfig, GeneticAlgorithm
from pidga.tuning.config import TuneConfig
from pidga.tuning.constraints import Constraints
from pidga.tuning.objective import Objective
from pidga.tuning.racing import RacedCost
from pidga.tuning.robust import RobustConfig, RobustCost
from pidga.tuning.scenarios import ScenarioSpace, draw
from pidga.tuning.tune import make_cost, tune


def _preset() -> pidga.Preset:
    preset = pidga.paper_preset()
    return replace(preset, task=pidga.Task.step(preset.task.q0, preset.task.reference.target, 1.0))


def _robust(aggregate: str, alpha: float = 0.3, **kw: object) -> RobustConfig:
    space = ScenarioSpace(payload=(0.0, 2.0), mass_scale=(0.8, 1.2), samples=3, moves=1, seed=2)
    constraints = Constraints(max_overshoot=8.0)
    return RobustConfig(space, aggregate, alpha, constraints, **kw)  # type: ignore[arg-type]


@pytest.mark.parametrize("aggregate", ["cvar", "worst", "mean"])
def test_the_kept_individuals_and_their_costs_are_the_full_evaluations(aggregate):
    """A GA driven by the full cost: at every generation the raced cost of the same candidates
    keeps the same individuals (the GA's elites) with bit-identical costs, and tells every other
    one a lower bound of its full cost that ranks it below them."""
    preset = _preset()
    config = _robust(aggregate)
    sim = pidga.SimConfig(record=False, integrals=("ise",))
    scenarios = draw(preset.robot, preset.task, config.space)
    assert len(scenarios) == 8
    full = RobustCost(preset.robot, scenarios, config, pidga.PIDConfig(), sim, Objective())
    ga = GeneticAlgorithm(preset.lower.ravel(), preset.upper.ravel(), GAConfig(population=12, elitism=2),
                          np.random.default_rng(5))  # fmt: skip
    raced = RacedCost(full, keep=2)
    for _ in range(8):
        x = ga.ask()
        exact = full(x)
        keys = raced(x)
        ga.tell(x, exact)
        simulated = keys == exact
        assert np.all(keys <= exact * (1 + 1e-12))
        # The GA's elites (the best two of everything seen) are the raced cost's kept ones.
        np.testing.assert_array_equal(raced.kept, ga.costs[:2])
        # Whatever was not simulated everywhere ranks behind the kept individuals.
        assert np.all(keys[~simulated] > raced.kept[-1])
    assert raced.rollouts < raced.full_rollouts


def test_a_raced_search_keeps_elites_whose_costs_are_the_full_ones():
    """The GA searching on the raced cost: its best individual's cost, generation by
    generation, is the full evaluation of that individual."""
    preset = _preset()
    config = TuneConfig(preset.lower, preset.upper, ga=GAConfig(population=10, max_generations=6, stall_generations=0),
                        robust=_robust("cvar"), stability="off")  # fmt: skip
    cost = make_cost(preset.robot, preset.task, config)
    assert isinstance(cost, RacedCost)
    scenarios = draw(preset.robot, preset.task, config.robust.space)  # type: ignore[union-attr]
    sim = pidga.SimConfig(record=False, integrals=("ise",))
    full = RobustCost(preset.robot, scenarios, config.robust, pidga.PIDConfig(), sim, Objective())  # type: ignore[arg-type]
    ga = GeneticAlgorithm(preset.lower.ravel(), preset.upper.ravel(), config.ga, np.random.default_rng(1))
    while not ga.stop():
        x = ga.ask()
        ga.tell(x, cost(x))
        np.testing.assert_array_equal(full(ga.population[:2]), ga.costs[:2])
    assert 0 < cost.rollouts < cost.full_rollouts


def test_racing_is_the_default_and_every_scenario_turns_it_off():
    preset = _preset()
    base = TuneConfig(preset.lower, preset.upper, robust=_robust("cvar"), stability="off")
    assert isinstance(make_cost(preset.robot, preset.task, base), RacedCost)
    off = replace(base, robust=_robust("cvar", racing=False))
    assert isinstance(make_cost(preset.robot, preset.task, off), RobustCost)
    # Another optimizer than the GA (its selection reads every rank): every scenario.
    from pidga.optim.methods import CMAESConfig

    assert isinstance(make_cost(preset.robot, preset.task, replace(base, optimizer=CMAESConfig())), RobustCost)


def test_a_raced_run_resumes_exactly(tmp_path):
    """The active set and the kept costs are in the checkpoint: interrupted and resumed, the
    run ends where an uninterrupted one does."""
    preset = _preset()
    config = TuneConfig(preset.lower, preset.upper, ga=GAConfig(population=8, max_generations=6, stall_generations=0),
                        robust=_robust("worst"), stability="off")  # fmt: skip
    straight = tune(preset, config)
    out = tmp_path / "run"
    tune(preset, config, out=out, callback=lambda opt: opt.generation >= 3)
    saved = json.loads((out / "checkpoint.json").read_text())
    assert saved["racing"]["active"][0] == 0 and len(saved["racing"]["kept"]) == 2
    resumed = tune(preset, config, out=out, resume=True)
    np.testing.assert_array_equal(resumed.ga.best, straight.ga.best)
    np.testing.assert_array_equal(resumed.best.gains.to_vector(), straight.best.gains.to_vector())
    assert resumed.screening == straight.screening
    assert straight.screening["scenario_rollouts"] < straight.screening["scenario_rollouts_full"]  # type: ignore[index,operator]


def test_a_checkpoint_without_its_racing_state_is_refused(tmp_path):
    preset = _preset()
    config = TuneConfig(preset.lower, preset.upper, ga=GAConfig(population=8, max_generations=3, stall_generations=0),
                        robust=_robust("worst"), stability="off")  # fmt: skip
    out = tmp_path / "run"
    tune(preset, config, out=out, callback=lambda opt: opt.generation >= 1)
    path = out / "checkpoint.json"
    data = json.loads(path.read_text())
    data["racing"]["active"] = [99]
    path.write_text(json.dumps(data))
    with pytest.raises(pidga.ResumeError, match="racing"):
        tune(preset, config, out=out, resume=True)
    del data["racing"]
    path.write_text(json.dumps(data))
    with pytest.raises(pidga.ResumeError, match="racing state"):
        tune(preset, config, out=out, resume=True)
