"""Options of the search: the GA's (the paper's defaults), the other methods', the objective
and the gain bounds, turned into a :class:`pidga.tuning.config.TuneConfig`."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from pidga.cli.margin_options import requirements_from
from pidga.cli.options import Problem, option, parse_bounds, parse_int, parse_number
from pidga.cli.scenario_options import SCENARIO_DEFAULTS, robust_config_from
from pidga.exceptions import ConfigError
from pidga.optim.ga import (
    BlendCrossover,
    Crossover,
    GAConfig,
    GaussianMutation,
    Mutation,
    PolynomialMutation,
    Rank,
    Roulette,
    SBXCrossover,
    Selection,
    Tournament,
)
from pidga.tuning.config import TuneConfig
from pidga.tuning.objective import METRICS, Objective

OPTIMIZER_NAMES = ("auto", "ga", "cmaes", "de", "random")

TUNE_DEFAULTS: dict[str, Any] = {
    "seed": "0",
    "population": None,  # the method's own: 20 for the GA, 4 + 3 ln d for CMA-ES
    "generations": "1000",
    "crossover_prob": "0.6",
    "mutation_prob": "0.4",
    "elitism": "2",
    "selection": "tournament",
    "tournament_size": "3",
    "crossover": "blend",
    "blend_alpha": "0.5",
    "sbx_eta": "15",
    "mutation": "polynomial",
    "mutation_eta": "20",
    "mutation_scale": "0.1",
    "stall_generations": "100",
    "tolerance": "1e-6",
    "target_cost": None,
    "max_time": None,
    "max_evaluations": None,
    "until": None,
    "optimizer": "auto",
    "restarts": "0",
    "sigma0": "0.3",
    "covariance": "auto",
    "de_strategy": "rand1bin",
    "de_f": "0.7",
    "de_cr": "0.9",
    "de_bounds": "reflect",
    "sampling": "uniform",
    "log_scale": False,
    "bounds": None,
    "widen_bounds": False,
    "objective": "ise",
    "effort_weight": "0",
    "overshoot_weight": "0",
    "velocity_weight": "100",
    "min_phase_margin": None,
    "min_gain_margin": None,
    "min_damping": None,
    "baseline": None,
    "baseline_from": None,
    "seed_population": False,
    "export": None,
    "no_replay": False,
    "out": None,
    "json": False,
    "quiet": False,
    "workers": "auto",
    "scheduler": None,
    "view": False,
    "html": None,
    "time_scale": "1",
    "geometry": "auto",
    "port": None,
}
TUNE_DEFAULTS.update(SCENARIO_DEFAULTS)


SELECTIONS = ("tournament", "rank", "roulette")


CROSSOVERS = ("blend", "sbx")


MUTATIONS = ("polynomial", "gaussian")


#: ``--covariance`` and what it makes of :attr:`~pidga.optim.cmaes.CMAESConfig.diagonal`.
COVARIANCE = {"auto": None, "full": False, "diagonal": True}


def add_ga_options(p: argparse.ArgumentParser, tune: bool = True) -> None:
    """The search options; ``tune`` adds the ones of a single tuning run (baselines, warm start,
    widening the bounds), which ``compare`` does not use."""
    s = p.add_argument_group("search and stopping")
    s.add_argument("--seed", help="random seed; the same seed gives the same result (default 0)")
    s.add_argument("--population", help="individuals per generation (default: 20 for the GA, 4 + 3 ln d for CMA-ES)")
    s.add_argument("--generations", "--max-generations", dest="generations",
                   help="maximum generations (default 1000; the library's max_generations)")  # fmt: skip
    s.add_argument(
        "--stall-generations", help="stop as converged after this many generations without progress (default 100)"
    )
    s.add_argument("--tolerance", help="relative improvement that counts as progress (default 1e-6)")
    s.add_argument("--target-cost", help="stop when the best cost reaches this")
    s.add_argument("--max-time", help="wall-time limit [s]")
    s.add_argument("--max-evaluations", help="stop after this many cost evaluations")
    s.add_argument(
        "--until",
        help="stop once the last N generations improved the best cost by less than PCT: PCT%%[/N] (N default 50), "
        "or off (default: 0.5%%/50 for --optimizer auto on a nominal tune of any robot but the paper's arm; "
        "off otherwise)",
    )
    s.add_argument(
        "--optimizer",
        choices=OPTIMIZER_NAMES,
        help="auto (default: the GA for the paper's arm and GA options; CMA-ES with IPOP restarts for any other "
        "robot, robust runs included, where it races the scenarios), ga, cmaes, de or random",
    )
    g = p.add_argument_group("genetic algorithm operators (defaults: the paper's)")
    g.add_argument("--crossover-prob", help="probability a pair is crossed (default 0.6)")
    g.add_argument("--mutation-prob", help="probability a child is mutated (default 0.4)")
    g.add_argument("--elitism", help="best individuals kept unchanged (default 2)")
    g.add_argument("--selection", choices=SELECTIONS, help="parent selection (default tournament)")
    g.add_argument("--tournament-size", help="tournament size (default 3)")
    g.add_argument("--crossover", choices=CROSSOVERS, help="crossover (default blend, BLX-alpha)")
    g.add_argument("--blend-alpha", help="BLX alpha (default 0.5)")
    g.add_argument("--sbx-eta", help="SBX distribution index (default 15)")
    g.add_argument("--mutation", choices=MUTATIONS, help="mutation (default polynomial)")
    g.add_argument("--mutation-eta", help="polynomial mutation index (default 20)")
    g.add_argument("--mutation-scale", help="Gaussian mutation sigma as a fraction of the range (default 0.1)")
    m = p.add_argument_group("other search methods (--optimizer)")
    m.add_argument("--restarts", help="CMA-ES: IPOP restarts, each doubling the population (default 0)")
    m.add_argument("--sigma0", help="CMA-ES: initial step as a fraction of each gain range (default 0.3)")
    m.add_argument("--covariance", choices=tuple(COVARIANCE),
                   help="CMA-ES: the covariance it learns; auto (the default): diagonal for a nominal tune, "
                   "full for a robust one")  # fmt: skip
    m.add_argument("--de-strategy", choices=("rand1bin", "current-to-best1bin"), help="DE: mutation (default rand1bin)")
    m.add_argument("--de-f", help="DE: differential weight F (default 0.7)")
    m.add_argument("--de-cr", help="DE: crossover probability CR (default 0.9)")
    m.add_argument("--de-bounds", choices=("reflect", "resample"), help="DE: genes outside the box (default reflect)")
    m.add_argument("--sampling", choices=("uniform", "lhs"), help="random search: sampling (default uniform)")
    m.add_argument("--log-scale", action="store_true", default=None, help="search gains on a log scale (not the GA)")
    o = p.add_argument_group("objective and bounds")
    o.add_argument("--objective", choices=METRICS, help="integral error cost (default ise, the paper's)")
    o.add_argument("--effort-weight", help="weight of int tau^2 dt added to the cost (default 0)")
    o.add_argument("--overshoot-weight", help="weight per percent overshoot added to the cost (default 0)")
    o.add_argument(
        "--velocity-weight",
        help="penalty per 100 %% over the URDF velocity limits, summed over joints (default 100; 0: off)",
    )
    o.add_argument(
        "--bounds",
        help="gain bounds: LOW:HIGH for all, or kp=LOW:HIGH,ki=...,kd=... "
        "(default: paper [0,100]; else from the robot)",
    )
    if not tune:
        return
    o.add_argument(
        "--widen-bounds",
        action="store_true",
        default=None,
        help="when tuned gains end on a search bound, re-run once with that bound moved 4x out (into OUT/widened)",
    )
    o.add_argument("--baseline", help="baseline gains to compare against, Kp1,Ki1,Kd1,... (default: the preset's)")
    o.add_argument(
        "--baseline-from", help="baseline gains from your ros2_control YAML or MJCF file, matched by joint name"
    )
    o.add_argument(
        "--seed-population",
        action="store_true",
        default=None,
        help="put the baseline into the GA's first generation (a warm start from your gains)",
    )


def ga_config_from(args: argparse.Namespace, defaults: dict[str, Any] = TUNE_DEFAULTS) -> GAConfig:
    def num(name: str) -> float:
        return parse_number(option(args, name, defaults), "--" + name.replace("_", "-"))

    def whole(name: str, minimum: int = 0) -> int:
        return parse_int(option(args, name, defaults), "--" + name.replace("_", "-"), minimum)

    selection: Selection
    name = option(args, "selection", defaults)
    if name == "tournament":
        selection = Tournament(size=whole("tournament_size", 1))
    elif name == "rank":
        selection = Rank()
    else:
        selection = Roulette()
    crossover: Crossover
    if option(args, "crossover", defaults) == "blend":
        crossover = BlendCrossover(alpha=num("blend_alpha"))
    else:
        crossover = SBXCrossover(eta=num("sbx_eta"))
    mutation: Mutation
    if option(args, "mutation", defaults) == "polynomial":
        mutation = PolynomialMutation(eta=num("mutation_eta"))
    else:
        mutation = GaussianMutation(scale=num("mutation_scale"))
    target = option(args, "target_cost", defaults)
    max_time = option(args, "max_time", defaults)
    budget = option(args, "max_evaluations", defaults)
    return GAConfig(
        population=20 if option(args, "population", defaults) is None else whole("population", 2),
        max_generations=whole("generations", 1),
        crossover_prob=num("crossover_prob"),
        mutation_prob=num("mutation_prob"),
        elitism=whole("elitism"),
        selection=selection,
        crossover=crossover,
        mutation=mutation,
        stall_generations=whole("stall_generations"),
        tolerance=num("tolerance"),
        target_cost=None if target is None else parse_number(target, "--target-cost"),
        max_time=None if max_time is None else parse_number(max_time, "--max-time"),
        max_evaluations=None if budget is None else parse_int(budget, "--max-evaluations", 1),
        **parse_until(option(args, "until", defaults)),
    )


def parse_until(text: str | None) -> dict[str, Any]:
    """``--until PCT%[/N]`` or ``off`` as the plateau fields of the stopping options."""
    from pidga.optim.stopping import PLATEAU

    if text is None:
        return {}
    spec = str(text).strip().lower()
    if spec in ("off", "none", "0"):
        return {"plateau_generations": 0}
    pct, _, n = spec.partition("/")
    if not pct.endswith("%"):
        raise ConfigError("--until", f"must be PCT%[/N] (e.g. 0.5%/50) or off, got {text!r}")
    tolerance = parse_number(pct[:-1], "--until") / 100.0
    if not 0 <= tolerance < 1:
        raise ConfigError("--until", f"the percentage must be in [0, 100), got {pct}")
    window = parse_int(n, "--until", 1) if n else PLATEAU[0]
    return {"plateau_generations": window, "plateau_tolerance": tolerance}


#: Options only the GA reads: given, ``--optimizer auto`` is the GA.
GA_OPTIONS = ("crossover_prob", "mutation_prob", "elitism", "selection", "tournament_size", "crossover",
              "blend_alpha", "sbx_eta", "mutation", "mutation_eta", "mutation_scale", "seed_population")  # fmt: skip


def chooses_cmaes(args: argparse.Namespace, problem: Any, robust: Any) -> bool:
    """Whether ``--optimizer auto`` is CMA-ES here (:func:`pidga.tuning.presets.default_optimizer`'s
    rule, with "a GA option given" read from the command line)."""
    from pidga.tuning.presets import default_optimizer

    if problem is None or any(getattr(args, k, None) not in (None, False) for k in GA_OPTIONS):
        return False
    probe = TuneConfig(ga=GAConfig(), robust=robust)
    return default_optimizer(problem.preset, probe) is not None


def _covariance(value: Any) -> bool | None:
    if str(value) not in COVARIANCE:
        raise ConfigError("--covariance", f"must be one of {', '.join(COVARIANCE)}, got '{value}'")
    return COVARIANCE[str(value)]


def optimizer_config_from(
    args: argparse.Namespace, ga: GAConfig, defaults: dict[str, Any] = TUNE_DEFAULTS, problem: Any = None,
    robust: Any = None,
) -> Any:  # fmt: skip
    """The settings of ``--optimizer`` (``None`` for the GA), sharing the GA's stopping options
    and, where given, its ``--population``; ``auto`` resolved for ``problem`` (without one: the GA)."""
    from pidga.optim.methods import CMAESConfig, DEConfig, RandomConfig

    name = str(option(args, "optimizer", defaults))
    restarts = option(args, "restarts", defaults)
    if name == "auto":
        name = "cmaes" if chooses_cmaes(args, problem, robust) else "ga"
        if name == "cmaes" and getattr(args, "restarts", None) is None:
            from pidga.tuning.presets import AUTO_RESTARTS

            restarts = str(AUTO_RESTARTS)
            args.restarts = restarts
        # What auto chose is what the run's options say (results.json, and a resume).
        args.optimizer = name
    if name != "cmaes" and getattr(args, "population", None) is None:
        args.population = str(ga.population)  # the population in force, in the run's options
    for flag, only in (("restarts", "cmaes"), ("sigma0", "cmaes"), ("covariance", "cmaes")):
        given = getattr(args, flag, None)  # a resumed run's stored options hold the defaults
        if given is not None and str(given) != str(defaults.get(flag)) and name != only:
            raise ConfigError(f"--{flag}", f"applies to --optimizer {only} only (this run uses {name})")
    if name == "ga":
        return None
    from pidga.optim.stopping import STOPPING_FIELDS

    stopping = {k: getattr(ga, k) for k in STOPPING_FIELDS}
    population = getattr(args, "population", None)
    log_scale = bool(option(args, "log_scale", defaults))
    if name == "cmaes":
        return CMAESConfig(
            population=None if population is None else parse_int(population, "--population", 2),
            sigma0=parse_number(option(args, "sigma0", defaults), "--sigma0"),
            restarts=parse_int(restarts, "--restarts"),
            log_scale=log_scale,
            diagonal=_covariance(option(args, "covariance", defaults)),
            **stopping,
        )
    if name == "de":
        return DEConfig(
            population=ga.population,
            strategy=str(option(args, "de_strategy", defaults)),
            f=parse_number(option(args, "de_f", defaults), "--de-f"),
            cr=parse_number(option(args, "de_cr", defaults), "--de-cr"),
            bounds=str(option(args, "de_bounds", defaults)),
            log_scale=log_scale,
            **stopping,
        )
    return RandomConfig(
        population=ga.population, sampling=str(option(args, "sampling", defaults)), log_scale=log_scale, **stopping
    )


def tune_config_from(
    args: argparse.Namespace, problem: Problem, defaults: dict[str, Any] = TUNE_DEFAULTS
) -> TuneConfig:
    preset = problem.preset
    lower, upper = preset.lower.copy(), preset.upper.copy()
    bounds = option(args, "bounds", defaults)
    if bounds is not None:
        lo, hi = parse_bounds(bounds, preset.robot.n, joint_names=preset.robot.joint_names)
        given = ~np.isnan(lo)
        lower[given], upper[given] = lo[given], hi[given]
        bad = np.argwhere(lower > upper)
        if bad.size:
            j, t = bad[0]
            raise ConfigError("--bounds", f"joint {preset.robot.joint_names[j]} {('kp', 'ki', 'kd')[t]}: low > high")
    objective = Objective(
        metric=str(option(args, "objective", defaults)),
        effort_weight=parse_number(option(args, "effort_weight", defaults), "--effort-weight"),
        overshoot_weight=parse_number(option(args, "overshoot_weight", defaults), "--overshoot-weight"),
        velocity_weight=parse_number(option(args, "velocity_weight", defaults), "--velocity-weight"),
    )
    robust = robust_config_from(args, problem)
    auto = str(option(args, "optimizer", defaults)) == "auto"
    if auto and preset.name != "paper" and robust is None and not getattr(args, "until", None):
        from pidga.optim.stopping import PLATEAU

        args.until = f"{100 * PLATEAU[1]:g}%/{PLATEAU[0]}"  # auto's stopping rule, in the run's options
    ga = ga_config_from(args, defaults)
    return TuneConfig(
        lower=lower,
        upper=upper,
        ga=ga,
        optimizer=optimizer_config_from(args, ga, defaults, problem, robust),
        objective=objective,
        sim=problem.sim,
        controller=problem.controller,
        seed=parse_int(option(args, "seed", defaults), "--seed"),
        robust=robust,
        requirements=requirements_from(args),
        stability=getattr(args, "stability", None),
    )
