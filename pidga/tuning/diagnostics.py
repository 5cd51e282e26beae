"""Warnings that matter, one line each: what a robotics engineer must know before trusting gains.

Gains pinned on a search bound, a run that diverged, a joint that never reaches its target or
holds it only at its effort limit, a joint past its URDF velocity limit, and a first generation
that diverged entirely (with the time step that would be stable). :func:`run_warnings` judges
one evaluated gain set from its metrics; :func:`bound_warnings` and :func:`first_generation`
judge a tuning run. The CLI prints them as ``pidga: warning: ...`` lines and ``results.json``
stores them under ``warnings``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from pidga.sim.metrics import unsettled

#: Saturated "for most of the run": the torque at the effort limit in more than this fraction of samples.
SATURATED_MOST = 0.5
#: A gain within this fraction (1 %) of its range from a bound is "on" it.
ON_BOUND = 0.01
TERMS = ("kp", "ki", "kd")


def run_warnings(label: str, row: dict[str, Any], steps: Sequence[float] | np.ndarray) -> list[str]:
    """Warnings about one gain set from its :meth:`pidga.sim.metrics.Metrics.row` and each joint's
    move ``steps`` (final reference minus start)."""
    if row.get("diverged"):
        who = label if label.endswith("gains") else f"{label} gains"
        until = row.get("ise_until_divergence")
        since = "" if until is None else f"; ISE until then {until:.4g} (ise_until_divergence), not a cost to compare"
        return [f"{who} diverged: the closed loop is unstable{since}"]
    out = []
    for (name, m), step in zip(row["joints"].items(), steps, strict=True):
        error = m.get("steady_state_error")
        if error is not None and unsettled(error, step):
            out.append(
                f"{label}: joint {name} ends {error:.3g} from its target (its move is {abs(step):.3g}): not settled"
            )
        saturated = m.get("saturated")
        if saturated is not None and saturated > SATURATED_MOST:
            out.append(f"{label}: joint {name}'s torque is at its effort limit for {100 * saturated:.0f} % of the run")
        ratio = m.get("velocity_ratio")
        if ratio is not None and ratio > 1.0:
            out.append(
                f"{label}: joint {name} reaches {m['peak_velocity']:.3g}, {ratio:.2f}x its URDF velocity "
                f"limit {m['velocity_limit']:.3g}"
            )
    return out


def on_bounds(x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> list[tuple[int, int, str]]:
    """``(joint, term, "upper"|"lower")`` of every gain of ``x`` on its search bound (a lower
    bound of 0 is a physical floor, not a search limit; fixed gains are skipped)."""
    x = np.asarray(x, dtype=float).reshape(-1, 3)
    span = upper - lower
    hits = []
    for j in range(x.shape[0]):
        for t in range(3):
            if span[j, t] <= 0:
                continue  # a fixed gain (e.g. Ki of a position actuator)
            if x[j, t] >= upper[j, t] - ON_BOUND * span[j, t]:
                hits.append((j, t, "upper"))
            elif x[j, t] <= lower[j, t] + ON_BOUND * span[j, t] and lower[j, t] > 0:
                hits.append((j, t, "lower"))
    return hits


def bound_warnings(
    joint_names: Sequence[str],
    x: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    why: Sequence[Sequence[str]] = (),
    friction: Sequence[float] | np.ndarray | None = None,
) -> list[str]:
    """One warning, a short table: every tuned gain (joint and term) on its search bound, the
    bound, and why it matters (``why`` ``(n, 3)``: what set each upper bound, as the preset
    says; a bound the user gave is said to be theirs)."""
    from pidga.tuning.bounds import SS_ERROR

    x = np.asarray(x, dtype=float).reshape(-1, 3)
    hits = on_bounds(x, lower, upper)
    if not hits:
        return []
    rows = []
    for j, t, side in hits:
        bound = upper[j, t] if side == "upper" else lower[j, t]
        if side == "lower" and friction is not None and t == 0 and friction[j] > 0:
            reason = f"less would hold the friction {friction[j]:.3g} only beyond {SS_ERROR:g} of error"
        elif side == "upper" and len(why) > j and why[j][t]:
            reason = why[j][t]
        else:
            reason = "the bound given"
        rows.append((joint_names[j], TERMS[t], f"{side} {bound:.4g}", reason))
    width = [max(len(r[i]) for r in rows) for i in range(3)]
    lines = ["  " + "  ".join(r[i].ljust(width[i]) for i in range(3)) + "  " + r[3] for r in rows]
    return [
        f"{len(rows)} tuned gains on their search bounds (joint, term, bound, why it matters); the optimum "
        "may lie beyond (widen --bounds, or --widen-bounds to re-run with wider ones):\n" + "\n".join(lines)
    ]


def stable_dt(robot: Any, q: np.ndarray, upper: np.ndarray) -> float:
    """Largest time step [s] at which semi-implicit Euler keeps the stiffest closed-loop mode
    stable, for the largest gains of the box ``upper (n, 3)`` at pose ``q``.

    The loop ``M x'' + (Kd + D) x' + Kp x = 0`` (``D`` the URDF joint damping, integrated
    explicitly) has its fastest mode at ``w^2`` = the largest eigenvalue of ``M^-1 Kp`` and
    damping rate ``c`` = the largest of ``M^-1 (Kd + D)``; the scheme is stable for
    ``w^2 dt^2 + 2 c dt < 4``, i.e. ``dt < (sqrt(c^2 + 4 w^2) - c) / w^2``.
    """
    m = robot.mass_matrix(q)  # with the armature (Pinocchio's CRBA adds it)
    w2 = float(np.max(np.real(np.linalg.eigvals(np.linalg.solve(m, np.diag(upper[:, 0]))))))
    c = float(np.max(np.real(np.linalg.eigvals(np.linalg.solve(m, np.diag(upper[:, 2] + np.asarray(robot.damping)))))))
    if w2 <= 0:
        return 2.0 / c if c > 0 else math.inf
    return (math.sqrt(c * c + 4.0 * w2) - c) / w2


def suggest_dt(limit: float) -> float:
    """A round step (1, 2 or 5 times a power of ten) at most half of ``limit``."""
    target = 0.5 * limit
    exponent = math.floor(math.log10(target))
    for mantissa in (5.0, 2.0, 1.0):
        value = mantissa * 10.0**exponent
        if value <= target:
            return value
    return 10.0**exponent


def first_generation(
    best_first: float, penalty: float, robot: Any, q0: np.ndarray, upper: np.ndarray, dt: float
) -> list[str]:
    """A warning when the best of the first generation diverged (so every individual did)."""
    if not best_first >= penalty:
        return []
    limit = stable_dt(robot, q0, upper)
    hint = (
        f"at these bounds the stiffest closed-loop mode needs dt below {limit:.2g} s (now {dt:g} s): "
        f"try --dt {suggest_dt(limit):g}"
        if math.isfinite(limit) and limit < dt
        else "the step is not the cause (the stiffest mode is stable at this dt): check the task and bounds"
    )
    return [f"every individual of the first generation diverged; {hint}"]
