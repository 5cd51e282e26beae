"""Figures from results (matplotlib, in the ``plot`` extra). Plots only read results.

The paper's figures: joint angles against the reference (its Fig. 5), errors (Fig. 6), control
torques (Fig. 7), and the GA's convergence curve.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pidga.exceptions import PidgaError
from pidga.optim.ga import GAResult
from pidga.outputs.results import atomic_write
from pidga.sim.result import SimResult

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from pidga.optim.comparison import Comparison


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


def pyplot() -> Any:
    """matplotlib's pyplot on the non-interactive Agg backend (a clear error without matplotlib)."""
    return _pyplot()


_KINDS = {
    "q": ("Joint position", "q [rad]"),
    "v": ("Joint velocity", "v [rad/s]"),
    "e": ("Tracking error", "e = q_ref - q [rad]"),
    "tau": ("Control torque", "tau [N m]"),
}
#: The URDF limit drawn on each kind of panel (both signs).
_LIMITS = {"v": "velocity_limit", "tau": "effort_limit"}


#: Margins of a figure, in inches: room for a two-line joint label and its tick labels on the
#: left of each column, the time axis below, the title above. Fixed rather than measured
#: (``tight_layout`` draws every tick label once more to measure it: 40 % of a run's figures).
_LEFT, _RIGHT, _BOTTOM, _TOP, _GAP = 0.95, 0.15, 0.5, 0.5, 0.18


def layout(fig: Figure, rows: int, cols: int, title: str | None = None) -> None:
    """Place a ``rows`` x ``cols`` grid of panels in ``fig`` with fixed margins (above), and
    ``title`` above them (a figure title; a single panel's own title fits the top margin too)."""
    width, height = fig.get_size_inches()
    panel_w = (width - _LEFT - _RIGHT - (cols - 1) * _LEFT) / cols
    panel_h = (height - _BOTTOM - _TOP - (rows - 1) * _GAP) / rows
    fig.subplots_adjust(left=_LEFT / width, right=1 - _RIGHT / width, bottom=_BOTTOM / height,
                        top=1 - _TOP / height, wspace=_LEFT / panel_w, hspace=_GAP / panel_h)  # fmt: skip
    if title is not None:  # a fixed distance from the top, however tall the figure
        fig.suptitle(title, y=1 - 0.12 / height, va="top")


def plot_joints(runs: Sequence[Run], kind: str, title: str | None = None) -> Figure:
    """One panel per joint of ``q`` or ``v`` (with the reference), ``e`` or ``tau`` over time;
    velocity and torque panels draw the URDF limits. Many joints are laid out in a grid (up
    to three columns), so a 15-joint robot stays a readable page."""
    if kind not in _KINDS:
        raise PidgaError(f"plot kind must be one of {', '.join(_KINDS)}, got '{kind}'")
    _require_recorded(runs, (kind,))
    fig, grid = _joint_panels(len(runs[0].result.joint_names))
    _draw_joints(fig, grid, runs, kind, title)
    return fig


def _require_recorded(runs: Sequence[Run], kinds: Sequence[str]) -> None:
    for run in runs:
        if any(getattr(run.result, kind) is None for kind in kinds):
            raise PidgaError(f"run '{run.label}' was simulated without recording; nothing to plot")


def _joint_panels(n: int) -> tuple[Figure, np.ndarray]:
    """An empty figure of ``n`` joint panels sharing their time axis, and its grid of axes."""
    plt = _pyplot()
    cols = 1 if n <= 4 else 2 if n <= 8 else 3
    rows = math.ceil(n / cols)
    fig, grid = plt.subplots(
        rows, cols, figsize=(8 if cols == 1 else 5 * cols, 2.0 * rows + 0.9), sharex=True, squeeze=False
    )
    axes = grid.reshape(-1)
    for k in range(n, rows * cols):  # an empty slot: the panel above it carries the time axis
        axes[k].set_visible(False)
        axes[k - cols].xaxis.set_tick_params(labelbottom=True)
        axes[k - cols].set_xlabel("t [s]")
    for ax in grid[-1, :]:
        ax.set_xlabel("t [s]")
    return fig, grid


