"""CMA-ES, differential evolution and random search beside the GA, on one interface."""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import numpy as np
import pytest

import pidga
from pidga.optim.ga import GAConfig
from pidga.optim.methods import CMAESConfig, DEConfig, RandomConfig, make_optimizer
from pidga.optim.optimizer import minimize
from pidga.optim.space import UnitSpace, finite_costs
from pidga.tuning.config import TuneConfig
from pidga.tuning.tune import tune

LO, HI = np.full(6, -5.0), np.full(6, 5.0)


def sphere(x: np.ndarray) -> np.ndarray:
    return np.sum((x - 1.5) ** 2, axis=1)


def rosenbrock(x: np.ndarray) -> np.ndarray:
    return np.sum(100 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1 - x[:, :-1]) ** 2, axis=1)


CONFIGS = {
    "cmaes": CMAESConfig(max_evaluations=8000, stall_generations=0),
    "de": DEConfig(max_evaluations=30000, stall_generations=0, population=30),
    "de-best": DEConfig(strategy="current-to-best1bin", max_evaluations=30000, stall_generations=0, population=30),
}


@pytest.mark.parametrize("name", list(CONFIGS))
@pytest.mark.parametrize("function,optimum,tol", [(sphere, 1.5, 1e-4), (rosenbrock, 1.0, 1e-2)])
def test_reaches_the_known_optimum_in_6d(name, function, optimum, tol):
    result = minimize(function, make_optimizer(CONFIGS[name], LO, HI, np.random.default_rng(1)))
    np.testing.assert_allclose(result.x, optimum, atol=tol)
    assert result.cost < 1e-6
    assert np.all(result.x >= LO) and np.all(result.x <= HI)


def test_random_search_is_a_floor_that_improves_with_budget():
    small = minimize(sphere, make_optimizer(RandomConfig(max_evaluations=200), LO, HI, np.random.default_rng(0)))
    large = minimize(sphere, make_optimizer(RandomConfig(max_evaluations=20000), LO, HI, np.random.default_rng(0)))
    assert large.cost < small.cost < sphere(np.zeros((1, 6)))[0]
    lhs = make_optimizer(RandomConfig(sampling="lhs", population=10), LO, HI, np.random.default_rng(0))
    x = lhs.ask()
    u = (x - LO) / (HI - LO)
    assert all(sorted(np.floor(u[:, k] * 10).astype(int)) == list(range(10)) for k in range(6))  # one per stratum


@pytest.mark.parametrize("config", [CMAESConfig(), DEConfig(), RandomConfig(), GAConfig()])
def test_nan_and_infinite_costs_count_as_worst(config):
    opt = make_optimizer(config, LO, HI, np.random.default_rng(0))
    x = opt.ask()
    costs = sphere(x)
    costs[0], costs[1], costs[2] = np.nan, np.inf, -np.inf
    opt.tell(x, costs)
    assert np.isfinite(opt.best_cost) and opt.best_cost == pytest.approx(np.min(costs[3:]))


def test_finite_costs_and_unit_space():
    np.testing.assert_array_equal(finite_costs(np.array([1.0, np.nan, 3.0])), [1.0, 7.0, 3.0])
    space = UnitSpace(np.zeros(2), np.array([100.0, 10.0]), log_scale=True)
    u = np.array([[0.0, 1.0], [0.5, 0.25]])
    np.testing.assert_allclose(space.to_unit(space.to_box(u)), u, atol=1e-12)
    assert space.to_box(np.array([1 / 3, 2 / 3]))[0] == pytest.approx(100 * 9 / 999)


def _short_preset() -> pidga.Preset:
    preset = pidga.paper_preset()
    return replace(preset, task=pidga.Task.step(preset.task.q0, preset.task.reference.target, 0.5))


OPTIMIZER_RUNS = {
    "ga": None,
    "cmaes": CMAESConfig(max_generations=8, stall_generations=0, restarts=1),
    "de": DEConfig(population=8, max_generations=6, stall_generations=0),
    "random": RandomConfig(population=8, max_generations=6, stall_generations=0, sampling="lhs"),
}


