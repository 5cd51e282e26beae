"""Gains into the user's own ros2_control file: ``pidga export --into controllers.yaml``.

A robot's ``controllers.yaml`` holds many controllers, comments and launch substitutions
(``$(var tf_prefix)``). :func:`merge_ros2` changes only the lines of the gains it sets, byte for
byte elsewhere (:mod:`pidga.deploy.splice`): each tuned joint's ``p``, ``i``, ``d`` and the
clamps, anti-windup and feed-forward keys its release declares (as :mod:`pidga.deploy.export`
writes them) replace their values in place, in block or flow style; keys of the old gains that
this release does not read (``i_clamp`` in a Jazzy file, ``antiwindup: true``) are removed and
listed; a missing joint entry or ``gains`` block is added in the file's own indentation.

The controller must exist, be a ``joint_trajectory_controller`` or a ``pid_controller`` (its
``type``, in the controller manager's list or its own parameters) commanding ``effort``, read
the ``position`` and ``velocity`` states the tuned law reads, and list every tuned joint (a
file joint written with a launch substitution matches the joint it names after it, and keeps
its spelling). Without ``--name`` the one controller of the file that fits is taken. Gains
shared with another controller through a YAML anchor are refused (setting them would set that
one's too). Anything else is refused in one line naming the file, the controller and what is
wrong.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from pidga.deploy.export import extra_terms, pid_terms, yaml_key, yaml_value
from pidga.deploy.gainset import GainSet
from pidga.deploy.splice import Splice, block_end, flow_span, read_user_yaml, scalar_end, split_flow
from pidga.exceptions import ConfigError

#: A launch substitution such as ``$(var tf_prefix)``.
SUBSTITUTION = re.compile(r"\$\([^)]*\)")
KINDS = {"JointTrajectoryController": "ros2-jtc", "PidController": "ros2-pid"}
#: Every per-joint key pidga writes for some release, and the old name of the wrap switch: a
#: key of these that the target release does not read is stale.
KNOWN = {
    "p", "i", "d", "i_clamp", "i_clamp_max", "i_clamp_min", "u_clamp_max", "u_clamp_min", "antiwindup",
    "antiwindup_strategy", "angle_wraparound", "normalize_error", "ff_velocity_scale", "feedforward_gain",
}  # fmt: skip


def _mapping(node: Any) -> bool:
    return hasattr(node, "items") and hasattr(node, "lc")


def _get(node: Any, key: str) -> Any:
    """``node[key]`` of a mapping, ``None`` for anything else."""
    return node.get(key) if _mapping(node) else None


def _kind(data: Any, name: str, params: Any) -> str | None:
    entry = _get(_get(_get(data, "controller_manager"), "ros__parameters"), name)
    kind = str(params.get("type") or _get(entry, "type") or "")
    for key, fmt in KINDS.items():
        if kind.endswith(key):
            return fmt
    return None


def _params(data: Any, name: str) -> Any:
    node = data.get(name)
    params = node.get("ros__parameters") if _mapping(node) else None
    return params if _mapping(params) else None


def _joints(params: Any, fmt: str) -> list[str]:
    listed = params.get("joints" if fmt == "ros2-jtc" else "dof_names")
    return [str(j) for j in listed] if isinstance(listed, list) else []


def _commands(params: Any, fmt: str) -> list[str]:
    found = params.get("command_interfaces") if fmt == "ros2-jtc" else [params.get("command_interface")]
    return [str(x) for x in found] if isinstance(found, list) else [str(found)]


def candidates(data: Any, joints: tuple[str, ...]) -> list[str]:
    """The controllers of a parsed file that command exactly ``joints`` by effort."""
    out = []
    for name in data if _mapping(data) else []:
        params = _params(data, name) if name != "controller_manager" else None
        fmt = _kind(data, name, params) if params is not None else None
        if fmt is None:
            continue
        listed = {SUBSTITUTION.sub("", j) for j in _joints(params, fmt)}
        if listed == set(joints) and _commands(params, fmt) == ["effort"]:
            out.append(str(name))
    return out


def _walk_ids(node: Any, seen: dict[int, int]) -> None:
    """Count how often each container of the document is reached (an alias reaches its anchor's twice)."""
    if _mapping(node) or isinstance(node, list):
        seen[id(node)] = seen.get(id(node), 0) + 1
        if seen[id(node)] > 1:
            return
        for child in node.values() if _mapping(node) else node:
            _walk_ids(child, seen)


def _refuse_shared(data: Any, nodes: list[tuple[str, Any]], where: str) -> None:
    seen: dict[int, int] = {}
    _walk_ids(data, seen)
    for label, node in nodes:
        anchor = getattr(getattr(node, "anchor", None), "value", None)
        if seen.get(id(node), 0) > 1 or getattr(node, "merge", None):
            how = f" (&{anchor})" if anchor else ""
            raise ConfigError(
                "--into",
                f"{where}: {label} is shared with another place of the file through a YAML anchor{how}; setting it "
                "would set that one too: give this controller its own gains",
            )


def _check(p: Path, data: Any, controller: str, source: GainSet) -> tuple[Any, str, dict[str, str]]:
    """``(params, format, file spelling of each tuned joint)``, or a one-line refusal."""
    if controller not in data:
        found = [str(k) for k in data if k != "controller_manager" and _params(data, k) is not None]
        raise ConfigError("--into", f"{p} has no controller '{controller}' (has: {', '.join(found) or 'none'})")
    params = _params(data, controller)
    if params is None:
        raise ConfigError("--into", f"{p}: controller '{controller}' has no ros__parameters mapping")
    fmt = _kind(data, controller, params)
    if fmt is None:
        raise ConfigError(
            "--into", f"{p}: controller '{controller}' is not a joint_trajectory_controller or pid_controller"
        )
    commands = _commands(params, fmt)
    if commands != ["effort"]:
        raise ConfigError(
            "--into",
            f"{p}: controller '{controller}' commands {commands}, not effort: its gains would not run the tuned law "
            "(set its command interface to effort first)",
        )
    states = params.get("state_interfaces" if fmt == "ros2-jtc" else "reference_and_state_interfaces")
    states = [str(x) for x in states] if isinstance(states, list) else []
    lacking = [s for s in ("position", "velocity") if s not in states]
    if lacking:
        field = "state_interfaces" if fmt == "ros2-jtc" else "reference_and_state_interfaces"
        raise ConfigError(
            "--into",
            f"{p}: controller '{controller}' reads no {' or '.join(lacking)} state ({field}: {states}); an effort PID "
            "needs position (upstream refuses to configure without it) and velocity (the D term pidga tuned)",
        )
    listed = _joints(params, fmt)
    by_name = {SUBSTITUTION.sub("", j): j for j in listed}
    missing = [j for j in source.joint_names if j not in by_name]
    if missing:
        raise ConfigError("--into", f"{p}: controller '{controller}' has no joint {', '.join(missing)}")
    untuned = [j for j in listed if SUBSTITUTION.sub("", j) not in source.joint_names]
    if untuned:
        raise ConfigError(
            "--into", f"{p}: controller '{controller}' also runs {', '.join(untuned)}, which were not tuned"
        )
    return params, fmt, by_name


def merge_ros2(
    path: str | Path, source: GainSet, controller: str | None, distro: str
) -> tuple[str, str, str, list[str]]:
    """``(text, format, controller, notes)``: the file at ``path`` with ``controller``'s gains
    set to ``source``'s for ``distro``, every other byte unchanged (``controller`` ``None``: the
    one controller of the file that commands the tuned joints by effort)."""
    p = Path(path)
    doc = read_user_yaml(p)
    data = doc.data
    if not _mapping(data):
        raise ConfigError("--into", f"{p} is not a ros2_control parameters file (no mapping at its top)")
    if controller is None:
        fits = candidates(data, tuple(source.joint_names))
        if len(fits) != 1:
            found = f"{len(fits)} do: {', '.join(fits)}" if fits else "none does"
            raise ConfigError("--name", f"name the controller of {p} to update: one must command the tuned joints by "
                              f"effort, and {found}")  # fmt: skip
        controller = fits[0]
    params, fmt, by_name = _check(p, data, controller, source)
    gains = params.get("gains")
    shared = [("the controller's parameters", params)]
    if _mapping(gains):
        shared += [("its gains", gains)] + [(f"the gains of {k}", v) for k, v in gains.items() if _mapping(v)]
    _refuse_shared(data, shared, f"{p}: controller '{controller}'")
    lines = doc.lines
    edits = Splice(lines, doc.newline)
    terms = [
        pid_terms(source, j, distro, fmt) + extra_terms(source, distro, fmt) for j in range(len(source.joint_names))
    ]
    p_line, p_col = data[controller].lc.key("ros__parameters")
    first = next(iter(params))
    indent = params.lc.key(first)[1]
    step = max(2, indent - p_col)
    stale: dict[str, list[str]] = {}
    if "gains" not in params or gains is None:
        entries = []
        for j, joint in enumerate(source.joint_names):
            entries += _entry_lines(yaml_key(by_name[joint]), terms[j], indent + step, step)
        if "gains" in params:  # `gains:` with nothing under it
            g_line = params.lc.key("gains")[0]
            edits.insert(g_line + 1, entries)
        else:
            edits.insert(block_end(lines, p_line, p_col), [" " * indent + "gains:"] + entries)
    elif not _mapping(gains) or gains.fa.flow_style():
        what = "a flow mapping" if _mapping(gains) else type(gains).__name__
        raise ConfigError("--into", f"{p}: controller '{controller}' has gains that are {what}, not a block mapping "
                          "of joints")  # fmt: skip
    else:
        g_line, g_col = params.lc.key("gains")
        by_file = {SUBSTITUTION.sub("", str(k)): k for k in gains}
        child = gains.lc.key(next(iter(gains)))[1] if len(gains) else indent + step
        for j, joint in enumerate(source.joint_names):
            key = by_file.get(joint)
            if key is None:
                edits.insert(
                    block_end(lines, g_line, g_col), _entry_lines(yaml_key(by_name[joint]), terms[j], child, step)
                )
                continue
            entry = gains[key]
            where = f"{p}: controller '{controller}', gains.{key}"
            if not _mapping(entry):
                raise ConfigError("--into", f"{where} is {type(entry).__name__} {entry!r}, not a mapping of p, i, d")
            removed = (
                _set_flow(edits, lines, gains, key, entry, terms[j], where)
                if entry.fa.flow_style()
                else _set_block(edits, lines, gains, key, entry, terms[j], step, where)
            )
            for name in removed:
                stale.setdefault(name, []).append(joint)
    notes = []
    if stale:
        listed = "; ".join(f"{k} ({', '.join(v)})" for k, v in stale.items())
        notes.append(f"{p}: removed keys of the old gains that {distro}'s {fmt} does not read: {listed}")
    notes += _rate_note(p, data, source)
    return doc.text_of(edits.apply()), fmt, controller, notes


def _entry_lines(key: str, terms: list[tuple[str, Any]], indent: int, step: int) -> list[str]:
    return [" " * indent + f"{key}:"] + [" " * (indent + step) + f"{k}: {yaml_value(v)}" for k, v in terms]


def _set_block(edits: Splice, lines: list[str], gains: Any, key: Any, entry: Any, terms: list[tuple[str, Any]],
               step: int, where: str) -> list[str]:  # fmt: skip
    """Set a block-style joint entry's keys in place, append the missing ones, delete the
    stale ones; returns the names deleted."""
    e_line, e_col = gains.lc.key(key)
    wanted = dict(terms)
    child = entry.lc.key(next(iter(entry)))[1] if len(entry) else e_col + step
    for name in list(entry):
        k_line, _ = entry.lc.key(name)
        v_line, v_col = entry.lc.value(name)
        if name in wanted:
            if _mapping(entry[name]) or isinstance(entry[name], list):
                raise ConfigError("--into", f"{where}.{name} is not a single value")
            edits.replace(v_line, v_col, scalar_end(lines[v_line], v_col), yaml_value(wanted[name]))
        elif name in KNOWN:
            if v_line != k_line:
                raise ConfigError("--into", f"{where}.{name} spans several lines: remove it by hand first")
            edits.delete(k_line)
    new = [" " * child + f"{k}: {yaml_value(v)}" for k, v in terms if k not in entry]
    if new:
        edits.insert(block_end(lines, e_line, e_col), new)
    return [name for name in entry if name not in wanted and name in KNOWN]


def _set_flow(edits: Splice, lines: list[str], gains: Any, key: Any, entry: Any, terms: list[tuple[str, Any]],
              where: str) -> list[str]:  # fmt: skip
    """Set a one-line flow entry (``joint: { p: 600., d: 30. }``): each item of a key set gets
    its new value, stale items go, new ones are appended; the other items keep their text."""
    v_line, v_col = gains.lc.value(key)
    try:
        _, end = flow_span(lines, v_line, v_col)
    except ValueError:
        raise ConfigError("--into", f"{where} is a flow mapping over several lines: write it on one line") from None
    body = lines[v_line][v_col + 1 : end - 1]
    items = split_flow(body)
    wanted = dict(terms)
    second = items[1] if len(items) > 1 else " "
    lead = second[: len(second) - len(second.lstrip())] or " "
    tail = body[len(body.rstrip()) :]
    out, seen, removed = [], set(), []
    for item in items:
        name_text, _, _ = item.partition(":")
        name = name_text.strip().strip("\"'")
        if name in wanted:
            head = item[: item.index(":") + 1]
            out.append(f"{head} {yaml_value(wanted[name])}")
            seen.add(name)
        elif name in KNOWN:
            removed.append(name)
        else:
            out.append(item.rstrip())
    out += [f"{lead}{k}: {yaml_value(v)}" for k, v in terms if k not in seen]
    text = ",".join(out).rstrip() + tail
    edits.replace(v_line, v_col + 1, end - 1, text)
    return removed


def _rate_note(p: Path, data: Any, source: GainSet) -> list[str]:
    period = source.control_period or source.dt
    rate = _get(_get(data.get("controller_manager"), "ros__parameters"), "update_rate")
    if not period:
        return []
    assumed = 1.0 / period
    if rate is None:
        return [f"{p} sets no controller_manager update_rate: the gains assume {assumed:g} Hz, the controller "
                f"period they were tuned at (set update_rate: {round(assumed)})"]  # fmt: skip
    try:
        value = float(rate)
    except (TypeError, ValueError):
        raise ConfigError("--into", f"{p}: controller_manager update_rate is {rate!r}, not a number of Hz") from None
    if abs(value * period - 1.0) > 1e-6:
        return [f"{p}: update_rate {rate} Hz, the gains were tuned at {assumed:g} Hz"]
    return []