def _clear_joints(grid: np.ndarray) -> None:
    """The panels of :func:`_joint_panels` as they were before anything was drawn, their axes
    and tick objects kept for the next kind."""
    for ax in grid.reshape(-1):
        for artist in [*ax.lines, *ax.texts]:
            artist.remove()
        if ax.get_legend() is not None:
            ax.get_legend().remove()
        ax.relim()  # no data left: the next lines set the limits afresh
        ax.set_prop_cycle(None)  # the colours start again at the first


def _draw_joints(fig: Figure, grid: np.ndarray, runs: Sequence[Run], kind: str, title: str | None) -> None:
    first = runs[0].result
    n = len(first.joint_names)
    axes = grid.reshape(-1)
    name, ylabel = _KINDS[kind]
    limits = getattr(first, _LIMITS.get(kind, ""), None)
    for j in range(n):
        ax = axes[j]
        if kind in ("q", "v"):
            ax.plot(first.t, (first.q_ref if kind == "q" else first.v_ref)[:, j], "k--", lw=1.2, label="reference")
        if limits is not None and np.isfinite(limits[j]):
            peak = max(float(np.abs(getattr(run.result, kind)[run.index, :, j]).max()) for run in runs)
            if limits[j] <= 2.0 * peak:
                for sign in (1.0, -1.0):
                    ax.axhline(sign * limits[j], color="r", ls=":", lw=1.0, label="URDF limit" if sign > 0 else None)
            else:  # far off the data: say it instead of squashing the curves
                ax.text(0.99, 0.03, f"URDF limit ±{limits[j]:.3g}, off scale", transform=ax.transAxes,
                        ha="right", va="bottom", fontsize=7, color="r")  # fmt: skip
        for run in runs:
            ax.plot(run.result.t, getattr(run.result, kind)[run.index, :, j], lw=1.4, label=run.label)
        ax.set_ylabel(f"{first.joint_names[j]}\n{ylabel}", fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    rows, cols = grid.shape
    layout(fig, rows, cols, title or name)


def plot_scenario_band(
    results: Sequence[SimResult], names: Sequence[str], worst: int, title: str = "Tuned gains over the model variants"
) -> Figure:
    """One panel per joint: the tuned gains' position on every model variant of the nominal task
    as a band (min to max over variants), the nominal model's line, and the worst variant's."""
    plt = _pyplot()
    first = results[0]
    n = len(first.joint_names)
    cols = 1 if n <= 4 else 2 if n <= 8 else 3
    rows = math.ceil(n / cols)
    fig, grid = plt.subplots(
        rows, cols, figsize=(8 if cols == 1 else 5 * cols, 2.0 * rows + 0.9), sharex=True, squeeze=False
    )
    axes = grid.reshape(-1)
    for k in range(n, rows * cols):
        axes[k].set_visible(False)
    stack = [r.q[0] for r in results if r.q is not None]
    t = first.t
    length = min(len(q) for q in stack)
    band = np.stack([q[:length] for q in stack])
    for j in range(n):
        ax = axes[j]
        ax.plot(t, first.q_ref[:, j], "k--", lw=1.0, label="reference")
        ax.fill_between(t[:length], band[:, :, j].min(axis=0), band[:, :, j].max(axis=0), alpha=0.3,
                        label=f"spread over {len(stack)} models")  # fmt: skip
        ax.plot(t[:length], band[0, :, j], lw=1.3, label="nominal model")
        ax.plot(t[:length], band[worst, :, j], lw=1.3, color="C3", label=f"worst: {names[worst]}")
        ax.set_ylabel(f"{first.joint_names[j]}\nq [rad]", fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=7)
    for ax in grid[-1, :]:
        ax.set_xlabel("t [s]")
    layout(fig, rows, cols, title)
    return fig


def plot_convergence(
    ga: GAResult, title: str = "GA convergence", ylabel: str = "cost: ISE summed over joints [rad^2 s]"
) -> Figure:
    """Best, mean and worst cost per generation (log scale), with the convergence generation.
    The axis spans the best costs up to 1000x the final one: what lies above (a first
    generation's penalised best, a population's mean and worst that hold unstable, infeasible
    or diverged individuals: 1e6 to 1e12 and more) leaves it at the top, and the legend says
    so, rather than squash the best into a line at the bottom."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4))
    gens = np.arange(1, ga.best.size + 1)
    best = np.asarray(ga.best, dtype=float)
    finite = best[np.isfinite(best) & (best > 0)]
    top = 2.0 * min(float(finite.max()), 1000.0 * float(finite.min())) if finite.size else None
    above = top is not None and bool(np.nanmax(np.asarray(ga.worst, dtype=float)) > top)
    ax.semilogy(gens, best, lw=1.8, label="best")
    ax.semilogy(gens, ga.mean, lw=1.0, label="mean")
    ax.semilogy(gens, ga.worst, lw=0.8, alpha=0.6, label="worst")
    if above:
        ax.plot([], [], " ", label="above the axis: penalised individuals")
    if top is not None:
        ax.set_ylim(0.5 * float(finite.min()), top)
    what = "converged" if ga.converged else f"stopped: {ga.stop_reason}; last improvement"
    ax.axvline(ga.converged_generation, color="k", ls=":", lw=1, label=f"{what} (gen {ga.converged_generation})")
    ax.set_xlabel("generation")
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    layout(fig, 1, 1)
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
    layout(fig, 1, 1)
    return fig


def save_figure(fig: Figure, path: str | Path) -> Path:
    """Save a figure as PNG atomically and close it."""
    saved = _save(fig, path)
    _pyplot().close(fig)
    return saved


def _save(fig: Figure, path: str | Path) -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return atomic_write(path, lambda h: h.write(buf.getvalue()))


def save_joint_figures(out_dir: str | Path, runs: Sequence[Run]) -> list[Path]:
    """Write ``joint_angles.png``, ``velocities.png``, ``errors.png`` and ``torques.png``."""
    out = Path(out_dir)
    _require_recorded(runs, tuple(_KINDS))  # before any file is written
    # One figure drawn four times (its panels and tick objects made once), each saved before
    # the next: the pictures of four new figures (to round-off in an axis limit), in 0.7x the
    # time for a UR5 or a Panda, 0.9x for the paper's arm, 0.6x for a TIAGo.
    fig, grid = _joint_panels(len(runs[0].result.joint_names))
    paths: list[Path] = []
    try:
        for kind, title, name in (
            ("q", "Joint angles and reference", "joint_angles.png"),
            ("v", "Joint velocities and URDF limits", "velocities.png"),
            ("e", "Tracking errors", "errors.png"),
            ("tau", "Control torques and effort limits", "torques.png"),
        ):
            _clear_joints(grid)
            _draw_joints(fig, grid, runs, kind, title)
            paths.append(_save(fig, out / name))
    finally:
        _pyplot().close(fig)
    return paths


def save_report_figures(
    out_dir: str | Path, runs: Sequence[Run], ga: GAResult | None = None, method: str = "ga"
) -> list[Path]:
    """Write ``joint_angles.png``, ``velocities.png``, ``errors.png``, ``torques.png`` and
    ``convergence.png`` (titled by the search ``method``'s name)."""
    out = Path(out_dir)
    paths = save_joint_figures(out, runs)
    if ga is not None:
        from pidga.optim.methods import TITLES

        title = f"{TITLES.get(method, method)} convergence"
        paths.append(save_figure(plot_convergence(ga, title), out / "convergence.png"))
    return paths
