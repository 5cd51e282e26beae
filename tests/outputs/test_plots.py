"""The convergence figure: named by the search that ran, scaled to the best costs."""

from __future__ import annotations

import numpy as np

from pidga.optim.optimizer import OptimizerResult
from pidga.outputs import plots


def _history(first_best: float) -> OptimizerResult:
    best = np.r_[first_best, 6e-5 * np.ones(5), 5e-5 * np.ones(24)]
    return OptimizerResult(
        x=np.zeros(3), cost=5e-5, generations=30, evaluations=300, converged=False, converged_generation=29,
        stop_reason="max_generations", best=best, mean=np.full(30, 1e12), worst=np.full(30, 3e12),
        best_x=np.zeros((30, 3)), elapsed=1.0,
    )  # fmt: skip


def test_penalised_individuals_do_not_squash_the_best_costs():
    fig = plots.plot_convergence(_history(2e12))
    ax = fig.axes[0]
    low, high = ax.get_ylim()
    assert low <= 5e-5 / 1.9 and 5e-5 * 1000 <= high <= 5e-5 * 2001  # the best's decades, not 1e-5..1e13
    assert "above the axis: penalised individuals" in [t.get_text() for t in ax.get_legend().get_texts()]
    plots.pyplot().close(fig)
    fig = plots.plot_convergence(_history(1e-3))  # all within range: the axis holds it whole
    assert fig.axes[0].get_ylim()[1] >= 1e-3
    plots.pyplot().close(fig)


def test_the_convergence_figure_is_named_by_the_method(tmp_path, monkeypatch):
    titles = []
    monkeypatch.setattr(plots, "plot_joints", lambda *a, **k: plots.pyplot().figure())
    original = plots.plot_convergence
    monkeypatch.setattr(plots, "plot_convergence", lambda ga, title: titles.append(title) or original(ga, title))
    for method in ("cmaes", "ga", "de"):
        plots.save_report_figures(tmp_path, [], _history(1e-3), method)
    assert titles == ["CMA-ES convergence", "GA convergence", "Differential evolution convergence"]
