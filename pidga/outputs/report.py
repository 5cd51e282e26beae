"""``report.html``: one self-contained page per run that a person reads in ten seconds.

Built from ``results.json`` and the figures beside it (inlined as base64 PNG: no network, no
external scripts or fonts), so ``pidga report DIR`` rebuilds it at any time. It holds the run's
header (robot, joints, task, controller, optimizer and budget, wall time, versions, the command
that reproduces it), a one-line verdict that says what the tuned gains win *and* lose, the
gains and the per-joint metrics beside the URDF limits, the warnings, the figures, and the
Meshcat replay (``replay.html``, embedded and linked). A ``pidga reproduce`` folder adds the
paper's comparison and where the paper's text is wrong.
"""

from __future__ import annotations

import base64
import html
import math
from pathlib import Path
from typing import Any

from pidga.outputs.results import atomic_write_text, read_results

FILENAME = "report.html"
#: The figures, in the order shown, with their captions.
FIGURES = (
    ("joint_angles.png", "Joint positions and the reference"),
    ("velocities.png", "Joint velocities and the URDF velocity limits"),
    ("errors.png", "Tracking errors"),
    ("torques.png", "Torques and the URDF effort limits"),
    ("convergence.png", "Convergence of the search"),
    ("scenarios.png", "The tuned gains on every model variant: the spread, the nominal and the worst"),
)
#: Where the paper's text is wrong (its facts are in the repository's docs/paper.md).
PAPER_NOTES = (
    "The Coriolis term is misprinted: its second entry should be +m2 l1 l2 sin(q2) q1'^2 "
    "(what Pinocchio's RNEA gives), not -m2 l1 l2 sin(q2) q1' q2'.",
    "Table 1 is garbled (every cell reads 97.4700): the GA gains are taken from the text of section 4.3.",
    "No horizon, step or solver is given: 5 s at 1 ms stands in for the infinite ISE integral.",
    "The gain bounds are not stated; every reported gain lies in [0, 100], which is used.",
    "The paper's GA result is not the optimum in [0, 100]^6: pidga finds lower ISE with gains on the bounds.",
)
_STYLE = """
body{font:14px/1.45 system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:24px auto;max-width:1100px;
color:#1b1f24;padding:0 16px}h1{font-size:22px;margin:0 0 4px}h2{font-size:17px;margin:26px 0 8px;
border-bottom:1px solid #ddd;padding-bottom:3px}table{border-collapse:collapse;margin:6px 0 10px;font-size:13px;
display:block;max-width:100%;overflow-x:auto}
th,td{border:1px solid #ccc;padding:3px 7px;text-align:right}th{background:#f2f4f7}td.l,th.l{text-align:left}
.verdict{background:#eef6ee;border-left:4px solid #3a8f3a;padding:8px 12px;margin:12px 0}
.bad-verdict{background:#fdecee;border-left-color:#b00020}
.warn{background:#fff6e5;border-left:4px solid #d08a00;padding:6px 12px;margin:4px 0}
.warn pre{background:none;margin:4px 0 0;padding:0;overflow-x:auto}
.bad{color:#b00020;font-weight:bold}figure{margin:14px 0}figure img{max-width:100%;border:1px solid #ddd}
figcaption{color:#555;font-size:12px}code{background:#f2f4f7;padding:1px 4px;border-radius:3px;overflow-wrap:anywhere}
.meta td{text-align:left}iframe{width:100%;height:520px;border:1px solid #ccc}
"""


def _fmt(x: Any, digits: int = 4) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float) and not math.isfinite(x):
        return "-"
    if isinstance(x, (int, float)):
        return f"{x:.{digits}g}"
    return html.escape(str(x))


def load(folder: str | Path) -> tuple[Path, dict[str, Any]]:
    """The run folder and its ``results.json``; :class:`ConfigError` naming what is wrong."""
    path, data = read_results(folder, "report")
    return path.parent, data


