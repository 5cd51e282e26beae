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
    raced = RacedCost(full, keep=2, early=True)  # racing inside rollouts too: the same elites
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
    assert raced.stopped > 0  # rows ruled out inside their rollouts, the elites exact all the same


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
    # CMA-ES races with the update that reads only its μ best ranks; the active update, which
    # reads every rank, sees every scenario.
    from pidga.optim.methods import CMAESConfig

    raced = make_cost(preset.robot, preset.task, replace(base, optimizer=CMAESConfig(population=10, active=False)))
    assert isinstance(raced, RacedCost) and raced.keep == 5 and not raced.carry
    active = replace(base, optimizer=CMAESConfig(active=True))
    assert isinstance(make_cost(preset.robot, preset.task, active), RobustCost)
    # tune() makes active=None the racing update for a robust run, and leaves a nominal one alone.
    from pidga.tuning.tune import resolve_optimizer

    assert resolve_optimizer(preset, replace(base, optimizer=CMAESConfig())).optimizer.active is False
    assert resolve_optimizer(preset, replace(base, optimizer=CMAESConfig(), robust=None)).optimizer.active is None


@pytest.mark.parametrize("aggregate", ["worst", "cvar"])
def test_raced_cmaes_takes_the_full_evaluations_steps(aggregate):
    """CMA-ES (μ-only update) told raced costs asks the same candidates, generation by
    generation, as the same CMA-ES told every candidate's full cost, and its μ selected
    candidates carry their full costs, in the same order; the others rank behind them."""
    from pidga.optim.methods import CMAESConfig

    preset = _preset()
    config = _robust(aggregate)
    sim = pidga.SimConfig(record=False, integrals=("ise",))
    scenarios = draw(preset.robot, preset.task, config.space)
    full = RobustCost(preset.robot, scenarios, config, pidga.PIDConfig(), sim, Objective())
    settings = CMAESConfig(population=10, active=False, max_generations=100)
    lo, hi = preset.lower.ravel(), preset.upper.ravel()
    plain, racing = (settings.make(lo, hi, np.random.default_rng(3)) for _ in range(2))
    raced = RacedCost(full, keep=plain.selected, carry=False, early=True)
    for _ in range(8):
        x = plain.ask()
        np.testing.assert_array_equal(racing.ask(), x)
        exact, keys = full(x), raced(x)
        mu = plain.selected
        order = np.argsort(exact, kind="stable")
        np.testing.assert_array_equal(keys[order[:mu]], exact[order[:mu]])
        assert np.all(keys[order[mu:]] > exact[order[mu - 1]])
        assert np.all(keys <= exact * (1 + 1e-12))
        plain.tell(x, exact)
        racing.tell(x, keys)
    np.testing.assert_array_equal(racing.ask(), plain.ask())
    assert raced.rollouts < raced.full_rollouts


@pytest.mark.parametrize(("aggregate", "carry"), [("cvar", True), ("mean", True), ("worst", False), ("cvar", False)])
def test_stopping_rows_inside_their_rollouts_keeps_the_selection_and_its_costs(aggregate, carry):
    """Racing inside rollouts on and off, on the same batches: the same rows simulated
    everywhere with bit-identical keys, every other row told a bound of its full cost that
    ranks it behind them; and some rows stopped early."""
    preset = _preset()
    config = _robust(aggregate)
    sim = pidga.SimConfig(record=False, integrals=("ise",))
    scenarios = draw(preset.robot, preset.task, config.space)
    full = RobustCost(preset.robot, scenarios, config, pidga.PIDConfig(), sim, Objective())
    rng = np.random.default_rng(11)
    lo, hi = preset.lower.ravel(), preset.upper.ravel()
    whole, early = (RacedCost(full, keep=3, carry=carry, early=flag) for flag in (False, True))
    for _ in range(5):
        x = lo + (hi - lo) * rng.random((12, len(lo)))
        exact, a, b = full(x), whole(x), early(x)
        np.testing.assert_array_equal(early.kept, whole.kept)
        chosen = exact <= whole.kept[-1]  # this batch's rows among the kept ones
        np.testing.assert_array_equal(a[chosen], exact[chosen])
        np.testing.assert_array_equal(b[chosen], exact[chosen])
        assert np.all(b <= exact * (1 + 1e-12))
        assert np.all(b[~chosen] > whole.kept[-1])
    assert whole.stopped == 0
    # With the GA's carried elites the threshold is known from the first round; a comma selection
    # knows it only once `keep` rows are simulated everywhere (few rows are stopped after that).
    assert early.stopped > 0 or not carry


@pytest.mark.parametrize("method", ["ga", "cmaes"])
def test_a_raced_run_resumes_exactly(tmp_path, method):
    """The active set and the kept costs are in the checkpoint: interrupted and resumed, the
    run ends where an uninterrupted one does."""
    from pidga.optim.methods import CMAESConfig

    preset = _preset()
    config = TuneConfig(preset.lower, preset.upper, ga=GAConfig(population=8, max_generations=6, stall_generations=0),
                        robust=_robust("worst"), stability="off")  # fmt: skip
    if method == "cmaes":
        config = replace(config, optimizer=CMAESConfig(population=8, max_generations=6, stall_generations=0))
    straight = tune(preset, config)
    out = tmp_path / "run"
    tune(preset, config, out=out, callback=lambda opt: opt.generation >= 3)
    saved = json.loads((out / "checkpoint.json").read_text())
    assert saved["racing"]["active"][0] == 0
    assert len(saved["racing"]["kept"]) == (2 if method == "ga" else 4)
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
