"""Figures from results (matplotlib, in the ``plot`` extra). Plots only read results.

The paper's figures: joint angles against the reference (its Fig. 5), errors (Fig. 6), control
torques (Fig. 7), and the GA's convergence curve.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .exceptions import PidgaError
from .ga import GAResult
from .results import atomic_write
from .simulate import SimResult

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .compare import Comparison


@dataclass(frozen=True)
class Run:
    """One labelled individual of a simulation, for plotting.

    Attributes:
        label: Legend text.
        result: A recorded simulation.
        index: Which individual of ``result``.
    """

    label: str
    result: SimResult
    index: int = 0


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise PidgaError("plots need matplotlib: pip install 'pidga[plot]'") from None
    return plt


_KINDS = {
    "q": ("Joint position", "q [rad]"),
    "e": ("Tracking error", "e = q_ref - q [rad]"),
    "tau": ("Control torque", "tau [N m]"),
}


def plot_joints(runs: Sequence[Run], kind: str, title: str | None = None) -> Figure:
    """One panel per joint of ``q`` (with the reference), ``e`` or ``tau`` over time."""
    if kind not in _KINDS:
        raise PidgaError(f"plot kind must be one of {', '.join(_KINDS)}, got '{kind}'")
    plt = _pyplot()
    first = runs[0].result
    n = len(first.joint_names)
    fig, axes = plt.subplots(n, 1, figsize=(8, 2.2 * n + 0.8), sharex=True, squeeze=False)
    name, ylabel = _KINDS[kind]
    for j in range(n):
        ax = axes[j, 0]
        if kind == "q":
            ax.plot(first.t, first.q_ref[:, j], "k--", lw=1.2, label="reference")
        for run in runs:
            data = getattr(run.result, kind)
            if data is None:
                raise PidgaError(f"run '{run.label}' was simulated without recording; nothing to plot")
            ax.plot(run.result.t, data[run.index, :, j], lw=1.4, label=run.label)
        ax.set_ylabel(f"{first.joint_names[j]}\n{ylabel}", fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(title or name)
    fig.tight_layout()
    return fig


def plot_convergence(ga: GAResult, title: str = "GA convergence") -> Figure:
    """Best, mean and worst cost per generation (log scale), with the convergence generation."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4))
    gens = np.arange(1, ga.best.size + 1)
    ax.semilogy(gens, ga.best, lw=1.8, label="best")
    ax.semilogy(gens, ga.mean, lw=1.0, label="mean")
    ax.semilogy(gens, ga.worst, lw=0.8, alpha=0.6, label="worst")
    what = "converged" if ga.converged else f"stopped: {ga.stop_reason}; last improvement"
    ax.axvline(ga.converged_generation, color="k", ls=":", lw=1, label=f"{what} (gen {ga.converged_generation})")
    ax.set_xlabel("generation")
    ax.set_ylabel("cost")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    return fig


def plot_comparison(comparison: Comparison, title: str = "Optimizers on one task") -> Figure:
    """Best cost against evaluations, per method: the median over seeds and its min-max band,
    with the reference cost dashed."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    grid = np.unique(np.linspace(1, comparison.budget, 200).astype(int))
    for name in comparison.optimizers:
        curves = np.array([[t.cost_at(int(b)) for b in grid] for t in comparison.of(name)])
        ok = np.isfinite(curves).all(axis=0)
        (line,) = ax.semilogy(grid[ok], np.median(curves[:, ok], axis=0), lw=1.8, label=name)
        ax.fill_between(
            grid[ok], curves[:, ok].min(axis=0), curves[:, ok].max(axis=0), color=line.get_color(), alpha=0.2
        )
    ax.axhline(comparison.reference, color="k", ls="--", lw=1, label=f"reference ({comparison.reference_source})")
    ax.set_xlabel("evaluations")
    ax.set_ylabel("best cost (median, min-max over seeds)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    return fig


def save_figure(fig: Figure, path: str | Path) -> Path:
    """Save a figure as PNG atomically and close it."""
    plt = _pyplot()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return atomic_write(path, lambda h: h.write(buf.getvalue()))


def save_report_figures(out_dir: str | Path, runs: Sequence[Run], ga: GAResult | None = None) -> list[Path]:
    """Write ``joint_angles.png``, ``errors.png``, ``torques.png`` and ``convergence.png``."""
    out = Path(out_dir)
    paths = [
        save_figure(plot_joints(runs, "q", "Joint angles and reference"), out / "joint_angles.png"),
        save_figure(plot_joints(runs, "e", "Tracking errors"), out / "errors.png"),
        save_figure(plot_joints(runs, "tau", "Control torques"), out / "torques.png"),
    ]
    if ga is not None:
        paths.append(save_figure(plot_convergence(ga), out / "convergence.png"))
    return paths
