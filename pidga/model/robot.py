"""Loading a robot: from a URDF, an MJCF, example-robot-data or Pinocchio objects, reduced to
the joints pidga controls (:class:`~pidga.model.robot_model.Robot`, re-exported here).
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from pidga.exceptions import JointError, PidgaWarning, RobotError
from pidga.model.model_urdf import from_pinocchio, model_armature
from pidga.model.pinmodel import (
    check_inertia,
    configuration,
    default_effort,
    default_home,
    distinct_frame_names,
    into_limits,
)
from pidga.model.robot_model import Robot, RobotSpec
from pidga.model.sources import joint_positions, modelling_notes, resolve_source
from pidga.model.urdf import CONTROLLABLE_TYPES, captured_stderr, check_urdf, joint_table, parse_urdf

__all__ = ["GRIPPER_WORDS", "Robot", "RobotSpec", "load_robot"]

#: Joints whose name contains one of these words are locked unless asked for: a gripper's
#: fingers are not arm joints, and their tiny masses would force a much smaller time step.
GRIPPER_WORDS = ("finger", "gripper")


def load_robot(
    source: Any,
    joints: Sequence[str] | None = None,
    locked: Mapping[str, float] | None = None,
    home: Sequence[float] | None = None,
    *,
    package_dirs: Sequence[str | os.PathLike[str]] | None = None,
    visual_model: Any = None,
    collision_model: Any = None,
    armature: float | Sequence[float] | Mapping[str, float] | None = None,
) -> Robot:
    """Load a robot from a URDF or MJCF path or text, an example-robot-data name, an
    identified robot's folder, or Pinocchio objects.

    Args:
        source: A path to a ``.urdf`` file, URDF XML text, a MuJoCo MJCF file or text (root
            element ``<mujoco>``, :mod:`pidga.model.mjcf_robot`), the folder ``pidga identify``
            wrote (:mod:`pidga.ident.store`), the name of a robot that example-robot-data
            ships (``"ur5"``, ``"panda"``, ...), a :class:`RobotSpec`, a ``pinocchio.Model``
            or a ``pinocchio.RobotWrapper`` (written out as its URDF,
            :mod:`pidga.model.model_urdf`, its armature kept; its geometry, or
            ``visual_model``/``collision_model``, is what the viewer draws: a bare model works
            everywhere but there).
        package_dirs: Folders where ``package://`` mesh paths resolve (default: beside the file).
        joints: Joints to control. Default: every revolute, continuous and prismatic joint
            except gripper joints (names containing "finger" or "gripper").
        locked: Positions [rad or m] of joints that are not controlled. Default: the home pose.
        home: Home position of the controlled joints [rad or m]. Default, one rule for every
            form: the robot's own reference posture where it has one (example-robot-data's
            SRDF posture, a ``RobotWrapper``'s ``q0``, a ``pinocchio.Model``'s
            ``referenceConfigurations["default"]`` or its only one, an MJCF's ``home``
            keyframe, an identified robot's stored home), else zero, moved into the limits.
        armature: Rotor inertia of the controlled joints [kg*m^2 or kg]: one value for every
            joint, one per joint, or ``{joint: value}`` (the others keep the source's). Default:
            the source's (MJCF, Pinocchio model, identified robot), else none.

    Raises:
        RobotError: The description is missing, malformed or physically invalid.
        JointError: A joint named in ``joints`` or ``locked`` is not in the model or cannot be
            controlled.
    """
    dirs: tuple[str, ...]
    display, geometry = None, None
    posture: dict[str, float] = {}
    given_armature: dict[str, float] | tuple[float, ...] = {}
    mjcf_xml = ""
    if isinstance(source, RobotSpec):
        label, xml, dirs = source.source, source.urdf_xml, source.package_dirs
        joints = source.joints if joints is None else joints
        locked = dict(source.locked) if locked is None else locked
        home = source.home if home is None else home
        given_armature, mjcf_xml = source.armature, source.mjcf_xml
    elif isinstance(source, (str, os.PathLike)):
        found = resolve_source(source)
        label, xml, dirs, posture = found.label, found.xml, found.package_dirs, found.posture
        given_armature, mjcf_xml = found.armature, found.mjcf_xml
        display, geometry = found.display, found.geometry
        joints = (found.joints or None) if joints is None else joints
        locked = (found.locked or None) if locked is None else locked
    else:
        label, xml, display, geometry = from_pinocchio(source, visual_model, collision_model)
        pin_model = source if isinstance(source, pin.Model) else source.model
        given_armature = model_armature(pin_model)
        posture = reference_posture(pin_model, getattr(source, "q0", None))
        dirs = ()
    if package_dirs is not None:
        dirs = tuple(str(d) for d in package_dirs)
    urdf = parse_urdf(xml, label)
    check_urdf(urdf, label)
    table = joint_table(urdf)
    try:
        with captured_stderr() as said:
            full = pin.buildModelFromXML(xml)
    except Exception as exc:  # Pinocchio raises RuntimeError/ValueError with C++ text
        detail = " ".join(said.getvalue().split())[:300]
        raise RobotError(label, f"Pinocchio cannot build a model ({exc}{'; ' + detail if detail else ''})") from None

    movable = [name for name in full.names[1:] if full.joints[full.getJointId(name)].nv >= 1]
    controllable = [n for n in movable if table.get(n) is not None and table[n].type in CONTROLLABLE_TYPES]
    if joints is None:
        chosen = [n for n in controllable if not any(w in n.lower() for w in GRIPPER_WORDS)] or controllable
    else:
        chosen = list(joints)
        if not chosen:
            raise JointError("", "no joint chosen to control", controllable)
        for name in chosen:
            if name not in movable:
                raise JointError(name, f"is not a movable joint of {label}", controllable)
            if name not in controllable:
                raise JointError(name, f"has type '{table[name].type}' and can only be locked", controllable)
        if len(set(chosen)) != len(chosen):
            dup = next(n for n in chosen if chosen.count(n) > 1)
            raise JointError(dup, "is listed twice")
    chosen_set = set(chosen)
    locked = dict(locked or {})
    for name in locked:
        if name not in movable:
            raise JointError(name, f"cannot be locked: not a movable joint of {label}", movable)
        if name in chosen_set:
            raise JointError(name, "is both controlled and locked")

    # Full-model configuration that holds the locked joints where they belong.
    q_full = pin.neutral(full)
    for jid in range(1, full.njoints):
        name = full.names[jid]
        joint = full.joints[jid]
        if joint.nv != 1:
            continue
        value = locked.get(name, posture.get(name, default_home(table.get(name))))
        if not math.isfinite(value):
            raise JointError(name, f"locked position must be finite, got {value}")
        if joint.nq == 2:
            q_full[joint.idx_q] = math.cos(value)
            q_full[joint.idx_q + 1] = math.sin(value)
        else:
            q_full[joint.idx_q] = value
    lock_ids = [full.getJointId(n) for n in movable if n not in chosen_set]
    model = pin.buildReducedModel(distinct_frame_names(full), lock_ids, q_full) if lock_ids else full.copy()
    locked_out = {full.names[j]: joint_positions(full, q_full).get(full.names[j], 0.0) for j in lock_ids}

    names = tuple(model.names[1:])
    for jid in range(1, model.njoints):
        if model.joints[jid].nv != 1:
            raise JointError(
                model.names[jid], "has more than one degree of freedom and can only be locked", controllable
            )
    types = tuple(table[n].type for n in names)
    lower = np.array([table[n].lower for n in names])
    upper = np.array([table[n].upper for n in names])
    if home is None:
        home_arr = np.array([into_limits(posture.get(n, default_home(table[n])), table[n]) for n in names])
    else:
        home_arr = np.asarray(home, dtype=float)
        if home_arr.shape != (len(names),):
            raise JointError("home", f"needs {len(names)} values, got {home_arr.size}")

    simple = [
        (model.joints[j].idx_q, model.joints[j].idx_v) for j in range(1, model.njoints) if model.joints[j].nq == 1
    ]
    cont = [(model.joints[j].idx_q, model.joints[j].idx_v) for j in range(1, model.njoints) if model.joints[j].nq == 2]

    def _pairs(pairs: list[tuple[int, int]]) -> tuple[np.ndarray, np.ndarray]:
        arr = np.array(pairs, dtype=int).reshape(-1, 2)
        return arr[:, 0].copy(), arr[:, 1].copy()

    if isinstance(given_armature, Mapping):
        given_armature = {k: v for k, v in given_armature.items() if k in names}
    _set_armature(model, names, given_armature, label)
    if armature is not None:
        _set_armature(model, names, armature, "--armature")
    check_inertia(model, names, home_arr if home_arr.size else np.zeros(len(names)), simple, cont, label)

    # Model order is v-order; joint coordinates follow it.
    order = [model.joints[j].idx_v for j in range(1, model.njoints)]
    if order != list(range(len(names))):
        raise RobotError(label, "unexpected joint ordering in the reduced model")
    effort = np.array([table[n].effort for n in names])
    notes = modelling_notes(xml, label, names, source if isinstance(source, str) else "")
    if not np.all(np.isfinite(effort)):
        bound = default_effort(model, configuration(model, home_arr, simple, cont))
        free = ~np.isfinite(effort)
        effort[free] = bound[free]
        listed = ", ".join(f"{n} {b:.3g}" for n, b, f in zip(names, bound, free, strict=True) if f)
        notes += (f"{label}: no effort limit in the URDF for {listed} [N*m or N]: pidga's default bound "
                  "(M_jj(home) * 50 rad/s^2 + twice its largest gravity torque)",)  # fmt: skip
    for note in notes:
        warnings.warn(note, PidgaWarning, stacklevel=2)
    return Robot(
        name=urdf.robot.name,
        source=label,
        urdf_xml=xml,
        model=model,
        full_model=full if display is None else display,
        joint_names=names,
        joint_types=types,
        lower=lower,
        upper=upper,
        effort_limit=effort,
        velocity_limit=np.array([table[n].velocity for n in names]),
        damping=np.array([table[n].damping for n in names]),
        friction=np.array([table[n].friction for n in names]),
        home=home_arr,
        locked=locked_out,
        package_dirs=dirs,
        warnings=notes,
        geometry=geometry,
        mjcf_xml=mjcf_xml,
        _q_simple=_pairs(simple),
        _q_cont=_pairs(cont),
    )


#: The largest armature pidga takes [kg*m^2 or kg]: a rotor's reflected inertia, however
#: geared, is far below (a 1e300 would leave the mass matrix's eigenvalues without a number).
MAX_ARMATURE = 1e6


def _set_armature(
    model: pin.Model, names: tuple[str, ...], value: float | Sequence[float] | Mapping[str, float], label: str
) -> None:
    """Write the armature of the controlled joints into ``model`` (see :func:`load_robot`)."""
    if isinstance(value, Mapping):
        unknown = [k for k in value if k not in names]
        if unknown:
            raise JointError(unknown[0], f"has an armature in {label} but is not a controlled joint", list(names))
        values = {k: float(v) for k, v in value.items()}
    else:
        arr = np.atleast_1d(np.asarray(value, dtype=float))
        if arr.size == 0:
            return
        if arr.size not in (1, len(names)):
            raise JointError("armature", f"needs 1 value or {len(names)} (one per joint), got {arr.size}")
        values = dict(zip(names, np.broadcast_to(arr, (len(names),)).tolist(), strict=True))
    for name, v in values.items():
        if not (math.isfinite(v) and 0 <= v <= MAX_ARMATURE):
            raise JointError(
                name, f"armature must be a finite number >= 0 and at most {MAX_ARMATURE:g} [kg*m^2 or kg], got {v:g}"
            )
        model.armature[model.joints[model.getJointId(name)].idx_v] = v


def reference_posture(model: pin.Model, q0: Any = None) -> dict[str, float]:
    """Joint positions of a Pinocchio model's reference posture: ``q0`` (a ``RobotWrapper``'s),
    else its ``referenceConfigurations["default"]`` or its only one, else none."""
    q = None if q0 is None else np.asarray(q0, dtype=float).ravel()
    if q is None or q.size != model.nq:
        configurations = {e.key(): np.asarray(e.data()) for e in model.referenceConfigurations}
        q = configurations.get("default")
        if q is None and len(configurations) == 1:
            q = next(iter(configurations.values()))
    if q is None or q.size != model.nq or not np.all(np.isfinite(q)):
        return {}
    return joint_positions(model, q)
