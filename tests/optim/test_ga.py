from __future__ import annotations

import numpy as np
import pytest

from pidga.exceptions import ConfigError
from pidga.optim.ga import (
    BlendCrossover,
    GAConfig,
    GaussianMutation,
    GeneticAlgorithm,
    PolynomialMutation,
    Rank,
    Roulette,
    SBXCrossover,
    Tournament,
    minimize,
)


def sphere(x: np.ndarray) -> np.ndarray:
    return np.sum((x - 1.5) ** 2, axis=1)


def shifted_rastrigin(x: np.ndarray) -> np.ndarray:
    z = x - 0.7
    return 10 * z.shape[1] + np.sum(z**2 - 10 * np.cos(2 * np.pi * z), axis=1)


def run(cost, d=4, seed=0, **kw):
    lower, upper = np.full(d, -5.0), np.full(d, 5.0)
    cfg = GAConfig(**{"population": 40, "max_generations": 300, "stall_generations": 0, **kw})
    return minimize(cost, GeneticAlgorithm(lower, upper, cfg, rng=np.random.default_rng(seed)))


def test_sphere_reaches_optimum():
    res = run(sphere)
    assert res.cost < 1e-4
    np.testing.assert_allclose(res.x, 1.5, atol=1e-2)


@pytest.mark.parametrize(
    "ops",
    [
        {"selection": Tournament(3), "crossover": SBXCrossover(), "mutation": PolynomialMutation()},
        {"selection": Rank(), "crossover": BlendCrossover(), "mutation": GaussianMutation(0.05)},
        {"selection": Roulette(), "crossover": BlendCrossover(0.3), "mutation": PolynomialMutation(10)},
    ],
)
def test_every_operator_combination_optimises(ops):
    assert run(sphere, **ops).cost < 1e-2


def test_shifted_rastrigin_reaches_global_basin():
    res = run(shifted_rastrigin, d=3, population=60, max_generations=400)
    assert res.cost < 1.0  # the next-best local minima cost about 1 each
    np.testing.assert_allclose(res.x, 0.7, atol=0.1)


def test_same_seed_same_result_different_seed_differs():
    a, b, c = run(sphere, seed=3), run(sphere, seed=3), run(sphere, seed=4)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.best, b.best)
    assert not np.array_equal(a.best, c.best)


def test_elitism_never_loses_the_best():
    res = run(shifted_rastrigin, d=5, max_generations=100)
    assert np.all(np.diff(res.best) <= 0)


def test_bounds_never_violated():
    lower, upper = np.array([0.0, -1.0, 10.0]), np.array([1.0, 1.0, 10.0])  # last gene fixed
    ga = GeneticAlgorithm(lower, upper, GAConfig(population=30, mutation_prob=1.0), rng=np.random.default_rng(0))
    for _ in range(50):
        x = ga.ask()
        assert np.all(x >= lower) and np.all(x <= upper)
        ga.tell(x, -np.sum(x, axis=1))  # pushes towards the upper bounds


def test_nan_and_inf_costs_count_as_worst():
    def cost(x):
        c = sphere(x)
        c[x[:, 0] > 0] = np.nan
        c[x[:, 1] > 2] = np.inf
        return c

    res = run(cost)
    assert np.isfinite(res.cost) and res.x[0] <= 0 and res.x[1] <= 2
    assert np.all(np.isfinite(res.mean))


def test_stall_stops_and_reports_convergence_generation():
    res = run(sphere, stall_generations=20, tolerance=1e-3, max_generations=1000)
    assert res.converged and res.stop_reason == "stall"
    assert res.generations == res.converged_generation + 20
    assert res.evaluations == 40 + (res.generations - 1) * 38


def test_target_cost_and_time_limit():
    res = run(sphere, target_cost=0.5)
    assert res.stop_reason == "target" and res.cost <= 0.5 and res.converged
    slow = run(sphere, max_time=1e-9, max_generations=10**6)
    assert slow.stop_reason == "max_time" and slow.generations == 1


def test_state_restore_continues_identically():
    lower, upper = np.full(3, -5.0), np.full(3, 5.0)
    cfg = GAConfig(population=12, max_generations=40, stall_generations=0)
    full = minimize(sphere, GeneticAlgorithm(lower, upper, cfg, rng=np.random.default_rng(7)))
    ga = GeneticAlgorithm(lower, upper, cfg, rng=np.random.default_rng(7))
    for _ in range(15):
        x = ga.ask()
        ga.tell(x, sphere(x))
    import json

    state = json.loads(json.dumps(ga.state()))
    resumed = GeneticAlgorithm(lower, upper, cfg, rng=np.random.default_rng(999))
    resumed.restore(state)
    res = minimize(sphere, resumed)
    np.testing.assert_array_equal(res.x, full.x)
    np.testing.assert_array_equal(res.best, full.best)


def test_bad_configs_are_named():
    with pytest.raises(ConfigError, match="population"):
        GAConfig(population=1)
    with pytest.raises(ConfigError, match="crossover_prob"):
        GAConfig(crossover_prob=1.5)
    with pytest.raises(ConfigError, match="low 2 > high 1"):
        GeneticAlgorithm(np.array([2.0]), np.array([1.0]))
    ga = GeneticAlgorithm(np.zeros(2), np.ones(2), GAConfig(population=4))
    with pytest.raises(ConfigError, match="ask"):
        ga.tell(np.zeros((4, 2)), np.zeros(4))


def test_the_plateau_rule_stops_once_the_last_generations_gain_less_than_its_tolerance():
    from pidga.optim.stopping import improvement

    res = run(sphere, plateau_generations=15, plateau_tolerance=0.01, max_generations=1000)
    assert res.converged and res.stop_reason == "plateau"
    gained = improvement(res.best, 15)
    assert gained is not None and gained < 0.01 and res.improvement == gained
    # One generation earlier the window still held at least 1 %: it stopped at the first chance.
    assert improvement(res.best[:-1], 15) >= 0.01
    # Off (0 or None) it runs on.
    assert run(sphere, plateau_generations=0, max_generations=300).stop_reason == "max_generations"


def test_improvement_is_the_share_of_the_cost_the_window_removed():
    from pidga.optim.stopping import improvement

    assert improvement([4.0, 3.0, 2.0, 1.0], 3) == pytest.approx(0.75)
    assert improvement([4.0, 3.0, 2.0, 1.0], 1) == pytest.approx(0.5)
    assert improvement([4.0, 1.0], 2) is None  # not yet that many generations
    assert improvement([np.inf, 1.0], 1) is None
    with pytest.raises(ConfigError, match="plateau_generations"):
        GAConfig(plateau_generations=-1)