def verdict(tuned: dict[str, Any], base: dict[str, Any], label: str) -> tuple[str, bool]:
    """One sentence with per-joint truth: which gains win on ISE, whether the tuned gains are
    stable with margin (``tuned["stability"]``, when judged), which joints are not settled,
    overshoot more or settle later than with the baseline. Returns ``(sentence, good)``:
    ``good`` only when the tuned gains win and nothing of the above is wrong."""
    a, b = tuned["metrics"], base["metrics"]
    if a.get("diverged") or b.get("diverged"):
        who = "the tuned gains" if a.get("diverged") else label
        return f"{who} diverged: compare nothing else.", False
    ise_a, ise_b = a["ise"], b["ise"]
    better = ise_a <= ise_b
    parts = [f"tuned gains {'beat' if better else 'lose to'} {label} on ISE ({ise_a:.4g} vs {ise_b:.4g})"]
    bad = not better
    stability = tuned.get("stability")
    if stability and stability["verdict"] != "ok":
        lin = stability["linear"]
        parts.insert(0, f"the tuned gains are {stability['verdict'].upper()} (|z|max {lin['spectral_radius']:.4f}; "
                     + "; ".join(lin["failures"][:3]) + ")")  # fmt: skip
        bad = True
    joints = list(a["joints"])
    loose = [j for j in joints if a["joints"][j].get("settled") is False]
    if loose:
        parts.append(f"not settled: {', '.join(loose)}")
        bad = True

    def value(row: dict[str, Any], j: str, key: str) -> float:
        v = row["joints"][j].get(key)
        return math.inf if v is None else float(v)

    worse = [j for j in joints if value(a, j, "overshoot") > value(b, j, "overshoot") + 1.0]
    if worse:
        pairs = [f"{j} ({_fmt(value(a, j, 'overshoot'), 3)} % vs {_fmt(value(b, j, 'overshoot'), 3)} %)" for j in worse]
        parts.append("more overshoot on " + ", ".join(pairs))
    later = [j for j in joints if value(a, j, "settling_time") > value(b, j, "settling_time")]

    def settle(row: dict[str, Any], j: str) -> str:
        t = value(row, j, "settling_time")
        return "never" if math.isinf(t) else f"{_fmt(t, 3)} s"

    if later:
        pairs = [f"{j} ({settle(a, j)} vs {settle(b, j)})" for j in later]
        parts.append("settles later on " + ", ".join(pairs))
    if not worse and not later:
        parts.append("no joint overshoots more or settles later")
    return "; ".join(parts) + ".", not bad


def _stability(stability: dict[str, Any]) -> str:
    """Every gain set's verdict, poles and margins per joint (the loop broken at the joint's actuator)."""
    parts = [
        "<h2>Stability</h2><p>The closed loop linearized as it is simulated, at poses from the start to the "
        "target; the margins of each joint's loop broken at its actuator, the other joints closed (the smallest "
        "over the poses); and the torque oscillation over a longer horizon, the last second against the second "
        "after the move.</p>"
    ]
    for label, entry in stability.items():
        lin, growth = entry["linear"], entry["growth"]
        cls = "" if entry["verdict"] == "ok" else " class=bad"
        parts.append(
            f"<p><b>{html.escape(label)}</b>: <span{cls}>{entry['verdict'].upper()}</span>; largest pole |z| "
            f"{lin['spectral_radius']:.5f}, least damping ratio {lin['least_damping']:.3f} at "
            f"{_fmt(lin['least_damped_hz'], 4)} Hz (mode of {html.escape(', '.join(lin['mode_joints']))})</p>"
        )
        req = lin["requirements"]
        head = ("<tr><th class='l'>joint</th><th>phase margin [deg]</th><th>gain margin [dB]</th>"
                "<th>delay margin [ms]</th><th>crossover [Hz]</th><th>oscillation last / first</th></tr>")  # fmt: skip
        rows = []
        for name, j in lin["joints"].items():
            pm, gm, dm = j["phase_margin_deg"], j["gain_margin_db"], j["delay_margin_s"]
            pm_bad = pm is not None and pm < req["min_phase_margin_deg"]
            gm_bad = gm is not None and gm < req["min_gain_margin_db"]
            ratio = growth["joints"][name]["ratio"]
            sustained = ratio > growth.get("marginal_ratio", 1.0)
            rows.append(
                f"<tr><td class='l'>{html.escape(name)}</td><td{' class=bad' if pm_bad else ''}>{_fmt(pm, 3)}</td>"
                f"<td{' class=bad' if gm_bad else ''}>{_fmt(gm, 3)}</td>"
                f"<td>{_fmt(None if dm is None else 1e3 * dm, 3)}</td><td>{_fmt(j['crossover_hz'], 3)}</td>"
                f"<td{' class=bad' if sustained else ''}>{_fmt(ratio, 3)}</td></tr>"
            )
        parts.append(f"<table>{head}{''.join(rows)}</table>")
        parts.append(f"<p>Oscillation sustained above {_fmt(growth.get('marginal_ratio'), 3)} of the first second's "
                     f"amplitude, growing above 1 (over {_fmt(growth['horizon'], 3)} s).</p>")  # fmt: skip
    return "".join(parts)


