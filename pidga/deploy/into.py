"""Gains into the user's own ros2_control file: ``pidga export --into controllers.yaml``.

A robot's ``controllers.yaml`` holds many controllers, comments and launch substitutions
(``$(var tf_prefix)``); rewriting it from pidga's template would lose them. :func:`merge_ros2`
loads it with a round-trip YAML reader (``ruamel.yaml``), changes only the ``gains`` of the
named controller's joints (the keys its release declares, as :mod:`pidga.deploy.export` writes
them) and dumps it back: every other key, comment and the layout stay as they were (tested on
a copy of the Universal Robots driver's ``ur_controllers.yaml``).

The controller must exist, be a ``joint_trajectory_controller`` or a ``pid_controller`` (its
``type``, in the controller manager's list or its own parameters) on an ``effort`` command
interface, and list every tuned joint; a file joint written with a launch substitution
(``$(var tf_prefix)shoulder_pan_joint``) matches the joint it names after it, and keeps its
spelling. Anything else is refused in one line naming the file, the controller and what is
missing.
"""

from __future__ import annotations

import io
import re
from pathlib import Path
from typing import Any

from pidga.deploy.export import extra_terms, pid_terms
from pidga.deploy.gainset import GainSet
from pidga.exceptions import ConfigError

#: A launch substitution such as ``$(var tf_prefix)``.
SUBSTITUTION = re.compile(r"\$\([^)]*\)")
KINDS = {"JointTrajectoryController": "ros2-jtc", "PidController": "ros2-pid"}


def _list_offset(text: str) -> int:
    """How far the file indents a list's dashes under their key (0 or 2 in the wild; 2 if no list)."""
    lines = text.splitlines()
    for prev, line in zip(lines, lines[1:], strict=False):
        dash = re.match(r"^(\s*)- ", line)
        key = re.match(r"^(\s*)[^\s#][^#]*:\s*$", prev)
        if dash and key:
            return max(0, len(dash.group(1)) - len(key.group(1)))
    return 2


def _yaml() -> Any:
    try:
        from ruamel.yaml import YAML
    except ImportError:  # pragma: no cover - a dependency
        raise ConfigError("--into", "needs ruamel.yaml (pip install ruamel.yaml)") from None
    y = YAML()
    y.preserve_quotes = True
    y.width = 4096
    return y


def _kind(data: Any, name: str, params: Any) -> str | None:
    listed = ((data.get("controller_manager") or {}).get("ros__parameters") or {}).get(name) or {}
    kind = str(params.get("type") or (listed.get("type") if hasattr(listed, "get") else "") or "")
    for key, fmt in KINDS.items():
        if kind.endswith(key):
            return fmt
    return None


def merge_ros2(path: str | Path, source: GainSet, controller: str, distro: str) -> tuple[str, str, list[str]]:
    """``(text, format, warnings)``: the file at ``path`` with ``controller``'s gains set to
    ``source``'s for ``distro``, all else unchanged."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError("--into", f"{p}: no such file")
    y = _yaml()
    text = p.read_text(encoding="utf-8")
    offset = _list_offset(text)
    y.indent(mapping=2, sequence=offset + 2, offset=offset)
    try:
        data = y.load(text)
    except Exception as exc:  # ruamel's parser errors have no common public base
        raise ConfigError("--into", f"{p} is not YAML ({str(exc).splitlines()[0]})") from None
    if not hasattr(data, "get"):
        raise ConfigError("--into", f"{p} is not a ros2_control parameters file")
    if controller not in data:
        found = [k for k, v in data.items() if hasattr(v, "get") and "ros__parameters" in v]
        found = [k for k in found if k != "controller_manager"]
        raise ConfigError("--into", f"{p} has no controller '{controller}' (has: {', '.join(found) or 'none'})")
    params: Any = (data[controller] or {}).get("ros__parameters")
    if not hasattr(params, "get"):
        raise ConfigError("--into", f"{p}: controller '{controller}' has no ros__parameters")
    fmt = _kind(data, controller, params)
    if fmt is None:
        raise ConfigError(
            "--into", f"{p}: controller '{controller}' is not a joint_trajectory_controller or pid_controller"
        )
    interfaces = params.get("command_interfaces") if fmt == "ros2-jtc" else [params.get("command_interface")]
    if list(interfaces or []) != ["effort"]:
        raise ConfigError(
            "--into",
            f"{p}: controller '{controller}' commands {list(interfaces or [])}, not effort: its gains would not "
            "run the tuned law (set its command interface to effort first)",
        )
    listed = list(params.get("joints" if fmt == "ros2-jtc" else "dof_names") or [])
    by_name = {SUBSTITUTION.sub("", str(j)): str(j) for j in listed}
    missing = [j for j in source.joint_names if j not in by_name and j not in listed]
    if missing:
        raise ConfigError("--into", f"{p}: controller '{controller}' has no joint {', '.join(missing)}")
    untuned = [j for j in listed if SUBSTITUTION.sub("", str(j)) not in source.joint_names]
    if untuned:
        extra = ", ".join(map(str, untuned))
        raise ConfigError("--into", f"{p}: controller '{controller}' also runs {extra}, which were not tuned")
    from ruamel.yaml.comments import CommentedMap

    gains = params.get("gains")
    if gains is None:
        gains = CommentedMap()
        params["gains"] = gains
    for j, joint in enumerate(source.joint_names):
        key = by_name.get(joint, joint)
        entry = gains.get(key)
        if entry is None:
            entry = CommentedMap()
            gains[key] = entry
        for name, value in pid_terms(source, j, distro, fmt) + extra_terms(source, distro, fmt):
            entry[name] = float(value) if isinstance(value, float) or hasattr(value, "dtype") else value
    warnings = []
    rate = ((data.get("controller_manager") or {}).get("ros__parameters") or {}).get("update_rate")
    period = source.control_period or source.dt
    if rate and period and abs(float(rate) * period - 1.0) > 1e-6:
        warnings.append(f"{p}: update_rate {rate} Hz, the gains were tuned at {1.0 / period:g} Hz")
    out = io.StringIO()
    y.dump(data, out)
    return out.getvalue(), fmt, warnings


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
