"""A horizon that sees instability: the gains simulated for longer than they were tuned for.

A loop on its stability boundary looks settled at the end of a short horizon and then grows
into a limit cycle (the default 612-generation Panda tune did, from about 2.3 s on). The task
is simulated again over :data:`HORIZON_FACTOR` times its horizon, the reference held at its
target afterwards, and each joint's torque oscillation in the last second is compared with
that of the second after the move ends: the amplitude (largest ``|tau - tau_hold|``, the
holding torque ``tau_hold`` the median of the last second) must have shrunk.

- ``unstable``: the run diverged, or a joint's oscillation grew (last / first > 1);
- ``marginal``: it is sustained, a limit cycle (last / first > :data:`MARGINAL_RATIO`);
- ``ok`` otherwise. Amplitudes below :data:`FLOOR` of the joint's torque scale count as still,
  and so does a joint on a quantized encoder that stays within :data:`CHATTER_COUNTS` counts
  over the last window: a quantized loop never comes to rest, its measured position toggles
  between neighbouring counts and the torque chatters with it, which is not a limit cycle
  (a limit cycle moves the joint by more than the sensor's resolution).

How fast a stable loop decays is the linear analysis' damping ratio, judged there; this check
is for what a linearization cannot see (a saturated limit cycle, a nonlinear instability).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from pidga.control.controller import PIDConfig
from pidga.control.gains import Gains
from pidga.model.robot import Robot
from pidga.sim.config import SimConfig
from pidga.sim.simulate import simulate
from pidga.sim.task import Task

#: The long horizon, in multiples of the task's.
HORIZON_FACTOR = 4.0
#: The window compared at both ends [s] (at most a quarter of the long horizon).
WINDOW = 1.0
#: Oscillation left at the end, as a fraction of the first window's, above which it is
#: sustained (a limit cycle) rather than dying out.
MARGINAL_RATIO = 0.9
#: Amplitudes below this fraction of the joint's torque scale (its peak |tau| over the run,
#: at least 1 mN m) are stillness, not oscillation.
FLOOR = 1e-3
#: A joint whose position spans at most this many encoder counts over the last window is
#: chattering on its encoder, not oscillating.
CHATTER_COUNTS = 2.0
#: The long run is recorded; past this many samples x joints x gain sets (about 1 GB) it is
#: not run, and the check says so (a robot that needs microsecond steps).
MAX_RECORDED = 2.5e7


@dataclass(frozen=True)
class Growth:
    """The long-horizon check of one gain set.

    Attributes:
        label: The gain set's name.
        horizon: The long horizon [s].
        window: The compared windows' length [s].
        first: Per joint, the oscillation amplitude in the window after the move [N*m or N].
        last: The same in the last window.
        ratio: ``last / first`` per joint (0 where both are still).
        peak_first, peak_last: Peak ``|tau|`` in each window, per joint.
        diverged: The long run diverged.
        verdict: ``"ok"``, ``"marginal"`` or ``"unstable"`` (``"ok"`` too when not checked).
        joints: The joints that fail, worst first.
        checked: False where the long run was too long to record (:data:`MAX_RECORDED`) or the
            reference is periodic.
        chatter: Per joint, whether its sustained torque is encoder chatter (its position
            within :data:`CHATTER_COUNTS` counts over the last window); ``None``: exact sensors.
    """

    label: str
    horizon: float
    window: float
    first: np.ndarray
    last: np.ndarray
    ratio: np.ndarray
    peak_first: np.ndarray
    peak_last: np.ndarray
    diverged: bool
    verdict: str
    joints: tuple[str, ...]
    checked: bool = True
    chatter: np.ndarray | None = None

    def as_dict(self, joint_names: tuple[str, ...]) -> dict[str, Any]:
        return {
            "label": self.label,
            "verdict": self.verdict,
            "horizon": self.horizon,
            "window": self.window,
            "diverged": self.diverged,
            "checked": self.checked,
            "marginal_ratio": MARGINAL_RATIO,
            "chatter_counts": CHATTER_COUNTS if self.chatter is not None else None,
            "joints": {
                name: {
                    "amplitude_first": float(self.first[j]),
                    "amplitude_last": float(self.last[j]),
                    "ratio": float(self.ratio[j]),
                    "peak_tau_first": float(self.peak_first[j]),
                    "peak_tau_last": float(self.peak_last[j]),
                    "chatter": bool(self.chatter[j]) if self.chatter is not None else False,
                }
                for j, name in enumerate(joint_names)
            },
            "failing": list(self.joints),
        }


def move_end(task: Task) -> float | None:
    """When the reference stops moving [s]: 0 for a setpoint, the end of a quintic move or of a
    sampled trajectory; ``None`` for a periodic reference (it never stops)."""
    ref = task.reference
    if hasattr(ref, "move_time"):
        return float(getattr(ref, "start_time", 0.0)) + float(ref.move_time)
    if hasattr(ref, "times"):
        return float(ref.times[-1])
    if hasattr(ref, "amplitude"):
        return None
    return 0.0


def long_task(task: Task, factor: float = HORIZON_FACTOR) -> Task:
    """The task over ``factor`` times its horizon, and at least until three windows after the
    move ends (the reference holds its target after its end)."""
    end = move_end(task)
    return replace(task, duration=max(factor * task.duration, (end or 0.0) + 3 * WINDOW))


def encoder_count(robot: Robot, controller: PIDConfig) -> np.ndarray | None:
    """One count of each joint's encoder ``(n,)`` [rad or m] (0 where exact), or ``None`` when
    no joint is quantized."""
    from pidga.control.sensors import joints

    count = np.asarray(joints(controller.sensors, robot.joint_types)["resolution"], dtype=float)
    return count if np.any(count > 0) else None


def check_growth(
    robot: Robot,
    gains: Gains,
    task: Task,
    controller: PIDConfig | None = None,
    sim: SimConfig | None = None,
    labels: list[str] | None = None,
    factor: float = HORIZON_FACTOR,
) -> list[Growth]:
    """The long-horizon check of every gain set of ``gains`` (one simulation of the batch)."""
    controller = controller or PIDConfig()
    sim = replace(sim or SimConfig(), record=True)
    longer = long_task(task, factor)
    steps = int(round(longer.duration / sim.dt))
    longer = replace(longer, duration=steps * sim.dt)
    labels = labels or [f"#{i}" for i in range(gains.batch)]
    start = move_end(task)
    # A periodic reference never stops: its torque oscillates by design, nothing to compare.
    if start is None or (steps + 1) * robot.n * gains.batch > MAX_RECORDED:
        zero = np.zeros(robot.n)
        return [Growth(label, float(longer.duration), 0.0, zero, zero, zero, zero, zero, False, "ok", (), False)
                for label in labels]  # fmt: skip
    res = simulate(robot, gains, longer, controller, sim)
    assert res.tau is not None
    count = encoder_count(robot, controller)
    assert res.q is not None
    return [
        growth_of(res.t, res.tau[b], start, labels[b], robot.joint_names, bool(res.diverged[b]), res.q[b], count)
        for b in range(gains.batch)
    ]


def growth_of(
    t: np.ndarray,
    tau: np.ndarray,
    start: float,
    label: str,
    joint_names: tuple[str, ...],
    diverged: bool,
    q: np.ndarray | None = None,
    count: np.ndarray | None = None,
) -> Growth:
    """The check on one recorded long run: times ``t (T,)``, torques ``tau (T, n)``, the move
    ending at ``start`` [s] (any engine's run: pidga's or MuJoCo's); with positions ``q (T, n)``
    and an encoder ``count`` ``(n,)`` (:func:`encoder_count`), a joint within
    :data:`CHATTER_COUNTS` counts over the last window is chattering, not oscillating."""
    window = min(WINDOW, float(t[-1]) / 4.0)
    first = (t >= start) & (t <= start + window)
    last = t >= t[-1] - window
    hold = np.median(tau[last], axis=0)
    amp_first = np.max(np.abs(tau[first] - hold), axis=0)
    amp_last = np.max(np.abs(tau[last] - hold), axis=0)
    scale = np.maximum(np.max(np.abs(tau), axis=0), 1e-3)
    floor = FLOOR * scale
    still_first = amp_first < floor
    chatter = None
    if q is not None and count is not None:
        span = np.max(q[last], axis=0) - np.min(q[last], axis=0)
        chatter = (count > 0) & (span <= CHATTER_COUNTS * count * (1 + 1e-9))
    still_last = (amp_last < floor) | (chatter if chatter is not None else False)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(still_last, 0.0, amp_last / np.where(still_first, floor, amp_first))
    grew = ratio > 1.0
    slow = ratio > MARGINAL_RATIO
    verdict = "unstable" if diverged or grew.any() else ("marginal" if slow.any() else "ok")
    order = np.argsort(-ratio)
    return Growth(
        label=label,
        horizon=float(t[-1]),
        window=float(window),
        first=amp_first,
        last=amp_last,
        ratio=ratio,
        peak_first=np.max(np.abs(tau[first]), axis=0),
        peak_last=np.max(np.abs(tau[last]), axis=0),
        diverged=diverged,
        verdict=verdict,
        joints=tuple(joint_names[j] for j in order if (grew | slow)[j]),
        chatter=chatter,
    )