def _gains_table(entries: list[dict[str, Any]], joints: list[str]) -> str:
    """A row per joint, Kp, Ki and Kd of each gain set beside each other (it fits the page for
    any number of joints), the costs in the last row."""
    top = "".join(f"<th colspan='3'>{html.escape(e['label'])}</th>" for e in entries)
    sub = "<th>Kp</th><th>Ki</th><th>Kd</th>" * len(entries)
    rows = []
    for j, name in enumerate(joints):
        cells = "".join(
            f"<td>{_fmt(e['gains']['kp'][j])}</td><td>{_fmt(e['gains']['ki'][j])}</td><td>{_fmt(e['gains']['kd'][j])}</td>"
            for e in entries
        )
        rows.append(f"<tr><td class='l'>{html.escape(name)}</td>{cells}</tr>")
    costs = "".join(f"<td colspan='3'>{_fmt(e.get('fitness'))}</td>" for e in entries)
    rows.append(f"<tr><td class='l'>cost</td>{costs}</tr>")
    return f"<table><tr><th class='l'>joint</th>{top}</tr><tr><th></th>{sub}</tr>{''.join(rows)}</table>"


_COLUMNS = (
    ("ise", "ISE [rad&sup2; s]"), ("iae", "IAE [rad s]"), ("overshoot", "overshoot [%]"), ("rise_time", "rise [s]"),
    ("settling_time", "settling [s]"), ("steady_state_error", "ss error [rad]"), ("peak_torque", "peak |&tau;| [N m]"),
    ("effort_limit", "effort limit [N m]"), ("saturated", "at limit [% of run]"), ("peak_velocity", "peak |v| [rad/s]"),
    ("velocity_limit", "velocity limit [rad/s]"), ("settled", "settled"),
)  # fmt: skip


def _metrics_table(entries: list[dict[str, Any]]) -> str:
    head = "".join(f"<th>{h}</th>" for _, h in _COLUMNS)
    rows = []
    for e in entries:
        m = e["metrics"]
        for name, joint in m["joints"].items():
            cells = []
            for key, _ in _COLUMNS:
                value = joint.get(key)
                if key == "saturated" and value is not None:
                    value = 100.0 * value
                bad = (key == "velocity_limit" and (joint.get("velocity_ratio") or 0) > 1) or (
                    key == "settled" and value is False
                )
                cells.append(f"<td{' class=bad' if bad else ''}>{_fmt(value)}</td>")
            rows.append(
                f"<tr><td class='l'>{html.escape(e['label'])}</td><td class='l'>{html.escape(name)}</td>"
                + "".join(cells)
                + "</tr>"
            )
        if m.get("diverged"):
            rows.append(
                f"<tr><td class='l bad' colspan='{len(_COLUMNS) + 2}'>{html.escape(e['label'])}: DIVERGED</td></tr>"
            )
    return f"<table><tr><th class='l'>gains</th><th class='l'>joint</th>{head}</tr>{''.join(rows)}</table>"


