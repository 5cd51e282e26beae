"""A gain set with what an export needs to know: the joints, the URDF limits, and the
controller (law, distribution, clamps, period, integrator) the gains were tuned for; made from
a loaded robot (:func:`gain_set`) or a run's ``results.json`` (:func:`gain_set_from_results`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pidga.control.controller import Gains
from pidga.control.laws import DEFAULT_DISTRO, DISTROS, LAWS, upstream
from pidga.exceptions import ConfigError
from pidga.model.urdf import couplers, root_link


@dataclass(frozen=True)
class GainSet:
    """What an export needs: the gains, the joints, and the controller they were tuned for.

    Attributes:
        joint_names: Joints in gain order (the URDF's names).
        gains: One gain set.
        law: Law the gains were tuned for (:data:`pidga.control.laws.LAWS`).
        distro: ROS 2 distribution of ``"ros2-jtc"``.
        effort_limit: Effort limit per joint [N*m or N], ``inf`` for none.
        saturate, anti_windup: The tuned controller's clip and anti-windup.
        ff_velocity_scale: ``k_ff`` [N*m*s/rad]; ``i_clamp``: fraction of the effort limit.
        control_period: Controller period [s] the gains were tuned at.
        robot: Name of the robot (for comments).
        label: Which gains these are (``"tuned"``, a baseline's label).
        integrator: The simulation's integrator (``"euler"``, ``"rk4"``).
        plain: The D term acts on the error, unfiltered, with no gravity feed-forward.
        dt: The simulation step [s]: the controller period when none was set.
        continuous: Per joint, whether it is continuous (no end stops: the error wraps
            around); empty when unknown (read as none).
        base: The URDF's root link (the one a fixed-base arm is welded by); ``""``: unknown.
        armature: Per joint, the armature [kg*m^2 or kg] the gains were tuned with (empty: none).
        locked: The joints pidga held fixed while tuning, with their positions [rad or m]: the
            plant the gains run on must hold them so too.
        couplers: How many ``<mimic>`` joints the URDF has (Drake parses each as a coupler
            constraint, which a continuous-time plant cannot run).
    """

    joint_names: tuple[str, ...]
    gains: Gains
    law: str = "paper"
    distro: str = DEFAULT_DISTRO
    effort_limit: np.ndarray | None = None
    saturate: bool = True
    anti_windup: bool = True
    ff_velocity_scale: float = 0.0
    i_clamp: float = 1.0
    control_period: float | None = None
    robot: str = ""
    label: str = "tuned"
    integrator: str = "euler"
    plain: bool = True
    dt: float | None = None
    continuous: tuple[bool, ...] = ()
    base: str = ""
    armature: tuple[float, ...] = ()
    locked: tuple[tuple[str, float], ...] = ()
    couplers: int = 0

    def __post_init__(self) -> None:
        if self.gains.batch != 1:
            raise ConfigError("gains", f"export writes one gain set, got {self.gains.batch}")
        if self.gains.n != len(self.joint_names):
            raise ConfigError("gains", f"{self.gains.n} joints of gains for {len(self.joint_names)} joint names")
        if self.law not in LAWS:
            raise ConfigError("law", f"must be one of {', '.join(LAWS)}, got '{self.law}'")
        if self.distro not in DISTROS:
            raise ConfigError("distro", f"must be one of {', '.join(DISTROS)}, got '{self.distro}'")
        limit = np.full(len(self.joint_names), np.inf) if self.effort_limit is None else self.effort_limit
        object.__setattr__(self, "effort_limit", np.asarray(limit, dtype=float))

    @property
    def limits(self) -> np.ndarray:
        """The effort clamp of each joint as the controller applies it (``inf``: none)."""
        assert self.effort_limit is not None
        return self.effort_limit if self.saturate else np.full(len(self.joint_names), np.inf)


def _plain(c: Any) -> bool:
    get = c.get if isinstance(c, dict) else lambda k, d=None: getattr(c, k, d)
    return (
        get("derivative", "error") == "error"
        and not get("derivative_filter", 0.0)
        and not get("gravity_feedforward", False)
    )


def gain_set(
    robot: Any, gains: Gains, controller: Any = None, label: str = "tuned", integrator: str = "euler"
) -> GainSet:
    """The :class:`GainSet` of ``gains`` on a loaded :class:`~pidga.model.robot.Robot` under a
    :class:`~pidga.control.controller.PIDConfig` (default: the paper's law) and ``integrator``."""
    from pidga.control.controller import PIDConfig

    c = controller or PIDConfig()
    return GainSet(
        tuple(robot.joint_names),
        gains,
        law=c.law,
        distro=c.distro,
        effort_limit=robot.effort_limit,
        saturate=c.saturate,
        anti_windup=c.anti_windup,
        ff_velocity_scale=c.ff_velocity_scale,
        i_clamp=c.i_clamp,
        control_period=c.control_period,
        robot=robot.name,
        label=label,
        integrator=integrator,
        plain=_plain(c),
        continuous=tuple(t == "continuous" for t in robot.joint_types),
        base=root_link(robot.urdf_xml),
        armature=tuple(float(a) for a in robot.armature) if robot.armature.any() else (),
        locked=tuple((str(k), float(v)) for k, v in robot.locked.items()),
        couplers=couplers(robot.urdf_xml),
    )


def gain_set_from_results(path: str | Path, label: str = "tuned") -> GainSet:
    """The gains ``label`` (``"tuned"`` or a baseline's label) of a ``results.json`` (or its folder).

    Raises:
        ConfigError: No such file, not a pidga result, or no gains of that label.
    """
    from pidga.outputs.results import read_results

    p, data = read_results(path)
    if "joint_names" not in data:
        raise ConfigError("--results", f"{p} is not a pidga tuning result (no 'joint_names')")
    entries = {"tuned": data["best"], **{b.get("label", ""): b for b in data.get("baselines", [])}}
    if label not in entries:
        raise ConfigError("--label", f"{p} has no gains '{label}' (has: {', '.join(entries)})")
    names = tuple(data["joint_names"])
    try:
        g = entries[label]["gains"]
        gains = Gains(np.array([g["kp"]], float), np.array([g["ki"]], float), np.array([g["kd"]], float))
    except (KeyError, TypeError, ValueError, OverflowError):  # OverflowError: a gain of 400 digits
        raise ConfigError("--results", f"{p}: the gains '{label}' are not Kp, Ki, Kd lists of numbers") from None
    # Results written before pidga had control laws carry no "controller": they are the paper's law.
    c = data.get("controller") or {}
    effort = (data.get("limits") or {}).get("effort")
    kinds = (data.get("limits") or {}).get("joint_types") or []
    armature = (data.get("limits") or {}).get("armature") or []
    limit = None if effort is None else np.array([np.inf if x is None else x for x in effort], dtype=float)
    return GainSet(
        names,
        gains,
        law=c.get("law", "paper"),
        distro=c.get("distro", DEFAULT_DISTRO),
        effort_limit=limit,
        saturate=c.get("saturate", True),
        anti_windup=c.get("anti_windup", True),
        ff_velocity_scale=float(c.get("ff_velocity_scale", 0.0)),
        i_clamp=float(c.get("i_clamp", 1.0)),
        control_period=c.get("control_period"),
        robot=str(data.get("robot", "")),
        label=label,
        integrator=str((data.get("task") or {}).get("integrator", "euler")),
        dt=(data.get("task") or {}).get("dt"),
        plain=_plain(c),
        continuous=tuple(k == "continuous" for k in kinds) if len(kinds) == len(names) else (),
        armature=_armature(armature, len(names), p),
        locked=_locked((data.get("limits") or {}).get("locked"), p),
        couplers=int((data.get("limits") or {}).get("couplers") or 0),
        base=str((data.get("limits") or {}).get("base") or ""),
    )


def _locked(values: Any, path: Path) -> tuple[tuple[str, float], ...]:
    if not values:
        return ()
    if not isinstance(values, dict) or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in values.values()
    ):
        raise ConfigError("--results", f"{path}: limits.locked must map joint names to positions")
    return tuple((str(k), float(v)) for k, v in values.items())


def _armature(values: Any, n: int, path: Path) -> tuple[float, ...]:
    if not values or not any(values):
        return ()
    if len(values) != n or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        raise ConfigError("--results", f"{path}: limits.armature must be {n} numbers")
    return tuple(float(v) for v in values)


def header(source: GainSet, fmt: str, prefix: str, distro: str | None = None) -> list[str]:
    from pidga.outputs.results import package_versions

    version = package_versions()["pidga"] or "(version unknown)"
    law = source.law + (f" ({source.distro})" if source.law == "ros2-jtc" else "")
    lines = [
        f"Written by pidga {version}: {source.label} gains of {source.robot or 'the robot'}, tuned for law '{law}'.",
        f"Format: {fmt}; parameters defined at {upstream(fmt, distro)}",
    ]
    return [f"{prefix}{printable(line)}" for line in lines]


def printable(text: str) -> str:
    """``text`` as one line of a comment in any exported file: control characters (a newline
    would end the comment and start code, YAML keys or XML) written as escapes, and ``--``
    (which ends an XML comment) split."""
    out = "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in str(text))
    return out.replace("--", "- -")
