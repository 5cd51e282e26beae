"""``report.html`` of an identification: the parameters with their standard errors, the fit's
honesty figures, and measured against predicted efforts on the held-out part of the log
(``torque_fit.png``, inlined: the page is self-contained)."""

from __future__ import annotations

import base64
import html
from pathlib import Path
from typing import Any

import numpy as np

from pidga.ident.fit import JOINT_KINDS, Identified
from pidga.outputs.plots import layout, pyplot, save_figure
from pidga.outputs.results import atomic_write_text

FIGURE = "torque_fit.png"
REPORT = "report.html"


def plot_fit(result: Identified, path: Path) -> Path:
    """Measured and predicted effort of every joint over the held-out samples."""
    plt = pyplot()
    n = len(result.joint_names)
    fig, axes = plt.subplots(n, 1, figsize=(9, 1.7 * n + 0.8), sharex=True, squeeze=False)
    for j, name in enumerate(result.joint_names):
        ax = axes[j, 0]
        ax.plot(result.holdout_t, result.holdout_measured[:, j], color="0.2", lw=1.2, label="measured (filtered)")
        ax.plot(result.holdout_t, result.holdout_predicted[:, j], color="tab:orange", lw=1.0, ls="--",
                label="identified model")  # fmt: skip
        ax.set_ylabel(f"{name}\n[N m]", fontsize=8)
        ax.text(0.01, 0.85, f"RMS residual {result.rms_holdout[j]:.3g} N m", transform=ax.transAxes, fontsize=8)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time [s] (held-out part of the log)")
    layout(fig, n, 1, "Measured against predicted joint effort, held out of the fit")
    return save_figure(fig, path)


def _row(cells: list[str]) -> str:
    return "<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>"


def _models(model: dict[str, Any] | None) -> str:
    """The candidate models' held-out residuals, the chosen one marked (empty: none chosen)."""
    if not model:
        return ""
    rows = []
    for c in model["candidates"]:
        chosen = c["model"] == model["chosen"]
        share = c["mean_held_out_share"]
        cell = (
            f"{share:.2%} (worst joint {max(c['held_out_share']):.2%})"
            if share is not None
            else html.escape(f"not fit: {c['why_not']}")
        )
        name = html.escape(c["model"]) + (" <b>(chosen)</b>" if chosen else "")
        rows.append(_row([name, cell]))
    return (
        "<h2>Model chosen by held-out error</h2><table><tr><th>model</th><th>held-out RMS residual / RMS effort, "
        f"mean</th></tr>{''.join(rows)}</table><p>{html.escape(model['reason'])}</p>"
    )


def render(
    result: Identified, robot_label: str, log_source: str, figure: Path | None, model: dict[str, Any] | None = None
) -> str:
    value = dict(zip(result.names, result.values, strict=True))
    std = dict(zip(result.names, result.std, strict=True))
    kinds = [k for k in JOINT_KINDS if f"{result.joint_names[0]}.{k}" in value]
    head = "".join(f"<th>{k} [{JOINT_KINDS[k]}]</th>" for k in kinds)
    rows = []
    for j, name in enumerate(result.joint_names):
        cells = [html.escape(name)]
        cells += [
            "not identified: bound"
            if f"{name}.{k}" in result.at_zero
            else f"{value[f'{name}.{k}']:.4g} &plusmn; {std[f'{name}.{k}']:.2g}"
            for k in kinds
        ]
        cells += [f"{result.rms_holdout[j]:.3g} / {result.rms_effort[j]:.3g}", f"{result.motion[j]:.3g}"]
        rows.append(_row(cells))
    table = (
        f"<table><tr><th>joint</th>{head}<th>held-out RMS residual / RMS effort [N m]</th>"
        f"<th>velocity RMS [rad/s]</th></tr>{''.join(rows)}</table>"
    )
    payload = ""
    if result.payload is not None:
        p = result.payload
        com = np.asarray(p["com"], dtype=float)
        com_std = np.asarray(p["com_std"], dtype=float)
        what = "Payload" if float(p["mass"]) >= 0 else "Taken off (a removed tool or hand)"  # type: ignore[arg-type]
        payload = (
            f"<h2>{what} on {html.escape(str(p['frame']))}</h2><p>mass {float(p['mass']):.4g} &plusmn; "  # type: ignore[arg-type]
            f"{float(p['mass_std']):.2g} kg; centre of mass ("  # type: ignore[arg-type]
            + ", ".join(f"{c:.4g} &plusmn; {s:.2g}" for c, s in zip(com, com_std, strict=True))
            + ") m in the link's axes</p>"
        )
    if result.inertial is not None:
        fit = result.inertial
        cells = [
            _row(
                [
                    html.escape(j),
                    f"{s:.4g} &plusmn; {e:.2g}" if j not in fit.kept else "1 (kept: the armature holds it)",
                ]
            )
            for j, s, e in zip(fit.bodies, fit.scale, fit.std, strict=True)
        ]
        payload += (
            "<h2>Mass and inertia factor of the body each joint moves</h2>"
            f"<table><tr><th>joint</th><th>factor</th></tr>{''.join(cells)}</table>"
        )
    held = (
        f"<p>Not identified, held at their bound (their estimate was negative): "
        f"{html.escape(', '.join(result.at_zero))}</p>"
        if result.at_zero
        else ""
    )
    image = ""
    if figure is not None and figure.is_file():
        data = base64.b64encode(figure.read_bytes()).decode("ascii")
        image = (
            f'<h2>Held-out check</h2><img alt="measured against predicted effort" src="data:image/png;base64,{data}">'
        )
    cfg = result.config
    title = html.escape(robot_label)
    return f"""<!doctype html><html><head><meta charset="utf-8"><title>pidga identify: {title}</title>
<style>body{{font-family:sans-serif;max-width:1000px;margin:2em auto}}td,th{{border:1px solid #ccc;padding:3px 6px}}
table{{border-collapse:collapse}}img{{max-width:100%}}</style></head><body>
<h1>Identified: {html.escape(robot_label)}</h1>
<p>Log: {html.escape(log_source)}. {result.samples} samples fitted, the last {result.holdout_samples} held out
({cfg.holdout:.0%} of the log), at {result.rate:.3g} Hz after a zero-phase Butterworth low-pass
(order {cfg.order}, {cfg.cutoff:g} Hz) of positions and efforts. Condition number of the column-scaled regressor:
{result.condition:.3g}. Each value is given &plusmn; its standard error (autocorrelation-consistent, with a
floor of 1 % of the value for the processing's own bias).</p>
{_models(model)}<h2>Per joint</h2>{table}{payload}{held}{image}
</body></html>
"""


def write_report(
    folder: Path, result: Identified, robot_label: str, log_source: str, model: dict[str, Any] | None = None
) -> Path:
    figure = plot_fit(result, folder / FIGURE)
    return atomic_write_text(folder / REPORT, render(result, robot_label, log_source, figure, model))