@pytest.mark.parametrize("name", list(OPTIMIZER_RUNS))
def test_same_seed_same_result_serial_distributed_and_resumed(name, tmp_path):
    preset = _short_preset()
    config = TuneConfig(
        preset.lower, preset.upper, ga=GAConfig(population=8, max_generations=6), optimizer=OPTIMIZER_RUNS[name]
    )
    serial = tune(preset, config)
    assert serial.optimizer == name
    with ThreadPoolExecutor(2) as pool:
        spread = tune(preset, config, executor=pool, chunks=3)
    np.testing.assert_array_equal(serial.ga.best, spread.ga.best)
    out = tmp_path / name
    first = tune(preset, config, out=out, callback=lambda opt: opt.generation >= 3)
    assert first.ga.generations == 3
    state = json.loads((out / "checkpoint.json").read_text())
    assert state["optimizer"]["name"] == name
    resumed = tune(preset, config, out=out, resume=True)
    np.testing.assert_array_equal(resumed.ga.best, serial.ga.best)
    np.testing.assert_array_equal(resumed.best.gains.to_vector(), serial.best.gains.to_vector())
    assert resumed.ga.evaluations == serial.ga.evaluations


def test_resume_refuses_another_optimizer(tmp_path):
    preset = _short_preset()
    ga = TuneConfig(preset.lower, preset.upper, ga=GAConfig(population=8, max_generations=2))
    tune(preset, ga, out=tmp_path)
    with pytest.raises(pidga.ResumeError, match="optimizer"):
        tune(preset, replace(ga, optimizer=DEConfig(population=8, max_generations=2)), out=tmp_path, resume=True)


def test_malformed_cmaes_state_is_a_resume_error():
    opt = make_optimizer(CMAESConfig(), LO, HI, np.random.default_rng(0))
    x = opt.ask()
    opt.tell(x, sphere(x))
    state = json.loads(json.dumps(opt.state()))
    state["runs"][0]["costs"].append([1.0, 2.0])
    fresh = make_optimizer(CMAESConfig(), LO, HI, np.random.default_rng(0))
    with pytest.raises(pidga.ResumeError, match="runs"):
        fresh.restore(state)


@pytest.mark.parametrize(
    "factory,field",
    [
        (lambda: DEConfig(f=3.0), "f"),
        (lambda: DEConfig(strategy="best2"), "strategy"),
        (lambda: CMAESConfig(sigma0=0), "sigma0"),
        (lambda: RandomConfig(sampling="sobol"), "sampling"),
    ],
)
def test_bad_settings_name_the_field(factory, field):
    with pytest.raises(pidga.ConfigError, match=field):
        factory()


def test_compare_command(tmp_path, capsys):
    from pidga.cli import main

    out = tmp_path / "cmp"
    code = main(["compare", "--duration", "0.5", "--budget", "60", "--seeds", "2", "--out", str(out), "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and set(data["methods"]) == {"ga", "cmaes", "de", "random"}
    assert (out / "comparison.png").stat().st_size > 10_000 and (out / "comparison.json").is_file()
    assert data["reference"] <= min(m["final_cost_median"] for m in data["methods"].values())
    report = (out / "report.html").read_text()  # a report, as every run writes
    assert "data:image/png;base64" in report and "evals to 1% (best/median/worst)" in report
    for row in data["methods"].values():  # 'reached k/n' and the evaluations agree
        assert (row["evals_to_1pct_best"] is None) == (row["reached_1pct"] == 0)
    code = main(["compare", "--optimizers", "ga,pso"])
    assert code == 2 and "pso" in capsys.readouterr().err


def test_pycma_starts_without_scipy_stats_and_leaves_it_importable():
    """pidga imports pycma without scipy.stats (a second of start-up) and scipy.stats imports
    as usual afterwards; pycma's own Kendall tau stands in for scipy's."""
    import subprocess
    import sys

    code = (
        "import sys; from pidga.optim.cmaes import _cma; cma = _cma();"
        "assert 'scipy.stats' not in sys.modules, 'scipy.stats imported';"
        "import scipy.stats; from cma.fitness_models import _kendalltau;"
        "print(round(float(_kendalltau([1, 2, 3, 4], [1, 3, 2, 4])[0]), 6), cma.__name__)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["0.666667", "cma"]
