"""The convergence figure: named by the search that ran, scaled to the best costs; the joint
figures drawn in one reused figure are the pictures of new ones."""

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
    monkeypatch.setattr(plots, "save_joint_figures", lambda *a, **k: [])
    original = plots.plot_convergence
    monkeypatch.setattr(plots, "plot_convergence", lambda ga, title: titles.append(title) or original(ga, title))
    for method in ("cmaes", "ga", "de"):
        plots.save_report_figures(tmp_path, [], _history(1e-3), method)
    assert titles == ["CMA-ES convergence", "GA convergence", "Differential evolution convergence"]


def test_the_joint_figures_drawn_in_one_figure_are_those_of_new_figures(tmp_path, panda):
    """The report's four joint figures share one figure, cleared between kinds: each saved PNG
    shows what a new figure of that kind shows (seven joints: a grid with an empty slot; the
    limits drawn or said off scale), pixel for pixel except where an axis limit differs by
    round-off (a line's anti-aliasing over a few pixel rows)."""
    import matplotlib.image as mpimg

    import pidga

    task = pidga.Task.step(panda.home, panda.home + 0.3, 0.4)
    record = pidga.SimConfig(record=True)
    runs = [
        plots.Run("tuned", pidga.simulate(panda, pidga.default_gains(panda), task, config=record)),
        plots.Run("slow", pidga.simulate(panda, pidga.default_gains(panda, bandwidth=4.0), task, config=record)),
    ]
    (tmp_path / "shared").mkdir()
    paths = plots.save_joint_figures(tmp_path / "shared", runs)
    titles = {"q": "Joint angles and reference", "v": "Joint velocities and URDF limits", "e": "Tracking errors",
              "tau": "Control torques and effort limits"}  # fmt: skip
    assert [p.name for p in paths] == ["joint_angles.png", "velocities.png", "errors.png", "torques.png"]
    for path, kind in zip(paths, titles, strict=True):
        fresh = plots.save_figure(plots.plot_joints(runs, kind, titles[kind]), tmp_path / f"fresh-{kind}.png")
        a, b = mpimg.imread(path), mpimg.imread(fresh)
        assert a.shape == b.shape, kind
        rows = np.unique(np.nonzero(np.abs(a - b).max(axis=-1) > 0.02)[0])
        assert rows.size == 0 or (rows.size <= 6 and np.ptp(rows) <= 6), f"{kind}: pixel rows {rows} differ"


def test_a_run_without_recording_is_refused_before_any_figure_is_written(tmp_path, arm):
    import pytest

    import pidga

    task = pidga.Task.step(arm.home, arm.home + 0.3, 0.2)
    recorded = pidga.simulate(arm, pidga.default_gains(arm), task, config=pidga.SimConfig(record=True))
    bare = pidga.simulate(arm, pidga.default_gains(arm), task, config=pidga.SimConfig(record=False))
    runs = [plots.Run("tuned", recorded), plots.Run("bare", bare)]
    with pytest.raises(pidga.PidgaError, match="'bare' was simulated without recording"):
        plots.save_joint_figures(tmp_path, runs)
    with pytest.raises(pidga.PidgaError, match="'bare' was simulated without recording"):
        plots.plot_joints(runs, "tau")
    assert list(tmp_path.iterdir()) == []