def _header(data: dict[str, Any]) -> str:
    task, controller = data.get("task") or {}, data.get("controller") or {}
    law = controller.get("law", "paper") + (
        f" ({controller.get('distro')})" if controller.get("law") == "ros2-jtc" else ""
    )
    options = [f"law {law}", f"saturation {'on' if controller.get('saturate', True) else 'off'}",
               f"anti-windup {'on' if controller.get('anti_windup', True) else 'off'}"]  # fmt: skip
    if controller.get("control_period"):
        options.append(f"period {controller['control_period']:g} s")
    versions = ", ".join(f"{k} {v}" for k, v in (data.get("versions") or {}).items() if v)
    state = (
        f"converged at generation {data.get('converged_generation')}"
        if data.get("converged")
        else f"stopped ({data.get('stop_reason')})"
    )
    rows = [
        ("robot", f"{data.get('robot_name') or ''} ({data.get('robot')})"),
        ("controlled joints", ", ".join(data.get("joint_names", []))),
        ("task", f"{task.get('description', '')} from q0 = {_vec(task.get('q0'))} to {_vec(task.get('target'))}; "
                 f"dt {task.get('dt')} s, {task.get('integrator')}"),
        ("controller", ", ".join(options)),
        ("optimizer", f"{data.get('optimizer')}: {data.get('generations')} generations, "
                      f"{data.get('evaluations')} evaluations, {state}"),
        ("wall time", f"{_fmt(data.get('elapsed'), 3)} s"),
        ("versions", versions),
        ("reproduce with", f"<code>{html.escape(data['command'])}</code>" if data.get("command") else "-"),
    ]  # fmt: skip
    body = "".join(
        f"<tr><th class='l'>{k}</th><td>{v if k == 'reproduce with' else html.escape(str(v))}</td></tr>"
        for k, v in rows
    )
    return f"<table class='meta'>{body}</table>"


def _vec(values: Any) -> str:
    return "-" if values is None else "[" + ", ".join(f"{float(v):.4g}" for v in values) + "]"


def _figures(out: Path) -> str:
    parts = []
    for name, caption in FIGURES:
        path = out / name
        if path.is_file():
            data = base64.b64encode(path.read_bytes()).decode("ascii")
            image = f"<img alt='{caption}' src='data:image/png;base64,{data}'>"
            parts.append(f"<figure>{image}<figcaption>{caption} ({name})</figcaption></figure>")
    return "".join(parts) or "<p>No figures in this folder.</p>"


def _robust(robust: dict[str, Any]) -> str:
    """Scenarios: every gain set's nominal, mean, worst and feasibility, on the tuning scenarios
    and the held-out ones, and the tuned gains' constraint margins per scenario."""

    from pidga.outputs.scenario_text import WORDS, scenario_count, shortfall

    def summary(rows: dict[str, Any], labels: list[str], per: dict[str, Any]) -> str:
        head = "<tr><th class='l'>gains</th><th>nominal cost</th><th>mean</th><th>worst</th><th>constraints</th></tr>"
        body = "".join(
            f"<tr><td class='l'>{html.escape(k)}</td><td>{_fmt(rows[k]['nominal'])}</td>"
            f"<td>{_fmt(rows[k]['mean'])}</td>"
            f"<td>{_fmt(rows[k]['worst'])}</td><td class='l{'' if rows[k]['feasible'] else ' bad'}'>"
            + ("met on every scenario" if rows[k]["feasible"] else html.escape(shortfall(per.get(k) or []) or "missed"))
            + "</td></tr>"
            for k in labels
        )
        return f"<table>{head}{body}</table>"

    labels = list(robust["summary"])
    parts = [f"<h2>Scenarios ({scenario_count(robust['scenarios'])}; cost aggregated as "
             f"{html.escape(robust['aggregate'])})</h2>"]  # fmt: skip
    parts.append(
        "<p>The <b>tuning scenarios</b> are the tasks the search tuned on, each on every model variant it "
        "considered (the nominal model first); a gain set <b>meets the constraints</b> when every constraint "
        "holds on every scenario. The <b>held-out check</b> draws fresh model variants (another seed) that the "
        "search never saw, and judges the same gain sets there.</p>"
    )
    parts.append(summary(robust["summary"], labels, robust.get("per_scenario") or {}))
    held = robust.get("holdout")
    if held:
        parts.append(f"<p>Held-out check: {scenario_count(held['scenarios'])} (seed {held['seed']}).</p>")
        parts.append(summary(held, labels, held.get("per_scenario") or {}))
    tuned = robust["per_scenario"][labels[0]]
    names = list(tuned[0]["constraints"]) if tuned else []
    head = "".join(
        f"<th>{html.escape(WORDS.get(n, (n, ''))[0])} margin [{html.escape(WORDS.get(n, ('', ''))[1])}]</th>"
        for n in names
    )
    body = "".join(
        f"<tr><td class='l'>{html.escape(r['scenario'])}</td><td>{_fmt(r['cost'])}</td>"
        + "".join(
            f"<td{'' if r['constraints'][n]['met'] else ' class=bad'}>{_fmt(r['constraints'][n]['margin'])}</td>"
            for n in names
        )  # fmt: skip
        + "</tr>"
        for r in tuned
    )
    parts.append(
        f"<table><tr><th class='l'>scenario ({html.escape(labels[0])})</th><th>cost</th>{head}</tr>{body}</table>"
    )
    return "".join(parts)


