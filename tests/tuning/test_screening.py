"""The stability screen: margins as constraints of the search, unstable individuals and those
short of the margins not simulated, and the batched margins equal the report's."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import pidga
from pidga.analysis.linear import family, linearize
from pidga.analysis.margins import joint_margins, poles
from pidga.analysis.population import population_margins
from pidga.analysis.screen import Screen
from pidga.analysis.stability import Requirements, analyze, task_poses
from pidga.control.sensors import SensorConfig
from pidga.exceptions import ConfigError
from pidga.tuning.config import TuneConfig
from pidga.tuning.constraints import FEASIBILITY_OFFSET
from pidga.tuning.screening import Screened
from pidga.tuning.tune import tune


def _population(preset, size=12, seed=3, spread=1.0):
    """Gain vectors spread log-uniformly about the baseline by ``exp(+-spread)``: stable ones,
    ones short of the margins, and (wider) unstable ones."""
    base = preset.baseline.to_vector()[0]
    return base * np.exp(np.random.default_rng(seed).uniform(-spread, spread, size=(size, base.size)))


def test_the_screen_is_the_linear_analysis_of_each_individual(panda):
    preset = pidga.robot_preset(panda)
    x = _population(preset, spread=2.0)
    s = Screen(panda, preset.task)(x)
    for i in (0, 5, 11):
        g = pidga.Gains.from_vector(x[i], panda.n)
        one = max(poles(linearize(panda, g, q)).spectral_radius for q in task_poses(preset.task))
        assert abs(s.radius[i] - one) < 1e-12
    assert s.stable.any() and (~s.stable).any()  # the box holds both
    assert np.isnan(s.phase_margin).all()  # margins only when asked for


@pytest.mark.parametrize(
    "controller",
    [pidga.PIDConfig(), pidga.PIDConfig(control_period=2e-3, sensors=SensorConfig(delay=1, velocity="difference"))],
    ids=["every-step", "2ms-delayed-difference"],
)
def test_population_margins_equal_the_reports(ur5, controller):
    """One eigendecomposition per individual gives every joint's PM and GM as the report's
    per-joint solves do (to a hundredth of a degree or dB)."""
    preset = pidga.robot_preset(ur5)
    fam = family(ur5, preset.task.q0, controller, pidga.SimConfig(), preset.task)
    g = _population(preset, size=40, seed=1).reshape(40, ur5.n, 3)
    stable = np.abs(np.linalg.eigvals(fam.closed_batch(g[..., 0], g[..., 1], g[..., 2]))).max(axis=1) < 1
    g = g[stable][:8]
    assert len(g) >= 3
    pm, gm = population_margins(fam, g[..., 0], g[..., 1], g[..., 2])
    errors = []
    for i in range(len(g)):
        loop = fam.loop(g[i, :, 0], g[i, :, 1], g[i, :, 2])
        for j in range(ur5.n):
            m = joint_margins(loop, j)
            for mine, theirs in ((pm[i, j], m.phase_margin_deg), (gm[i, j], m.gain_margin_db)):
                if np.isinf(theirs):
                    assert np.isinf(mine)
                else:
                    errors.append(abs(mine - theirs))
    # Where one grid interval holds three gain crossings (a resonant loop with a 10 degree
    # margin) the two refinements may settle on different ones of them: within a degree.
    assert len(errors) > 10 and max(errors) < 1.0
    assert np.mean(np.array(errors) < 1e-2) > 0.9


def test_margins_short_and_unstable_individuals_are_not_simulated_and_rank_last(panda):
    preset = pidga.robot_preset(panda)
    x = _population(preset, size=48)
    seen = []

    def inner(rows):
        seen.append(len(rows))
        return np.arange(len(rows), dtype=float)

    requirements = Requirements()
    screen = Screen(panda, preset.task, margins=True)
    s = screen(x)
    short = s.shortfall(requirements)
    feasible = s.stable & (short == 0)
    weak = s.stable & (short > 0)
    assert feasible.any() and weak.any() and (~s.stable).any()
    screened = Screened(inner, screen, penalty=1e6, requirements=requirements)
    cost = screened(x)
    assert seen == [int(feasible.sum())]
    np.testing.assert_array_equal(cost[feasible], np.arange(feasible.sum()))
    # Deb's order: feasible < short of the margins (by shortfall) < unstable (by radius).
    assert cost[weak].min() >= FEASIBILITY_OFFSET and cost[weak].max() < cost[~s.stable].min()
    order = np.argsort(short[weak])
    assert np.all(np.diff(cost[weak][order]) >= 0)
    order = np.argsort(s.radius[~s.stable])
    assert np.all(np.diff(cost[~s.stable][order]) >= 0)
    assert screened.screened == len(x) - feasible.sum() and screened.unstable == (~s.stable).sum()
    # Each feasible one really meets the margins, as the report computes them.
    for i in np.flatnonzero(feasible)[:2]:
        assert analyze(panda, pidga.Gains.from_vector(x[i], panda.n), preset.task).verdict == "ok"


def test_poles_mode_skips_only_unstable_individuals(panda):
    preset = pidga.robot_preset(panda)
    x = _population(preset, spread=2.0)
    seen = []

    def inner(rows):
        seen.append(len(rows))
        return np.arange(len(rows), dtype=float)

    screen = Screen(panda, preset.task)
    s = screen(x)
    cost = Screened(inner, screen, penalty=1e6)(x)
    assert seen == [int(s.stable.sum())]
    assert np.all(cost[~s.stable] >= 2e6) and cost[~s.stable].max() < 3e6


def test_margins_are_on_by_default_the_papers_arm_too():
    assert pidga.paper_preset().stability == "margins"
    with pytest.raises(ConfigError, match="stability"):
        TuneConfig(np.zeros((2, 3)), np.ones((2, 3)), stability="always")


def test_a_margins_tune_selects_gains_that_meet_them(ur5):
    preset = pidga.robot_preset(ur5, pidga.default_task(ur5, duration=0.5))
    assert preset.stability == "margins"
    config = TuneConfig(preset.lower, preset.upper, ga=pidga.GAConfig(population=16, max_generations=6))
    result = tune(preset, config)
    assert result.stability["tuned"]["verdict"] == "ok"
    plain = tune(preset, replace(config, stability="off"))
    assert result.ga.evaluations == plain.ga.evaluations
    assert result.screening["mode"] == "margins" and result.screening["evaluated"] == result.ga.evaluations
    assert 0 <= result.screening["unstable"] <= result.screening["not_simulated"] < result.ga.evaluations
    assert plain.screening is None


def test_a_robust_tune_screens_and_judges_every_scenario_model(ur5):
    from pidga.tuning.robust import RobustConfig
    from pidga.tuning.scenarios import ScenarioSpace
    from pidga.tuning.tune import _models, make_cost

    preset = pidga.robot_preset(ur5, pidga.default_task(ur5, duration=0.5))
    space = ScenarioSpace(payload=(0.0, 2.0), samples=2)
    config = TuneConfig(
        preset.lower, preset.upper, ga=pidga.GAConfig(population=8, max_generations=2), robust=RobustConfig(space=space)
    )
    models = _models(make_cost(ur5, preset.task, config))
    assert len(models) == 3 and models[0] is ur5  # the nominal model and two variants
    result = tune(preset, config)
    assert result.stability["tuned"]["linear"]["models"] == 3
    one = analyze(ur5, result.best.gains, preset.task)
    every = analyze(ur5, result.best.gains, preset.task, models=models)
    assert every.spectral_radius >= one.spectral_radius
    assert np.all(every.phase_margin_deg <= one.phase_margin_deg + 1e-9)


def test_the_stability_mode_from_the_command_line_and_toml(tmp_path, capsys):
    import json

    from pidga.cli import main

    def run(*argv):
        code = main([str(a) for a in argv])
        out, err = capsys.readouterr()
        return code, out, err

    common = ("tune", "--robot", "ur5", "--duration", "0.5", "--generations", "2", "--population", "6", "--json")
    code, out, _ = run(*common)
    assert code in (0, 4) and json.loads(out)["screening"]["mode"] == "margins"
    code, out, _ = run(*common, "--stability", "off")
    assert code in (0, 4) and json.loads(out)["screening"] is None
    config = tmp_path / "run.toml"
    config.write_text('stability = "poles"\nmin-phase-margin = 50\n')
    code, out, _ = run(*common, "--config", config)
    data = json.loads(out)
    assert code in (0, 4) and data["screening"]["mode"] == "poles"
    assert data["stability"]["tuned"]["linear"]["requirements"]["min_phase_margin_deg"] == 50
    config.write_text('stability = "sometimes"\n')
    code, _, err = run(*common, "--config", config)
    assert code == 2 and "stability" in err and "margins, poles, off" in err
    # The paper's arm is screened like every arm; `pidga reproduce` keeps the paper's objective.
    code, out, _ = run("tune", "--generations", "1", "--population", "4", "--json")
    assert code in (0, 4) and json.loads(out)["screening"]["mode"] == "margins"


def test_a_huge_generation_is_screened_in_slices_with_the_same_result(monkeypatch):
    """The screen of a huge generation runs SCREEN_ROWS individuals at a time (a Ctrl-C is
    honoured between slices: tests/tuning/test_long_generation.py) with the same costs."""
    from pidga.tuning import screening
    from pidga.tuning.waiting import Abandoned

    preset = pidga.paper_preset()
    screen = Screen(preset.robot, preset.task, margins=True)
    x = np.random.default_rng(3).uniform(0, 100, (23, 6))
    plain = Screened(lambda v: v.sum(axis=1), screen, 1e6, Requirements())(x)
    monkeypatch.setattr(screening, "SCREEN_ROWS", 5)
    sliced = Screened(lambda v: v.sum(axis=1), screen, 1e6, Requirements())(x)
    np.testing.assert_array_equal(plain, sliced)
    calls = iter([False, True])
    with pytest.raises(Abandoned):
        Screened(lambda v: v.sum(axis=1), screen, 1e6, Requirements(), should_stop=lambda: next(calls))(x)
