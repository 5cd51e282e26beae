"""The gains a user already has, read from their controller's own file.

:func:`read_gains` takes a ros2_control parameters YAML (a ``joint_trajectory_controller``'s
``joints`` + ``gains.<joint>``, or a ``pid_controller``'s ``dof_names`` + ``gains.<dof>``) or
an MJCF file (``<position kp kv>`` actuators, or position-servo ``<general>`` ones) and maps
the gains to the robot's controlled joints by name. Every controlled joint must have gains
and every gain entry must be a controlled joint: a missing or extra joint is an error naming
it, never a silently reordered or zero-filled gain set.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pidga.control.controller import Gains
from pidga.exceptions import ConfigError

FIELD = "baseline_from"


def read_gains(path: str | Path, joint_names: Sequence[str], field: str = FIELD) -> Gains:
    """Gains ``(1, n)`` for ``joint_names`` from a ros2_control YAML or an MJCF file.

    MJCF position actuators have no integral term: their ``Ki`` is 0; ``kv`` is ``Kd``.
    ``field`` names the option in errors (``baseline_from``).

    Raises:
        ConfigError: The file is missing or unreadable, holds no gains, names a joint the
            robot does not control, or lacks one it does.
    """
    try:
        return _read(Path(path), joint_names)
    except ConfigError as exc:
        if field == FIELD:
            raise
        raise ConfigError(field, exc.problem) from None


def _read(p: Path, joint_names: Sequence[str]) -> Gains:
    if not p.is_file():
        raise ConfigError(FIELD, f"{p}: no such file")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(FIELD, f"{p}: cannot be read ({exc})") from None
    if p.suffix.lower() == ".py":
        table = _drake_gains(text, p)
        what = "gains"
    elif p.suffix.lower() in (".xml", ".mjcf") or text.lstrip().startswith("<"):
        from pidga.deploy.mjcf import read_actuators

        table = {j: (kp, 0.0, kv) for j, (kp, kv) in read_actuators(text, str(p)).items()}
        what = "position actuators"
    else:
        table = _ros2_gains(text, p)
        what = "gains"
    return _by_name(table, joint_names, p, what)


def _ros2_gains(text: str, path: Path) -> dict[str, tuple[float, float, float]]:
    import yaml

    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        where = getattr(exc, "problem_mark", None)
        line = f" (line {where.line + 1})" if where is not None else ""
        raise ConfigError(FIELD, f"{path} is not valid YAML{line}") from None
    except RecursionError:
        raise ConfigError(FIELD, f"{path} is nested too deeply to be a ros2_control file") from None
    blocks = _controllers(data)
    if not blocks:
        raise ConfigError(
            FIELD,
            f"{path}: no controller with 'gains' (expected <name>: ros__parameters: gains: ...)",
        )
    if len(blocks) > 1:
        raise ConfigError(FIELD, f"{path}: several controllers have gains ({', '.join(blocks)}); keep one in the file")
    ((name, params),) = blocks.items()
    gains = params["gains"]
    declared = params.get("joints") or params.get("dof_names")
    table: dict[str, tuple[float, float, float]] = {}
    for joint, terms in gains.items():
        if not isinstance(terms, dict):
            raise ConfigError(FIELD, f"{path}: {name}.gains.{joint} must be a table of p, i, d")
        values = []
        for key in ("p", "i", "d"):
            raw = terms.get(key, 0.0)  # ros2_control's default for an absent gain
            value = number(raw)
            if value is None:
                raise ConfigError(FIELD, f"{path}: {name}.gains.{joint}.{key} must be a finite number, got {raw!r}")
            values.append(value)
        table[str(joint)] = (values[0], values[1], values[2])
    if declared is not None:
        without = [j for j in declared if j not in table]
        if without:
            raise ConfigError(FIELD, f"{path}: {name} lists joint '{without[0]}' but gives it no gains")
    return table


def _controllers(data: Any) -> dict[str, dict[str, Any]]:
    """``{controller name: parameters}`` of every block with a ``gains`` table."""
    found: dict[str, dict[str, Any]] = {}
    if not isinstance(data, dict):
        return found
    for name, block in data.items():
        if not isinstance(block, dict):
            continue
        params = block.get("ros__parameters", block)
        if isinstance(params, dict) and isinstance(params.get("gains"), dict):
            found[str(name)] = params
    return found


def number(value: Any) -> float | None:
    """A finite number from a YAML value; YAML 1.1 (PyYAML) reads ``1e-05`` and ``1e3``, which
    ROS 2 reads as doubles, as strings: those are numbers too."""
    if isinstance(value, bool):
        return None
    if isinstance(value, str):
        try:
            value = float(value.strip())
        except ValueError:
            return None
    if not isinstance(value, (int, float)) or not np.isfinite(value):
        return None
    return float(value)


def _drake_gains(text: str, p: Path) -> dict[str, tuple[float, float, float]]:
    """``{joint: (kp, ki, kd)}`` of a Drake file as pidga exports it, read without running it:
    the literal ``JOINTS`` list and ``KP``/``KI``/``KD`` ``np.array([...])`` assignments."""
    import ast

    try:
        tree = ast.parse(text)
    except SyntaxError as exc:
        raise ConfigError(FIELD, f"{p} is not Python ({exc.msg}, line {exc.lineno})") from None
    found: dict[str, Any] = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            name, value = node.targets[0].id, node.value
            if isinstance(value, ast.Call) and value.args:  # np.array([...])
                value = value.args[0]
            try:
                found[name] = ast.literal_eval(value)
            except (ValueError, SyntaxError, TypeError):
                continue
    missing = [k for k in ("JOINTS", "KP", "KI", "KD") if not isinstance(found.get(k), list)]
    if missing:
        raise ConfigError(FIELD, f"{p} is not a pidga Drake export (no literal {', '.join(missing)})")
    joints, kp, ki, kd = found["JOINTS"], found["KP"], found["KI"], found["KD"]
    if not len(joints) == len(kp) == len(ki) == len(kd):
        raise ConfigError(FIELD, f"{p}: JOINTS, KP, KI and KD have different lengths")
    try:
        return {str(j): (float(a), float(b), float(c)) for j, a, b, c in zip(joints, kp, ki, kd, strict=True)}
    except (TypeError, ValueError):
        raise ConfigError(FIELD, f"{p}: KP, KI and KD must be numbers") from None


def _by_name(table: dict[str, tuple[float, float, float]], joint_names: Sequence[str], path: Path, what: str) -> Gains:
    controlled = list(joint_names)
    extra = [j for j in table if j not in controlled]
    if extra:
        raise ConfigError(
            FIELD, f"{path}: {what} for joint '{extra[0]}', which is not a controlled joint ({', '.join(controlled)})"
        )
    missing = [j for j in controlled if j not in table]
    if missing:
        raise ConfigError(FIELD, f"{path}: no {what} for joint '{missing[0]}' (the file has: {', '.join(table)})")
    rows = np.array([table[j] for j in controlled], dtype=float)
    return Gains(rows[None, :, 0], rows[None, :, 1], rows[None, :, 2])
