"""Tables of metrics for the terminal."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from ..metrics import Metrics


def format_table(metrics: Metrics, index: int, title: str) -> str:
    """A readable per-joint table of one individual's metrics."""
    row = metrics.row(index)
    return format_rows([("", row)], title)


def _fmt(x: Any) -> str:
    if x is None:
        return "never"
    if isinstance(x, float) and not math.isfinite(x):
        return "never"
    return f"{x:.4g}"


def format_rows(rows: Sequence[tuple[str, dict[str, Any]]], title: str) -> str:
    """Per-joint metrics of several labelled gain sets, one table."""
    cols = ("ise", "iae", "overshoot", "rise_time", "settling_time", "steady_state_error", "peak_torque")
    heads = ("ISE", "IAE", "overshoot %", "rise s", "settle s", "ss error", "peak |tau|")
    first_joints = rows[0][1]["joints"]
    label_w = max([5] + [len(label) for label, _ in rows])
    width = max(8, *(len(j) for j in first_joints))
    lines = [title]
    header = (f"{'gains':<{label_w}} " if len(rows) > 1 or rows[0][0] else "") + f"{'joint':<{width}} "
    lines.append(header + " ".join(f"{h:>11}" for h in heads))
    for label, row in rows:
        for name, entry in row["joints"].items():
            prefix = f"{label:<{label_w}} " if len(rows) > 1 or label else ""
            lines.append(prefix + f"{name:<{width}} " + " ".join(f"{_fmt(entry[c]):>11}" for c in cols))
        prefix = f"{label:<{label_w}} " if len(rows) > 1 or label else ""
        if row["diverged"]:
            until = row.get("ise_until_divergence")
            lines.append(prefix + f"DIVERGED (stopped; ISE until then {_fmt(until)}, not a cost to compare)")
        else:
            lines.append(prefix + f"total ISE {_fmt(row['ise'])}   IAE {_fmt(row['iae'])}   ok")
    return "\n".join(lines)
