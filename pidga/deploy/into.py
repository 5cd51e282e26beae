"""Gains into the user's own MJCF file: ``pidga export --into robot.xml``.

:func:`merge_mjcf` sets the position servos of the tuned joints and keeps every other character
of the file. The ros2_control YAML counterpart is :mod:`pidga.deploy.ros2_into`.
"""

from __future__ import annotations

import re
from pathlib import Path

from pidga.deploy.gainset import GainSet
from pidga.exceptions import ConfigError

#: An actuator's start tag inside MJCF text: its kind, its attribute text, and its close.
_ACTUATOR = re.compile(r"<(position|general)\b((?:[^>\"']|\"[^\"]*\"|'[^']*')*?)(/?)>")
_ATTRIBUTE = re.compile(r"(\w+)\s*=\s*(\"[^\"]*\"|'[^']*')")


def _set_attributes(attrs: str, values: dict[str, str]) -> str:
    """``attrs`` (an XML start tag's attribute text) with ``values`` set, in place where an
    attribute exists (its quote kept), appended otherwise."""
    seen = set()

    def replace(match: re.Match[str]) -> str:
        name = match.group(1)
        if name not in values:
            return match.group(0)
        seen.add(name)
        quote = match.group(2)[0]
        return f"{name}={quote}{values[name]}{quote}"

    out = _ATTRIBUTE.sub(replace, attrs)
    for name, value in values.items():
        if name not in seen:
            out = out.rstrip() + f' {name}="{value}"' + (" " if out.endswith(" ") else "")
    return out


def merge_mjcf(path: str | Path, source: GainSet) -> tuple[str, list[str]]:
    """``(text, warnings)``: the MJCF file at ``path`` with the position servos of the tuned
    joints set to ``source``'s gains: ``kp``/``kv`` of a ``<position>``, ``gainprm``/``biasprm``
    of a position-servo ``<general>`` (set on the element, which overrides its class); every
    other character of the file unchanged. MuJoCo's position actuator has no integral: Ki is
    dropped, and said."""
    from pidga.deploy.mjcf import read_actuators

    p = Path(path)
    if not p.is_file():
        raise ConfigError("--into", f"{p}: no such file")
    text = p.read_text(encoding="utf-8")
    try:
        servos = read_actuators(text, str(p))
    except ConfigError as exc:
        raise ConfigError("--into", exc.problem) from None
    missing = [j for j in source.joint_names if j not in servos]
    if missing:
        raise ConfigError("--into", f"{p} has no position actuator on {', '.join(missing)}")
    g = source.gains
    index = {name: j for j, name in enumerate(source.joint_names)}
    done: set[str] = set()

    def edit(match: re.Match[str]) -> str:
        kind, attrs, close = match.group(1), match.group(2), match.group(3)
        joint = dict((k, v[1:-1]) for k, v in _ATTRIBUTE.findall(attrs)).get("joint")
        if joint not in index:
            return match.group(0)
        j = index[joint]
        kp, kv = float(g.kp[0, j]), float(g.kd[0, j])
        values = (
            {"kp": repr(kp), "kv": repr(kv)}
            if kind == "position"
            else {"gainprm": repr(kp), "biasprm": f"0 {-kp!r} {-kv!r}"}
        )
        done.add(joint)
        return f"<{kind}{_set_attributes(attrs, values)}{close}>"

    merged = _ACTUATOR.sub(edit, text)
    warnings = []
    dropped = [f"{n} Ki={g.ki[0, j]:g}" for j, n in enumerate(source.joint_names) if g.ki[0, j] != 0.0]
    if dropped:
        warnings.append("MJCF position actuators have no integral term: dropped " + ", ".join(dropped))
    left = [j for j in source.joint_names if j not in done]
    if left:
        raise ConfigError("--into", f"{p}: the actuators of {', '.join(left)} are not position servos pidga can set")
    return merged, warnings
