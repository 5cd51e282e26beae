"""The model chosen by held-out error, and what the fit cannot vouch for.

A log pidga did not design, of an arm that differs from its URDF in more than its joints, is fit
best by another model than the default: a hand that was taken off is a negative payload, links
whose masses are off need their inertial factors, a tool's own rotational inertia is not a point
mass's. :func:`select` fits every candidate of
:data:`CANDIDATES` and keeps the one whose held-out residual (the log's last part, which no fit
saw) is lowest, a richer model only when it beats a simpler one by :data:`MARGIN`; each
candidate's residuals, or why it could not be fit, are kept for the terminal, ``identified.json``
and the report. :func:`refusal` says why a result must not be written (a joint's held-out
residual above :data:`MAX_RESIDUAL` of its effort); :func:`weak` names the parameters the log
hardly excites.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from pidga.exceptions import ConfigError
from pidga.ident.fit import JOINT_KINDS, IdentConfig, Identified, identify
from pidga.ident.log import JointLog
from pidga.model.robot import Robot

JOINT_TERMS = tuple(JOINT_KINDS)
#: ``(label, params, the payload may be negative)``, simplest first.
CANDIDATES = (
    ("joint terms", JOINT_TERMS, False),
    ("joint terms + payload", (*JOINT_TERMS, "payload"), False),
    ("joint terms + removed tool", (*JOINT_TERMS, "payload"), True),
    ("joint terms + rigid payload", (*JOINT_TERMS, "rigid"), False),
    ("joint terms + link masses", (*JOINT_TERMS, "inertial"), False),
)
#: A richer candidate is kept only when its mean held-out residual share is this much (relative)
#: below the simpler one's.
MARGIN = 0.05
#: A result whose held-out residual on any joint exceeds this share of the joint's effort is
#: not written (``--force`` writes it): the model misses something that matters for control.
MAX_RESIDUAL = 0.10


@dataclass(frozen=True)
class Candidate:
    """One candidate model's fit: its held-out residual share per joint, or why it has none."""

    label: str
    params: tuple[str, ...]
    removed: bool
    result: Identified | None
    why: str = ""

    @property
    def shares(self) -> np.ndarray | None:
        if self.result is None:
            return None
        return self.result.rms_holdout / np.maximum(self.result.rms_effort, 1e-300)

    @property
    def score(self) -> float:
        shares = self.shares
        return float(np.mean(shares)) if shares is not None else float("inf")

    def as_dict(self) -> dict[str, object]:
        shares = self.shares
        return {
            "model": self.label,
            "params": list(self.params) + (["negative payload"] if self.removed else []),
            "held_out_share": None if shares is None else [float(x) for x in shares],
            "mean_held_out_share": None if shares is None else self.score,
            "why_not": self.why or None,
        }


@dataclass(frozen=True)
class Selection:
    """The chosen fit, every candidate, and why the choice."""

    chosen: Identified
    label: str
    candidates: tuple[Candidate, ...]
    reason: str


def select(robot: Robot, log: JointLog, config: IdentConfig | None = None) -> Selection:
    """Fit each of :data:`CANDIDATES` and keep the lowest held-out residual (see the module
    docstring); a :class:`~pidga.exceptions.ConfigError` when no candidate can be fit (the
    first candidate's reason)."""
    config = config or IdentConfig()
    done: list[Candidate] = []
    for label, params, removed in CANDIDATES:
        try:
            result = identify(robot, log, replace(config, params=params, removed=removed))
        except ConfigError as exc:
            done.append(Candidate(label, params, removed, None, exc.problem))
            continue
        if removed and result.payload is not None and float(result.payload["mass"]) >= 0:  # type: ignore[arg-type]
            done.append(Candidate(label, params, removed, None, "its mass came out >= 0: the payload model"))
            continue
        done.append(Candidate(label, params, removed, result))
    fitted = [c for c in done if c.result is not None]
    if not fitted:
        raise ConfigError("--log", done[0].why)
    best = fitted[0]
    for c in fitted[1:]:
        if c.score < (1.0 - MARGIN) * best.score:
            best = c
    others = ", ".join(f"{c.label} {c.score:.1%}" for c in fitted if c is not best)
    reason = f"lowest mean held-out residual, {best.score:.1%} of the effort" + (
        f" (against {others})" if others else ""
    )
    assert best.result is not None
    return Selection(best.result, best.label, tuple(done), reason)


def refusal(result: Identified, threshold: float = MAX_RESIDUAL) -> str:
    """Why ``result`` must not be written as a robot (``""``: it may)."""
    shares = result.rms_holdout / np.maximum(result.rms_effort, 1e-300)
    bad = [(n, s) for n, s in zip(result.joint_names, shares, strict=True) if s > threshold]
    if not bad:
        return ""
    listed = ", ".join(f"{n} {s:.0%}" for n, s in bad)
    return (f"the held-out residual is above {threshold:.0%} of the effort on {listed}: the model misses "
            "something there, and gains tuned on it would not be the robot's")  # fmt: skip


def weak(result: Identified) -> list[str]:
    """Joint parameters the log hardly excites: their contribution to the effort does not stand
    out of the residual, so their standard error exceeds the estimate itself."""
    out = []
    for name, value, std in zip(result.names, result.values, result.std, strict=True):
        if name in result.at_zero or not name.endswith(tuple("." + k for k in JOINT_KINDS)):
            continue
        if std > abs(value):
            out.append(name)
    return out
