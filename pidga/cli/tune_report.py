"""What ``pidga tune`` prints when a run ends: the gains, the metrics table, the stability
verdicts, the scenarios and a sentence that says what the tuned gains win and lose."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pidga.analysis.verdict import summary_lines
from pidga.cli.options import Problem
from pidga.cli.tables import format_rows
from pidga.outputs.scenario_text import scenario_count, shortfall
from pidga.tuning.presets import PAPER_GA_LABEL


def robust_summary(robust: dict[str, Any]) -> str:
    """The scenarios' and held-out figures of a robust run, a few lines."""

    width = max([12, *(len(label) for label in robust["summary"])])

    def line(label: str, row: dict[str, Any], rows: list[dict[str, Any]] | None = None) -> str:
        why = shortfall(rows) if rows else ""
        state = (
            "feasible" if row["feasible"] else f"INFEASIBLE ({why or 'violation ' + format(row['violation'], '.3g')})"
        )
        return (f"  {label:<{width}} nominal {row['nominal']:.4g}  mean {row['mean']:.4g}  worst {row['worst']:.4g}"
                f"  -> {robust['aggregate']} {row.get('aggregate', row['worst']):.4g}  {state}")  # fmt: skip

    lines = [f"scenarios ({scenario_count(robust['scenarios'])}), cost aggregated as {robust['aggregate']}:"]
    per = robust.get("per_scenario") or {}
    lines += [line(label, row, per.get(label)) for label, row in robust["summary"].items()]
    held = robust.get("holdout")
    if held:
        lines.append(
            f"held-out check ({scenario_count(held['scenarios'])}, seed {held['seed']}, unseen by the search):"
        )
        held_per = held.get("per_scenario") or {}
        lines += [line(label, held[label], held_per.get(label)) for label in robust["summary"]]
    lines += bought(robust)
    return "\n".join(lines)


def bought(robust: dict[str, Any], nominal: str = "tuned on nominal") -> list[str]:
    """One line of what robustness bought, when the run also tuned on the nominal scenario
    (``--compare-nominal``): the robust gains' worst cost against the nominal-tuned gains', on
    the held-out draw (else on the tuning scenarios)."""
    held = robust.get("holdout")
    table, where = (held, "held-out") if held and nominal in held else (robust["summary"], "scenario")
    if nominal not in table or "tuned" not in table:
        return []
    mine, theirs = float(table["tuned"]["worst"]), float(table[nominal]["worst"])
    lower = mine <= theirs
    change = f"{100 * (1 - mine / theirs):.0f} % lower" if lower else f"{100 * (mine / theirs - 1):.0f} % higher"
    return [f"what robustness bought: robust gains: {where} worst {mine:.4g}; nominal gains: {theirs:.4g} ({change})"]


def paper_line(tuned: dict[str, Any], paper: dict[str, Any], stability: dict[str, Any]) -> str:
    """How the tuned gains compare with the paper's GA gains: ISE and both verdicts."""
    ours, theirs = float(tuned["ise"]), float(paper["ise"])
    verdict = {k: str(stability.get(k, {}).get("verdict", "not assessed")).upper() for k in ("tuned", PAPER_GA_LABEL)}
    change = f"{100 * abs(1 - ours / theirs):.1f} % {'lower' if ours <= theirs else 'higher'}"
    return (
        f"against the paper's GA gains: ISE {ours:.4g} vs {theirs:.4g} ({change}); the tuned gains are "
        f"{verdict['tuned']}, the paper's {verdict[PAPER_GA_LABEL]} (pidga reproduce runs the paper's study)"
    )


def print_tune_report(result: Any, problem: Problem, written: list[Path]) -> None:
    rows = [("tuned", result.best.metrics)] + [(b.label, b.metrics) for b in result.baselines]
    ga = result.ga
    state = f"converged at generation {ga.converged_generation}" if ga.converged else f"stopped ({ga.stop_reason})"
    if ga.stop_reason == "plateau":
        state = f"stopped at its plateau (the last {ga.window} generations gained {100 * (ga.improvement or 0):.2g} %)"
    elif ga.improvement is not None:
        state += f"; the last {ga.window} generations gained {100 * ga.improvement:.2g} %"
    method = {"ga": "the GA", "cmaes": "CMA-ES", "de": "differential evolution", "random": "random search"}
    print(
        f"{problem.preset.robot.name}: {method.get(result.optimizer, result.optimizer)}, {ga.generations} generations, "
        f"{ga.evaluations} evaluations, {state}, {result.elapsed:.1f} s"
    )
    g = result.best.gains
    print("tuned gains (Kp, Ki, Kd per joint):")
    for j, name in enumerate(result.joint_names):
        print(f"  {name}: {g.kp[0, j]:.6g}, {g.ki[0, j]:.6g}, {g.kd[0, j]:.6g}")
    print("gains vector: " + ",".join(f"{x:.6g}" for x in g.to_vector()[0]))
    verdicts = {k: v["verdict"] for k, v in (result.stability or {}).items()}
    print(format_rows(rows, "metrics on the task:", verdicts))
    if result.stability:
        print("stability (the loop linearized at the task's poses; the run over 4x its horizon):")
        for line in summary_lines(result.stability):
            print("  " + line)
    screen = result.screening or {}
    if screen.get("evaluated"):
        what = "unstable or short of the margins" if screen["mode"] == "margins" else "unstable"
        print(
            f"stability screen ({screen['mode']}): {screen['not_simulated']} of {screen['evaluated']} individuals "
            f"not simulated ({what}; {screen['unstable']} unstable)"
        )
    if screen.get("scenario_rollouts_full"):
        done, full = screen["scenario_rollouts"], screen["scenario_rollouts_full"]
        print(
            f"scenario racing: {done:,} of {full:,} rollouts simulated ({100 * done / full:.0f} %; "
            f"{screen['active_scenarios']} scenarios active); the kept individuals on every scenario"
        )
    if result.robust is not None:
        print(robust_summary(result.robust))
    if result.baselines:
        from pidga.outputs.report import verdict

        base = result.baselines[0]
        stab = result.stability or {}
        sentence, _ = verdict({"metrics": result.best.metrics, "stability": stab.get("tuned")},
                              {"metrics": base.metrics}, base.label)  # fmt: skip
        print(sentence)
        paper = next((b for b in result.baselines if b.label == PAPER_GA_LABEL), None)
        if paper is not None:
            print(paper_line(result.best.metrics, paper.metrics, stab))
    for path in written:
        print(f"wrote {path}")
