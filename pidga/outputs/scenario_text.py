"""Scenario results in words: how many tasks on how many models, and which constraints a gain
set misses, by how much, on how many scenarios (read from ``results.json``'s ``robust``)."""

from __future__ import annotations

from typing import Any

import numpy as np

#: What each constraint bounds, and its unit, for sentences a person reads.
WORDS = {
    "max_overshoot": ("overshoot", "%"),
    "max_torque": ("peak torque", "N m"),
    "max_velocity": ("peak velocity", "rad/s"),
    "max_settling": ("settling time", "s"),
    "max_ss_error": ("final error", "rad"),
}


def shortfall(rows: list[dict[str, Any]]) -> str:
    """Which constraints a gain set misses over its scenario ``rows`` (``per_scenario`` entries):
    "overshoot 27 % > 10 % (joint1) on 12 of 15 scenarios; ..." (empty when all are met)."""
    parts = []
    names = list(rows[0]["constraints"]) if rows else []
    for name in names:
        missed = [r["constraints"][name] for r in rows if not r["constraints"][name]["met"]]
        if not missed:
            continue
        worst = min(missed, key=lambda c: c["margin"])
        what, unit = WORDS.get(name, (name, ""))
        value, limit = worst.get("value"), worst.get("limit")
        if value is None or limit is None or not np.isfinite(value):
            head = f"{what} beyond its bound by {-worst['margin']:.3g} {unit}"
        else:
            head = f"{what} {value:.3g} {unit} > {limit:.3g} {unit}"
        joint = f" ({worst['joint']})" if worst.get("joint") else ""
        parts.append(f"{head}{joint} on {len(missed)} of {len(rows)} scenarios")
    return "; ".join(parts)


def scenario_count(names: list[str]) -> str:
    """ "15 scenarios: 3 tasks on 5 models" from the scenario names ("<task>, <model>")."""
    tasks = {n.split(", ", 1)[0] for n in names}
    models = {n.split(", ", 1)[1] if ", " in n else "" for n in names}
    t, m = len(tasks), len(models)
    return f"{len(names)} scenarios: {t} task{'s' * (t != 1)} on {m} model{'s' * (m != 1)}"
