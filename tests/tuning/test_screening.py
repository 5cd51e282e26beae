"""The stability screen: unstable individuals are not simulated and rank after stable ones."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

import pidga
from pidga.analysis.linear import linearize
from pidga.analysis.margins import poles
from pidga.analysis.screen import Screen
from pidga.tuning.config import TuneConfig
from pidga.tuning.screening import Screened
from pidga.tuning.tune import tune


def test_the_screen_is_the_linear_analysis_of_each_individual(panda):
    preset = pidga.robot_preset(panda)
    x = np.random.default_rng(3).uniform(preset.lower.ravel(), preset.upper.ravel(), size=(12, 3 * panda.n))
    radius, _ = Screen(panda, preset.task)(x)
    target = preset.task.reference.sample(np.array([preset.task.duration]))[0][0]
    for i in (0, 5, 11):
        g = pidga.Gains.from_vector(x[i], panda.n)
        one = max(poles(linearize(panda, g, q)).spectral_radius for q in (preset.task.q0, target))
        assert abs(radius[i] - one) < 1e-12
    assert (radius < 1).any() and (radius >= 1).any()  # the default box holds both


def test_unstable_individuals_are_not_simulated_and_rank_last(panda):
    preset = pidga.robot_preset(panda)
    x = np.random.default_rng(3).uniform(preset.lower.ravel(), preset.upper.ravel(), size=(12, 3 * panda.n))
    seen = []

    def inner(rows):
        seen.append(len(rows))
        return np.arange(len(rows), dtype=float)

    screen = Screen(panda, preset.task)
    radius, _ = screen(x)
    cost = Screened(inner, screen, penalty=1e6)(x)
    stable = radius < 1
    assert seen == [int(stable.sum())]
    np.testing.assert_array_equal(cost[stable], np.arange(stable.sum()))
    assert np.all(cost[~stable] >= 2e6) and cost[~stable].max() < 3e6
    # Nearer to stable costs less.
    order = np.argsort(radius[~stable])
    assert np.all(np.diff(cost[~stable][order]) >= 0)


def test_a_screened_tune_runs_and_reports(ur5):
    preset = pidga.robot_preset(ur5, pidga.default_task(ur5, duration=0.5))
    config = TuneConfig(preset.lower, preset.upper, ga=pidga.GAConfig(population=8, max_generations=3), screen=True)
    result = tune(preset, config)
    plain = tune(preset, replace(config, screen=False))
    assert result.stability is not None and result.ga.evaluations == plain.ga.evaluations
    assert result.stability["tuned"]["linear"]["spectral_radius"] < 1  # what is selected was screened stable
