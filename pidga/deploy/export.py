"""Tuned gains in the format of the controller that will run them.

====================  ==============================================  =================
format                what is written                                 law it runs
====================  ==============================================  =================
``ros2-jtc``          ``joint_trajectory_controller`` parameters YAML ``"ros2-jtc"``
``ros2-pid``          ``pid_controller`` parameters YAML              ``"ros2-jtc"``
``mjcf``              MuJoCo ``<position>`` actuators (includable)    ``"mjcf-position"``
``drake``             a Python file building ``PidController`` for a  ``"paper"``, no
                      ``MultibodyPlant`` (:mod:`pidga.deploy.drake`)  anti-windup
====================  ==============================================  =================

Gains tuned for one law and exported to a controller running another would behave otherwise
on the robot, so :func:`export_gains` refuses that (``force=True`` writes it anyway, with a
warning saying what differs). One pair is the same law: pidga's ``"paper"`` PID as simulated
with semi-implicit Euler or a control period (error derivative, no filter, no gravity
feed-forward) is, step for step, Jazzy's and Kilted's control_toolbox PID with no integral
clamp (the command uses the integral of the previous periods, clamping anti-windup is
``conditional_integration``; equal to round-off in ``tests/test_export.py``), so such gains
export to ``ros2-jtc`` and ``ros2-pid`` for those distributions with ``i_clamp`` left open.

The ROS 2 files use the parameter names of the chosen
distribution (:data:`pidga.control.laws.DISTROS`): Humble's ``i_clamp``; Jazzy's and Kilted's
``i_clamp_max``/``i_clamp_min``, ``u_clamp_max``/``u_clamp_min`` and ``antiwindup_strategy``.
Clamps come from the URDF effort limits and the tuned controller's options; a joint with no
effort limit gets :data:`NO_LIMIT` (a finite stand-in for "none", said in a comment). The
upstream parameter definitions are linked, on the distribution's release branch, in each file's
header (:func:`pidga.control.laws.upstream`).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence

from pidga.control.laws import DISTROS, LEGACY
from pidga.deploy.gainset import GainSet, gain_set, gain_set_from_results, header, printable
from pidga.deploy.mjcf import actuator_xml
from pidga.exceptions import ConfigError

__all__ = [
    "FILENAME",
    "law_check",
    "extra_terms",
    "pid_terms",
    "FORMATS",
    "LAW_OF_FORMAT",
    "NO_LIMIT",
    "GainSet",
    "export_gains",
    "gain_set",
    "gain_set_from_results",
    "same_law",
]

FORMATS = ("ros2-jtc", "ros2-pid", "mjcf", "drake")
#: The control law each format's controller runs.
LAW_OF_FORMAT = {"ros2-jtc": "ros2-jtc", "ros2-pid": "ros2-jtc", "mjcf": "mjcf-position", "drake": "paper"}
#: File name ``pidga tune --export`` writes each format to.
FILENAME = {
    "ros2-jtc": "joint_trajectory_controller.yaml",
    "ros2-pid": "pid_controller.yaml",
    "mjcf": "pidga_actuators.xml",
    "drake": "drake_pid.py",
}
#: Clamp written for a joint whose URDF gives no effort limit (ROS 2 parameters must be finite).
NO_LIMIT = 1.0e9


def export_gains(
    fmt: str,
    source: GainSet,
    *,
    distro: str | None = None,
    force: bool = False,
    name: str | None = None,
    dt: float | None = None,
) -> tuple[str, list[str]]:
    """The text of ``source`` in format ``fmt``, and warnings about what it cannot carry.

    Args:
        fmt: One of :data:`FORMATS`.
        source: The gains and the controller they were tuned for.
        distro: ROS 2 distribution of the keys (default: the one the gains were tuned for).
        force: Write even when the format's law is not the one the gains were tuned for.
        name: Controller name in a ROS 2 file (default: the controller's type name).
        dt: The simulation step, the controller period when none was set (ROS 2 update rate).

    Raises:
        ConfigError: Unknown format or distribution, or a law mismatch without ``force``.
    """
    if fmt not in FORMATS:
        raise ConfigError("format", f"must be one of {', '.join(FORMATS)}, got '{fmt}'")
    if name is not None and not CONTROLLER_NAME.match(str(name)):
        raise ConfigError(
            "--name", f"{str(name)!r} is not a ROS 2 controller name (letters, digits and _, not starting with a digit)"
        )
    distro = distro or source.distro
    if distro not in DISTROS:
        raise ConfigError("distro", f"must be one of {', '.join(DISTROS)}, got '{distro}'")
    warnings = law_check(fmt, source, distro, force)
    writer = {"ros2-jtc": _ros2_jtc, "ros2-pid": _ros2_pid, "mjcf": _mjcf, "drake": _drake}[fmt]
    return writer(source, distro, name, dt, warnings), warnings


def law_check(fmt: str, source: GainSet, distro: str, force: bool = False) -> list[str]:
    """Whether ``fmt``'s controller (in ``distro``) runs the law ``source`` was tuned for: a
    refusal naming both when it does not, or with ``force`` the warnings saying so."""
    target = LAW_OF_FORMAT[fmt]
    if fmt == "drake":
        from pidga.deploy.drake import differences

        problems = differences(source)
        if problems and not force:
            raise ConfigError("format", "; ".join(problems) + "; pass --force to write them anyway")
        return [p + ": the controller will not behave as simulated" for p in problems]
    if same_law(source, target, distro):
        wheels = [n for n, c in zip(source.joint_names, source.continuous, strict=False) if c]
        if source.law != target and wheels:
            # The same PID, but ros2_control wraps a continuous joint's error and the paper law does not.
            listed = ", ".join(wheels)
            return [f"{fmt} wraps the error of the continuous joints {listed} (angle_wraparound), the paper "
                    "law does not: a move of more than pi turns the other way (tune with --law ros2-jtc)"]  # fmt: skip
        return []
    tuned = source.law + (f" ({source.distro})" if source.law == "ros2-jtc" else "")
    runs = target + (f" ({distro})" if target == "ros2-jtc" else "")
    problem = f"the gains were tuned for law '{tuned}', but {fmt} runs '{runs}'"
    if not force:
        hint = f"--law {target}" + (f" --distro {distro}" if target == "ros2-jtc" else "")
        raise ConfigError("format", f"{problem}; tune with {hint}, or pass --force to write them anyway")
    return [problem + ": the controller will not behave as simulated"]


def same_law(source: GainSet, target: str, distro: str) -> bool:
    """The controller running ``target`` (in ``distro``) computes what pidga simulated."""
    if source.law == target:
        return target != "ros2-jtc" or distro == source.distro
    # The paper's discrete PID is Jazzy's/Kilted's with no integral clamp (see the module docstring).
    sampled = source.integrator == "euler" or source.control_period is not None
    return source.law == "paper" and target == "ros2-jtc" and distro not in LEGACY and source.plain and sampled


#: A ROS 2 controller (node) name.
CONTROLLER_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
#: A name written as a plain YAML scalar; anything else is written double-quoted.
PLAIN_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_./-]*$")
#: Plain words YAML 1.1 reads as booleans or null.
YAML_WORDS = ("true", "false", "null", "yes", "no", "on", "off", "y", "n", "~")


def yaml_key(name: str) -> str:
    """``name`` as a YAML scalar that reads back as exactly ``name``: plain when it is a plain
    identifier, else a double-quoted string with every special character escaped (a newline
    in a joint or controller name would otherwise start new keys)."""
    text = str(name)
    return (
        text
        if PLAIN_NAME.match(text) and text.lower() not in ("true", "false", "null", "yes", "no", "on", "off")
        else json.dumps(text)
    )


def _yaml_number(x: float) -> str:
    """``x`` as a YAML float every reader takes as one: YAML 1.1 (PyYAML) reads ``1e-05`` as a
    string, ``1.0e-05`` as the float; ROS 2 reads both."""
    text = repr(float(x))
    if "e" in text and "." not in text.split("e")[0]:
        mantissa, exponent = text.split("e")
        text = f"{mantissa}.0e{exponent}"
    return text


def _clamp(value: float) -> float:
    return value if math.isfinite(value) else NO_LIMIT


def _update_rate(source: GainSet, dt: float | None, warnings: list[str]) -> int | None:
    period = source.control_period or dt or source.dt
    if period is None:
        return None
    rate = 1.0 / period
    if abs(rate - round(rate)) > 1e-6 * rate:
        warnings.append(f"controller period {period:g} s is not a whole number of Hz: update_rate {round(rate)}")
    return max(1, round(rate))


def pid_terms(source: GainSet, j: int, distro: str, fmt: str) -> list[tuple[str, float | str | bool]]:
    """The PID parameters of joint ``j`` as ``fmt``'s controller in ``distro`` declares them
    (the releases' parameter files are kept as test data: ``tests/deploy/data/upstream``).

    ============  =======================  ======================================  ==============
    distro        controller               integral clamp                          wraps (cont.)
    ============  =======================  ======================================  ==============
    humble        joint_trajectory (2.x)   ``i_clamp`` (symmetric)                 angle_wraparound
    humble        pid_controller (2.x)     ``i_clamp_max`` / ``i_clamp_min``       angle_wraparound
    jazzy-4.16    joint_trajectory (4.16)  ``i_clamp`` (Humble's law)              (from the URDF)
    jazzy-4.26    joint_trajectory (4.26)  ``i_clamp`` (Humble's law)              (from the URDF)
    jazzy-4.xx    pid_controller (4.x)     ``i_clamp_max`` / ``i_clamp_min``       angle_wraparound
    jazzy 4.27+   both (4.x)               ``i_clamp_max`` / ``i_clamp_min``,      pid_controller:
    kilted        both (5.x)               ``u_clamp_*``, ``antiwindup_strategy``  angle_wraparound
    rolling       both (master, 6.x)       as kilted                               as kilted
    ============  =======================  ======================================  ==============

    Jazzy's and Kilted's JTC have no ``angle_wraparound`` key (it is not declared there).
    """
    g = source.gains
    limit = float(source.limits[j])
    assert source.effort_limit is not None
    effort = float(source.effort_limit[j])  # the i-clamp scales with the URDF limit, clipped or not
    i_clamp = source.i_clamp * effort if math.isfinite(effort) and source.law == "ros2-jtc" else math.inf
    terms: list[tuple[str, float | str | bool]] = [("p", g.kp[0, j]), ("i", g.ki[0, j]), ("d", g.kd[0, j])]
    wraps = bool(source.continuous[j]) if len(source.continuous) == len(source.joint_names) else False
    wrap: list[tuple[str, float | str | bool]] = [("angle_wraparound", wraps)]
    if distro in LEGACY and fmt == "ros2-jtc":
        # Humble's JTC declares angle_wraparound; Jazzy's before 4.27 wraps from the URDF.
        return terms + [("i_clamp", _clamp(i_clamp))] + (wrap if distro == "humble" else [])
    if distro in LEGACY:
        # Humble's pid_controller reads the pair (an unset one defaults to 0: no integral).
        return terms + [("i_clamp_max", _clamp(i_clamp)), ("i_clamp_min", -_clamp(i_clamp))] + wrap
    conditional = source.anti_windup and source.saturate and math.isfinite(limit)
    return (
        terms
        + [
            ("i_clamp_max", _clamp(i_clamp)),
            ("i_clamp_min", -_clamp(i_clamp)),
            ("u_clamp_max", _clamp(limit)),
            ("u_clamp_min", -_clamp(limit)),
            ("antiwindup_strategy", "conditional_integration" if conditional else "none"),
        ]
        + (wrap if fmt == "ros2-pid" else [])
    )


def extra_terms(source: GainSet, distro: str, fmt: str) -> list[tuple[str, float | str | bool]]:
    """The per-joint keys besides the PID's: the JTC's velocity feed-forward; the
    pid_controller's (unused) feed-forward gain and, on Humble, ``antiwindup: false``, which
    keeps the i-term unbounded and clamps its contribution as Humble's JTC does (the law
    simulated)."""
    if fmt == "ros2-jtc":
        return [("ff_velocity_scale", float(source.ff_velocity_scale))]
    extra: list[tuple[str, float | str | bool]] = [("feedforward_gain", 0.0)]
    if distro in LEGACY:
        extra.append(("antiwindup", False))
    return extra


def yaml_value(value: float | str | bool) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    return _yaml_number(value)


def _ros2_file(
    source: GainSet, fmt: str, distro: str, name: str, kind: str, body: list[str], dt: float | None, warnings: list[str]
) -> str:
    lines = header(source, fmt, "# ", distro)
    lines.append(f"# ROS 2 {distro}: the keys its control_toolbox PID reads.")
    unlimited = [n for n, x in zip(source.joint_names, source.limits, strict=True) if not math.isfinite(x)]
    if unlimited:
        lines.append(printable(f"# No effort clamp for {', '.join(unlimited)}: {NO_LIMIT:g} stands for none."))
    if source.law == "paper":
        lines.append(f"# pidga's paper law is this PID with no integral clamp: i_clamp {NO_LIMIT:g} stands for none.")
    rate = _update_rate(source, dt, warnings)
    lines += ["controller_manager:", "  ros__parameters:"]
    if rate is not None:
        lines.append(f"    update_rate: {rate}  # Hz: the controller period the gains were tuned at")
    key = yaml_key(name)
    lines += [f"    {key}:", f"      type: {kind}", "", f"{key}:", "  ros__parameters:", f"    type: {kind}"]
    return "\n".join(lines + body) + "\n"


def _gains_block(source: GainSet, distro: str, fmt: str, extra: Sequence[tuple[str, float | str | bool]]) -> list[str]:
    lines = ["    gains:"]
    for j, joint in enumerate(source.joint_names):
        terms = pid_terms(source, j, distro, fmt) + list(extra)
        lines.append(f"      {yaml_key(joint)}:")
        lines += [f"        {key}: {yaml_value(value)}" for key, value in terms]
    return lines


def _ros2_jtc(source: GainSet, distro: str, name: str | None, dt: float | None, warnings: list[str]) -> str:
    name = name or "joint_trajectory_controller"
    body = ["    joints:"] + [f"      - {yaml_key(j)}" for j in source.joint_names]
    body += [
        "    command_interfaces:",
        "      - effort",
        "    state_interfaces:",
        "      - position",
        "      - velocity",
    ]
    body += _gains_block(source, distro, "ros2-jtc", extra_terms(source, distro, "ros2-jtc"))
    kind = "joint_trajectory_controller/JointTrajectoryController"
    return _ros2_file(source, "ros2-jtc", distro, name, kind, body, dt, warnings)


def _ros2_pid(source: GainSet, distro: str, name: str | None, dt: float | None, warnings: list[str]) -> str:
    name = name or "pid_controller"
    if source.ff_velocity_scale != 0.0:
        warnings.append(
            f"pid_controller has no velocity feed-forward: ff_velocity_scale {source.ff_velocity_scale:g} is dropped"
        )
    body = ["    dof_names:"] + [f"      - {yaml_key(j)}" for j in source.joint_names]
    body += [
        "    command_interface: effort",
        "    reference_and_state_interfaces:",
        "      - position",
        "      - velocity",
    ]
    body += _gains_block(source, distro, "ros2-pid", extra_terms(source, distro, "ros2-pid"))
    return _ros2_file(source, "ros2-pid", distro, name, "pid_controller/PidController", body, dt, warnings)


def _mjcf(source: GainSet, distro: str, name: str | None, dt: float | None, warnings: list[str]) -> str:
    g = source.gains
    dropped = [f"{n} Ki={g.ki[0, j]:g}" for j, n in enumerate(source.joint_names) if g.ki[0, j] != 0.0]
    if dropped:
        warnings.append("MJCF position actuators have no integral term: dropped " + ", ".join(dropped))
    comment = "\n".join(header(source, "mjcf", ""))
    comment += "\nkp = Kp [N*m/rad], kv = Kd [N*m*s/rad], forcerange = the URDF effort limit."
    comment += "\nPosition actuators have no integral term: Ki is dropped."
    if source.armature:
        pairs = ", ".join(f"{printable(n)} {a:g}" for n, a in zip(source.joint_names, source.armature, strict=True))
        comment += f"\nThe gains were tuned with this armature [kg*m^2] on each joint: {pairs}."
        comment += "\nGive the model's joints the same (<joint armature=...>), as pidga verify does."
    comment += '\nInclude in a model made from the same URDF: <include file="pidga_actuators.xml"/>'
    limits = source.limits
    return actuator_xml(source.joint_names, g.kp[0], g.kd[0], limits, model=name or "pidga", comment=comment)


def _drake(source: GainSet, distro: str, name: str | None, dt: float | None, warnings: list[str]) -> str:
    from pidga.deploy.drake import snippet

    return snippet(source)
