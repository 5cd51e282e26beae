"""Tables of metrics for the terminal."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from pidga.sim.metrics import Metrics


def format_table(metrics: Metrics, index: int, title: str) -> str:
    """A readable per-joint table of one individual's metrics."""
    row = metrics.row(index)
    return format_rows([("", row)], title)


def _fmt(x: Any, col: str = "") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "none" if col.endswith("limit") else "never"
    return f"{x:.4g}"


def format_rows(rows: Sequence[tuple[str, dict[str, Any]]], title: str, verdicts: dict[str, str] | None = None) -> str:
    """Per-joint metrics of several labelled gain sets, one table; ``verdicts`` (by label: ok,
    marginal, unstable) turn a gain set's closing "ok" into MARGINAL or UNSTABLE."""
    cols = (
        "ise", "iae", "overshoot", "rise_time", "settling_time", "steady_state_error", "peak_torque", "effort_limit",
        "peak_velocity", "velocity_limit",
    )  # fmt: skip
    heads = (
        "ISE rad2s", "IAE rad*s", "overshoot %", "rise s", "settle s", "ss err rad", "peak|tau|",
        "tau limit", "peak|v|", "v limit",
    )  # fmt: skip
    first_joints = rows[0][1]["joints"]
    label_w = max([5] + [len(label) for label, _ in rows])
    width = max(8, *(len(j) for j in first_joints))
    lines = [title]
    never = False
    header = (f"{'gains':<{label_w}} " if len(rows) > 1 or rows[0][0] else "") + f"{'joint':<{width}} "
    lines.append(header + " ".join(f"{h:>11}" for h in heads))
    for label, row in rows:
        for name, entry in row["joints"].items():
            prefix = f"{label:<{label_w}} " if len(rows) > 1 or label else ""
            lines.append(prefix + f"{name:<{width}} " + " ".join(f"{_fmt(entry.get(c), c):>11}" for c in cols))
        prefix = f"{label:<{label_w}} " if len(rows) > 1 or label else ""
        if row["diverged"]:
            until = row.get("ise_until_divergence")
            lines.append(prefix + f"DIVERGED (stopped; ISE until then {_fmt(until)}, not a cost to compare)")
        else:
            loose = [name for name, entry in row["joints"].items() if entry.get("settled") is False]
            never = never or bool(loose)
            stable = (verdicts or {}).get(label, "ok")
            states = ([] if stable == "ok" else [stable.upper()]) + (
                ["NOT SETTLED: " + ", ".join(loose)] if loose else []
            )
            state = "; ".join(states) or "ok"
            lines.append(prefix + f"total ISE {_fmt(row['ise'])}   IAE {_fmt(row['iae'])}   {state}")
    if never:  # said where it explains a "never" (docs/features.md defines the column)
        lines.append("settle: within 2 % of each joint's move from then on; never: outside it at the end (NOT SETTLED)")
    return "\n".join(lines)