def _warning(text: str) -> str:
    """One warning: its sentence, and the aligned rows under it (a table in the terminal) kept
    as rows rather than run into the sentence."""
    first, _, rows = text.partition("\n")
    table = f"<pre>{html.escape(rows)}</pre>" if rows.strip() else ""
    return f"<div class='warn'>{html.escape(first)}{table}</div>"


def render(out: Path, data: dict[str, Any]) -> str:
    """The report page for the run in folder ``out`` with results ``data``."""
    entries = [data["best"], *data.get("baselines", [])]
    if data.get("paper_ga"):
        entries.insert(1, data["paper_ga"])
    joints = list(data.get("joint_names", []))
    title = f"pidga: {data.get('robot_name') or data.get('robot')}"
    sections = [f"<h1>{html.escape(title)}</h1>", _header(data)]
    if data.get("baselines"):
        stability = data.get("stability") or {}
        base = data["baselines"][0]
        sentence, good = verdict({**data["best"], "stability": stability.get("tuned")}, base, base["label"])
        sections.append(f"<div class='verdict{'' if good else ' bad-verdict'}'>" + html.escape(sentence) + "</div>")
    warnings = data.get("warnings") or []
    sections.append("<h2>Warnings</h2>" + ("".join(_warning(w) for w in warnings) or "<p>None.</p>"))
    sections += ["<h2>Gains</h2>", _gains_table(entries, joints)]
    sections += ["<h2>Metrics per joint</h2>", _metrics_table(entries)]
    if data.get("paper_ga"):
        notes = "".join(f"<li>{html.escape(n)}</li>" for n in PAPER_NOTES)
        sections.append(
            "<h2>The paper</h2><p>PID1 is the paper's hand-tuned baseline, 'paper GA' the gains its text "
            f"reports, 'tuned' what pidga finds with the paper's GA settings.</p><ul>{notes}</ul>"
        )
    if data.get("stability"):
        sections.append(_stability(data["stability"]))
    if data.get("robust"):
        sections.append(_robust(data["robust"]))
    sections += ["<h2>Figures</h2>", _figures(out)]
    if (out / "replay.html").is_file():
        sections.append(
            "<h2>Replay</h2><p>Tuned beside the baseline in Meshcat (<a href='replay.html'>open replay.html "
            "on its own</a>).</p><iframe src='replay.html' title='replay'></iframe>"
        )
    return (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>"
        + "".join(sections)
        + "</body></html>\n"
    )


def write_report(folder: str | Path) -> Path:
    """Write (atomically) ``report.html`` for the run in ``folder``; returns its path."""
    out, data = load(folder)
    return atomic_write_text(out / FILENAME, render(out, data))


def compare_report(folder: str | Path, robot: str, table_text: str, command: str = "") -> Path:
    """``report.html`` of ``pidga compare``: the table and ``comparison.png`` (inlined)."""
    out = Path(folder)
    figure = out / "comparison.png"
    image = ""
    if figure.is_file():
        data = base64.b64encode(figure.read_bytes()).decode("ascii")
        image = f'<img alt="best cost against evaluations, per method" src="data:image/png;base64,{data}">'
    page = f"""<!doctype html><html><head><meta charset="utf-8"><title>pidga compare: {html.escape(robot)}</title>
<style>body{{font-family:sans-serif;max-width:1000px;margin:2em auto}}pre{{background:#f4f4f4;padding:8px}}
img{{max-width:100%}}</style></head><body><h1>Optimizers on {html.escape(robot)}</h1>
<p>Every method ran the same budget of evaluations from the same seeds. "evals to 1%": evaluations until the
best cost came within 1 % of the reference cost (best, median and worst seed; "never": not within the budget).</p>
<pre>{html.escape(table_text)}</pre>{image}
<p>Command: <code>{html.escape(command)}</code></p></body></html>
"""
    return atomic_write_text(out / FILENAME, page)
