"""``optimizer="auto"``: the GA where it wins or is asked for, CMA-ES for a nominal robot tune."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

import pidga
from pidga.cli import main
from pidga.optim.ga import GAConfig, Tournament
from pidga.optim.methods import CMAESConfig
from pidga.tuning.config import TuneConfig
from pidga.tuning.presets import AUTO_RESTARTS, default_optimizer
from pidga.tuning.robust import RobustConfig
from pidga.tuning.scenarios import ScenarioSpace


@pytest.fixture(scope="module")
def ur5_preset() -> pidga.Preset:
    return pidga.robot_preset(pidga.load_robot("ur5"))


def test_a_nominal_robot_tune_is_cmaes_with_restarts_and_the_gas_stopping(ur5_preset):
    config = TuneConfig(ga=GAConfig(max_generations=7, stall_generations=3, max_time=9.0))
    chosen = default_optimizer(ur5_preset, config)
    assert isinstance(chosen, CMAESConfig) and chosen.restarts == AUTO_RESTARTS
    assert (chosen.max_generations, chosen.stall_generations, chosen.max_time) == (7, 3, 9.0)
    assert chosen.population is None  # CMA-ES's own rule unless the GA's population was changed
    assert default_optimizer(ur5_preset, TuneConfig(ga=GAConfig(population=30))).population == 30


@pytest.mark.parametrize(
    "config",
    [
        TuneConfig(ga=GAConfig(elitism=3)),
        TuneConfig(ga=GAConfig(selection=Tournament(size=5))),
    ],
    ids=["a GA option", "a GA operator"],
)
def test_the_ga_where_it_is_asked_for(ur5_preset, config):
    assert default_optimizer(ur5_preset, config) is None


def test_a_robust_run_is_cmaes_racing_the_scenarios_but_the_papers_arm_keeps_its_ga(ur5_preset):
    from pidga.tuning.tune import racing_selection, resolve_optimizer

    robust = TuneConfig(robust=RobustConfig(ScenarioSpace(payload=(0.0, 1.0), samples=2)))
    resolved = resolve_optimizer(ur5_preset, robust)
    assert isinstance(resolved.optimizer, CMAESConfig) and resolved.optimizer.active is False
    assert racing_selection(resolved, 6) == (6, False)  # μ of CMA-ES's 12 on 18 genes
    assert resolve_optimizer(pidga.paper_preset(), robust).optimizer is None


def test_the_papers_study_is_the_ga():
    assert default_optimizer(pidga.paper_preset(), TuneConfig()) is None


def test_auto_stops_at_its_plateau_except_on_the_papers_arm(ur5_preset):
    """The default tune of any robot but the paper's stops once 50 generations gain less than
    0.5 % (stopping.PLATEAU); a robust run and the paper's GA keep the stall rule;
    --until sets or turns off the rule."""
    from pidga.optim.stopping import PLATEAU
    from pidga.tuning.tune import resolve_optimizer

    assert PLATEAU == (50, 0.005)
    chosen = resolve_optimizer(ur5_preset, TuneConfig()).optimizer
    assert (chosen.plateau_generations, chosen.plateau_tolerance) == PLATEAU
    robust = TuneConfig(robust=RobustConfig(ScenarioSpace(payload=(0.0, 1.0), samples=2)))
    assert resolve_optimizer(ur5_preset, robust).optimizer.plateau_generations is None  # the stall rule
    assert resolve_optimizer(pidga.paper_preset(), TuneConfig()).ga.plateau_generations is None
    off = TuneConfig(ga=GAConfig(plateau_generations=0))
    assert resolve_optimizer(ur5_preset, off).optimizer.plateau_generations == 0


def test_until_on_the_command_line(tmp_path):
    from pidga.cli import build_parser
    from pidga.cli.options import resolve_problem
    from pidga.cli.search import tune_config_from

    def config(*argv):
        args = build_parser().parse_args(["tune", *argv])
        return tune_config_from(args, resolve_problem(args))

    ur5 = config("--robot", "ur5").optimizer
    assert (ur5.plateau_generations, ur5.plateau_tolerance) == (50, 0.005)
    given = config("--robot", "ur5", "--until", "1%/20").optimizer
    assert (given.plateau_generations, given.plateau_tolerance) == (20, 0.01)
    assert config("--robot", "ur5", "--until", "off").optimizer.plateau_generations == 0
    assert config().ga.plateau_generations is None  # the paper's arm: the paper's GA
    assert config("--robot", "ur5", "--optimizer", "cmaes").optimizer.plateau_generations is None
    assert config("--robot", "ur5", "--payload", "0:1", "--samples", "2").optimizer.plateau_generations is None
    with pytest.raises(pidga.ConfigError, match="--until"):
        config("--robot", "ur5", "--until", "0.5")


def test_tune_resolves_auto_from_the_preset(ur5_preset):
    preset = replace(ur5_preset, task=pidga.Task.step(ur5_preset.task.q0, ur5_preset.task.reference.target, 0.3))
    ga = GAConfig(max_generations=2)
    assert pidga.tune(preset, TuneConfig(ga=ga)).optimizer == "cmaes"
    assert pidga.tune(preset, TuneConfig(ga=ga, optimizer=None)).optimizer == "ga"
    seeded = TuneConfig(ga=ga, seed_population=preset.baseline.to_vector())
    assert pidga.tune(preset, seeded).optimizer == "ga"
    with pytest.raises(pidga.ConfigError, match="optimizer"):
        TuneConfig(optimizer="cma")


def test_the_command_line_says_what_auto_chose_and_resumes_it(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["tune", "--robot", "ur5", "--duration", "0.3", "--workers", "0", "--quiet", "--out", str(out)]
    assert main([*argv, "--generations", "2"]) == 0
    stored = json.loads((out / "checkpoint.json").read_text())["options"]
    assert stored["optimizer"] == "cmaes" and stored["restarts"] == str(AUTO_RESTARTS)
    first = json.loads((out / "results.json").read_text())
    # The stored choice resumes as it ran (the configuration's identity is the same).
    assert main(["tune", "--resume", str(out), "--quiet"]) == 0
    again = json.loads((out / "results.json").read_text())
    assert first["optimizer"] == again["optimizer"] == "cmaes"
    assert again["history"]["best"] == first["history"]["best"]
    capsys.readouterr()
    assert main(["tune", "--robot", "ur5", "--duration", "0.3", "--workers", "0", "--generations", "1"]) == 0
    assert "ur5: CMA-ES, 1 generations" in capsys.readouterr().out
    # A GA option given: the GA.
    assert main(["tune", "--robot", "ur5", "--duration", "0.3", "--workers", "0", "--generations", "1",
                 "--crossover", "sbx"]) == 0  # fmt: skip
    assert "ur5: the GA, 1 generations" in capsys.readouterr().out


def test_cmaes_learns_a_diagonal_covariance_for_a_nominal_tune_and_a_full_one_for_a_robust_one(ur5_preset):
    import numpy as np

    from pidga.optim.cmaes import CMAES
    from pidga.tuning.tune import resolve_optimizer

    nominal = resolve_optimizer(ur5_preset, TuneConfig())
    robust = resolve_optimizer(
        ur5_preset, TuneConfig(robust=RobustConfig(ScenarioSpace(payload=(0.0, 1.0), samples=2)))
    )
    assert nominal.optimizer.diagonal is True and robust.optimizer.diagonal is False
    given = TuneConfig(optimizer=CMAESConfig(diagonal=False))
    assert resolve_optimizer(ur5_preset, given).optimizer.diagonal is False  # what the user set stands
    with pytest.raises(pidga.ConfigError, match="diagonal"):
        CMAESConfig(diagonal="yes")  # type: ignore[arg-type]

    def learnt(diagonal: bool):  # type: ignore[no-untyped-def]
        # A coupled quadratic: the full matrix learns the coupling, the diagonal one cannot.
        opt = CMAES(np.zeros(3), np.ones(3), CMAESConfig(population=8, diagonal=diagonal), np.random.default_rng(0))
        for _ in range(40):
            x = opt.ask()
            d = x - 0.5
            opt.tell(x, (d[:, 0] + d[:, 1]) ** 2 + 0.01 * (d[:, 0] - d[:, 1]) ** 2 + 10 * d[:, 2] ** 2)
        return opt._es

    diag = learnt(True)  # pycma keeps a diagonal covariance as per-coordinate scales, no matrix
    scales = np.asarray(diag.sigma_vec.scaling)
    assert np.ndim(diag.C) < 2 and scales[2] < 0.5 * scales[:2].min()  # the stiff coordinate's scale learnt
    full = np.asarray(learnt(False).C, dtype=float)
    assert abs(full[0, 1]) > 0.1 * np.sqrt(full[0, 0] * full[1, 1])


def test_covariance_on_the_command_line(tmp_path, capsys):
    out = tmp_path / "full"
    assert main(["tune", "--robot", "ur5", "--covariance", "full", "--generations", "2", "--duration", "0.3",
                 "--out", str(out), "--no-replay", "--quiet"]) == 0  # fmt: skip
    assert json.loads((out / "results.json").read_text())["config"]["covariance"] == "full"
    from pidga.cli import build_parser
    from pidga.cli.options import resolve_problem
    from pidga.cli.search import tune_config_from

    for given, diagonal in (("full", False), ("diagonal", True), ("auto", None)):
        args = build_parser().parse_args(["tune", "--robot", "ur5", "--covariance", given])
        assert tune_config_from(args, resolve_problem(args)).optimizer.diagonal is diagonal
    assert main(["tune", "--optimizer", "ga", "--covariance", "diagonal", "--generations", "2"]) == 2
    assert "--covariance: applies to --optimizer cmaes only" in capsys.readouterr().err
