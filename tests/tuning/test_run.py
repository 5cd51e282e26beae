"""The library's run: checkpoints, exact resume and the optimizer interface, from Python."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import pidga
from pidga.optim.ga import GAConfig
from pidga.optim.optimizer import Optimizer, OptimizerResult
from pidga.tuning.config import TuneConfig
from pidga.tuning.tune import tune


def _config(generations: int, seed: int = 3) -> TuneConfig:
    preset = pidga.paper_preset()
    ga = GAConfig(population=8, max_generations=generations, stall_generations=0)
    return TuneConfig(lower=preset.lower, upper=preset.upper, ga=ga, seed=seed)


def _short_preset() -> pidga.Preset:
    from dataclasses import replace

    preset = pidga.paper_preset()
    return replace(preset, task=pidga.Task.step(preset.task.q0, preset.task.reference.target, 1.0))


def test_library_run_checkpoints_and_resumes_exactly(tmp_path):
    preset = _short_preset()
    straight = tune(preset, _config(6))
    out = tmp_path / "run"
    first = tune(preset, _config(6), out=out, callback=lambda opt: opt.generation >= 3)
    assert first.ga.generations == 3
    saved = json.loads((out / "checkpoint.json").read_text())
    assert saved["optimizer"]["name"] == "ga" and saved["optimizer"]["state"]["generation"] == 3
    assert (out / "results.json").is_file() and (out / "convergence.png").is_file()
    resumed = tune(preset, _config(6), out=out, resume=True)
    assert resumed.ga.generations == 6
    np.testing.assert_array_equal(resumed.best.gains.to_vector(), straight.best.gains.to_vector())
    np.testing.assert_array_equal(resumed.ga.best, straight.ga.best)
    assert resumed.ga.evaluations == straight.ga.evaluations
    assert {p.name for p in resumed.written} >= {"results.json", "joint_angles.png", "convergence.png"}


def test_checkpoints_are_throttled_but_the_last_state_always_lands(tmp_path, monkeypatch):
    import pidga.tuning.run as run_module

    writes: list[int] = []
    save = run_module.save_checkpoint

    def counting(directory, data):
        writes.append(data["optimizer"]["state"]["generation"])
        return save(directory, data)

    monkeypatch.setattr(run_module, "save_checkpoint", counting)
    monkeypatch.setattr(run_module, "CHECKPOINT_EVERY_S", 1e9)
    preset, out = _short_preset(), tmp_path / "run"
    tune(preset, _config(5), out=out)
    assert writes == [1, 5]  # the first generation, then the end of the run
    assert json.loads((out / "checkpoint.json").read_text())["optimizer"]["state"]["generation"] == 5
    writes.clear()
    stopped = tune(preset, _config(9), out=tmp_path / "stopped", callback=lambda opt: opt.generation >= 4)
    assert stopped.ga.generations == 4 and writes == [1, 4]


def test_resume_refuses_another_configuration(tmp_path):
    preset = _short_preset()
    out = tmp_path / "run"
    tune(preset, _config(2), out=out)
    with pytest.raises(pidga.ResumeError, match=r"config\.seed"):
        tune(preset, _config(2, seed=4), out=out, resume=True)
    with pytest.raises(pidga.ConfigError, match="resume"):
        tune(preset, _config(2), resume=True)


def test_out_that_is_a_file_is_refused_before_any_work(tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    with pytest.raises(pidga.ConfigError, match="exists and is not a folder"):
        tune(_short_preset(), _config(50), out=target)


@pytest.mark.parametrize(
    "change,match",
    [
        (lambda s: s.update(generation="many"), "generation"),
        (lambda s: s.update(population=s["population"][:3]), "population"),
        (lambda s: s["population"][0].__setitem__(0, 1e9), "outside the gain bounds"),
        (lambda s: s["population"][0].__setitem__(0, float("nan")), "non-finite"),
        (lambda s: s.update(rng={"bit_generator": "nope"}), "rng"),
        (lambda s: s.pop("history"), "history"),
        (lambda s: s.update(elapsed=None), "elapsed"),
    ],
)
def test_malformed_checkpoint_states_are_resume_errors(change, match):
    ga = pidga.GeneticAlgorithm(np.zeros(6), np.full(6, 100.0), GAConfig(population=6), np.random.default_rng(0))
    ga.tell(ga.ask(), np.arange(6.0))
    state = json.loads(json.dumps(ga.state()))
    change(state)
    fresh = pidga.GeneticAlgorithm(np.zeros(6), np.full(6, 100.0), GAConfig(population=6), np.random.default_rng(0))
    with pytest.raises(pidga.ResumeError, match=match):
        fresh.restore(state)


class RandomSearch:
    """A minimal optimizer written against the protocol only: uniform samples in the box."""

    name = "random-test"

    def __init__(self, lower, upper, budget, rng):
        self.lower, self.upper, self.budget, self.rng = lower, upper, budget, rng
        self.generation = self.evaluations = 0
        self.best_x, self.best, self.history = None, math.inf, []
        self._x = None

    def ask(self):
        if self._x is None:
            self._x = self.rng.uniform(self.lower, self.upper, (10, self.lower.size))
        return self._x

    def tell(self, x, costs):
        costs = np.where(np.isnan(costs), np.inf, costs)
        i = int(np.argmin(costs))
        if costs[i] < self.best:
            self.best, self.best_x = float(costs[i]), x[i].copy()
        self.generation += 1
        self.evaluations += len(x)
        self.history.append(self.best)
        self._x = None

    def stop(self):
        return self.evaluations >= self.budget

    @property
    def best_cost(self):
        return self.best

    @property
    def result(self):
        h = np.array(self.history)
        return OptimizerResult(
            self.best_x, self.best, self.generation, self.evaluations, False, 0, "budget", h, h, h,
            np.tile(self.best_x, (len(h), 1)), 0.0,
        )  # fmt: skip

    def state(self):
        return {}

    def restore(self, state):
        pass


def test_another_optimizer_plugs_into_tune():
    preset = _short_preset()
    config = _config(1)
    opt = RandomSearch(config.lower.ravel(), config.upper.ravel(), 30, np.random.default_rng(0))
    members = [m for m in dir(Optimizer) if not m.startswith("_")] + ["name", "generation", "evaluations"]
    assert all(hasattr(opt, m) for m in members)
    result = tune(preset, config, optimizer=opt)
    assert result.optimizer == "random-test" and result.ga.evaluations == 30
    assert result.best.cost == pytest.approx(opt.best, rel=1e-12)
