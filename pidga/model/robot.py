"""The robot: a Pinocchio model built from a URDF, reduced to the joints pidga controls.

Everything outside this module and :mod:`pidga.sim.simulate` speaks in *joint coordinates*: one
number per controlled joint, the angle [rad] of a revolute or continuous joint or the
displacement [m] of a prismatic one. Pinocchio stores a continuous joint as ``(cos, sin)``
(``nq != nv``); :meth:`Robot.to_pin_q` maps joint coordinates to Pinocchio's configuration.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from pidga.exceptions import JointError, PidgaWarning, RobotError
from pidga.model.model_urdf import from_pinocchio
from pidga.model.pinmodel import (
    check_inertia,
    configuration,
    default_effort,
    default_home,
    distinct_frame_names,
    into_limits,
)
from pidga.model.sources import joint_positions, modelling_notes, resolve_source
from pidga.model.urdf import CONTROLLABLE_TYPES, captured_stderr, check_urdf, joint_table, parse_urdf

#: Joints whose name contains one of these words are locked unless asked for: a gripper's
#: fingers are not arm joints, and their tiny masses would force a much smaller time step.
GRIPPER_WORDS = ("finger", "gripper")


@dataclass(frozen=True)
class RobotSpec:
    """Plain data from which :func:`load_robot` rebuilds a robot (e.g. in a worker process).

    Attributes:
        urdf_xml: The URDF text.
        source: Where it came from (a path, an example-robot-data name or ``"<urdf string>"``).
        joints: Controlled joints, in model order.
        locked: Positions of the locked joints [rad or m].
        home: Home position of the controlled joints [rad or m].
        package_dirs: Folders where ``package://`` mesh paths resolve.
    """

    urdf_xml: str
    source: str
    joints: tuple[str, ...]
    locked: tuple[tuple[str, float], ...]
    home: tuple[float, ...]
    package_dirs: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class Robot:
    """A fixed-base robot reduced to its controlled joints.

    Attributes:
        name: The robot's name in its URDF.
        source: File path, example-robot-data name, or ``"<urdf string>"``.
        urdf_xml: The URDF text the model was built from.
        model: Pinocchio model of the controlled joints (the others locked).
        full_model: Pinocchio model of the whole URDF.
        joint_names: Controlled joints, in model order (the order of all per-joint arrays).
        joint_types: URDF type of each controlled joint.
        lower: Lower position limits [rad or m] (``-inf`` for continuous joints).
        upper: Upper position limits [rad or m] (``+inf`` for continuous joints).
        effort_limit: Torque/force limits [N*m or N]; where the URDF gives none, pidga's
            default bound :func:`pidga.model.pinmodel.default_effort` (said in ``warnings``).
        velocity_limit: Velocity limits [rad/s or m/s] (``inf`` where the URDF gives none).
        damping: Viscous friction [N*m*s/rad or N*s/m] from the URDF's ``<dynamics>``.
        friction: Coulomb friction [N*m or N] from the URDF's ``<dynamics>``.
        home: Home position [rad or m]: the reference posture for example-robot-data robots,
            otherwise zero clipped into the limits.
        locked: Positions of the locked joints [rad or m].
        package_dirs: Folders where ``package://`` mesh paths resolve.
        warnings: What pidga does differently from the robot's own description (a floating
            base held fixed, mimic joints controlled on their own), one sentence each.
        geometry: ``(visual, collision)`` Pinocchio geometry models given with a Pinocchio
            model (then ``full_model`` is that model), or ``None``: from the URDF.
    """

    name: str
    source: str
    urdf_xml: str
    model: pin.Model
    full_model: pin.Model
    joint_names: tuple[str, ...]
    joint_types: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    effort_limit: np.ndarray
    velocity_limit: np.ndarray
    damping: np.ndarray
    friction: np.ndarray
    home: np.ndarray
    locked: Mapping[str, float]
    package_dirs: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    geometry: tuple[Any, Any] | None = field(default=None, repr=False)
    _q_simple: tuple[np.ndarray, np.ndarray] = field(default=(np.zeros(0, int), np.zeros(0, int)), repr=False)
    _q_cont: tuple[np.ndarray, np.ndarray] = field(default=(np.zeros(0, int), np.zeros(0, int)), repr=False)

    def __repr__(self) -> str:
        # One line: the URDF text and the models are kept, not printed (they ran to 17 KB).
        joints = ", ".join(self.joint_names)
        return f"Robot(name={self.name!r}, joints=[{joints}], source={self.source!r})"

    @property
    def n(self) -> int:
        """Number of controlled joints."""
        return len(self.joint_names)

    @property
    def nq(self) -> int:
        """Size of Pinocchio's configuration vector for the controlled joints."""
        return int(self.model.nq)

    @property
    def continuous(self) -> np.ndarray:
        """Boolean mask of the continuous (unbounded) joints."""
        return np.array([t == "continuous" for t in self.joint_types], dtype=bool)

    @property
    def q_index(self) -> np.ndarray:
        """Index of each joint's first entry in Pinocchio's configuration vector ``(n,)``."""
        index = np.zeros(self.n, dtype=np.int64)
        index[self._q_simple[1]] = self._q_simple[0]
        index[self._q_cont[1]] = self._q_cont[0]
        return index

    @property
    def has_continuous(self) -> bool:
        """Whether any controlled joint is continuous (so ``nq != nv``)."""
        return bool(self.continuous.any())

    def spec(self) -> RobotSpec:
        """Plain data that rebuilds this robot with :func:`load_robot`."""
        return RobotSpec(
            urdf_xml=self.urdf_xml,
            source=self.source,
            joints=self.joint_names,
            locked=tuple(sorted((k, float(v)) for k, v in self.locked.items())),
            home=tuple(float(x) for x in self.home),
            package_dirs=self.package_dirs,
        )

    def to_pin_q(self, q: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Map joint coordinates ``(..., n)`` to Pinocchio configurations ``(..., nq)``."""
        q = np.asarray(q, dtype=float)
        if not self.has_continuous:
            if out is None:
                return q.copy()
            out[...] = q
            return out
        if out is None:
            out = np.empty(q.shape[:-1] + (self.nq,))
        (sq, st) = self._q_simple
        (cq, ct) = self._q_cont
        out[..., sq] = q[..., st]
        out[..., cq] = np.cos(q[..., ct])
        out[..., cq + 1] = np.sin(q[..., ct])
        return out

    def from_pin_q(self, q_pin: np.ndarray) -> np.ndarray:
        """Map Pinocchio configurations ``(..., nq)`` to joint coordinates ``(..., n)``."""
        q_pin = np.asarray(q_pin, dtype=float)
        if not self.has_continuous:
            return q_pin.copy()
        out = np.empty(q_pin.shape[:-1] + (self.n,))
        (sq, st) = self._q_simple
        (cq, ct) = self._q_cont
        out[..., st] = q_pin[..., sq]
        out[..., ct] = np.arctan2(q_pin[..., cq + 1], q_pin[..., cq])
        return out

    def mass_matrix(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Joint-space inertia matrix M(q) ``(n, n)`` [kg*m^2] at one configuration."""
        data = self.model.createData()
        m = pin.crba(self.model, data, self.to_pin_q(np.asarray(q, dtype=float)))
        return np.triu(m) + np.triu(m, 1).T

    def inverse_mass_matrix(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Inverse joint-space inertia M(q)^-1 ``(n, n)`` at one configuration."""
        data = self.model.createData()
        m = pin.computeMinverse(self.model, data, self.to_pin_q(np.asarray(q, dtype=float)))
        return np.triu(m) + np.triu(m, 1).T

    def gravity(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Gravity torque G(q) ``(n,)`` [N*m or N]: what holds the robot still at ``q``."""
        data = self.model.createData()
        return np.array(pin.computeGeneralizedGravity(self.model, data, self.to_pin_q(np.asarray(q, dtype=float))))

    def nonlinear_effects(self, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray) -> np.ndarray:
        """Coriolis, centrifugal and gravity torques C(q, v) v + G(q) ``(n,)``."""
        data = self.model.createData()
        return np.array(
            pin.nonLinearEffects(self.model, data, self.to_pin_q(np.asarray(q, dtype=float)), np.asarray(v, float))
        )

    def to_full_q(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Pinocchio configuration of the *full* model: ``q`` on the controlled joints, the
        locked joints at their positions (for display)."""
        q = np.asarray(q, dtype=float)
        full = self.full_model
        out = pin.neutral(full)
        values = dict(self.locked)
        values.update(zip(self.joint_names, q.tolist(), strict=True))
        for jid in range(1, full.njoints):
            joint = full.joints[jid]
            value = values.get(full.names[jid])
            if value is None or joint.nv != 1:
                continue
            if joint.nq == 2:
                out[joint.idx_q], out[joint.idx_q + 1] = math.cos(value), math.sin(value)
            else:
                out[joint.idx_q] = value
        return out

    def clip_to_limits(self, q: np.ndarray) -> np.ndarray:
        """Clip joint coordinates into the position limits."""
        return np.clip(q, self.lower, self.upper)


def load_robot(
    source: Any,
    joints: Sequence[str] | None = None,
    locked: Mapping[str, float] | None = None,
    home: Sequence[float] | None = None,
    *,
    package_dirs: Sequence[str | os.PathLike[str]] | None = None,
    visual_model: Any = None,
    collision_model: Any = None,
) -> Robot:
    """Load a robot from a URDF path or text, an example-robot-data name, or Pinocchio objects.

    Args:
        source: A path to a ``.urdf`` file, URDF XML text, the name of a robot that
            example-robot-data ships (``"ur5"``, ``"panda"``, ...), a :class:`RobotSpec`, a
            ``pinocchio.Model`` or a ``pinocchio.RobotWrapper`` (written out as its URDF,
            :mod:`pidga.model.model_urdf`; its geometry, or ``visual_model``/``collision_model``,
            is what the viewer draws: a bare model works everywhere but there).
        package_dirs: Folders where ``package://`` mesh paths resolve (default: beside the file).
        joints: Joints to control. Default: every revolute, continuous and prismatic joint
            except gripper joints (names containing "finger" or "gripper").
        locked: Positions [rad or m] of joints that are not controlled. Default: the home pose.
        home: Home position of the controlled joints [rad or m]; default from the robot.

    Raises:
        RobotError: The description is missing, malformed or physically invalid.
        JointError: A joint named in ``joints`` or ``locked`` is not in the model or cannot be
            controlled.
    """
    dirs: tuple[str, ...]
    display, geometry = None, None
    posture: dict[str, float] = {}
    if isinstance(source, RobotSpec):
        label, xml, dirs = source.source, source.urdf_xml, source.package_dirs
        joints = source.joints if joints is None else joints
        locked = dict(source.locked) if locked is None else locked
        home = source.home if home is None else home
    elif isinstance(source, (str, os.PathLike)):
        label, xml, dirs, posture = resolve_source(source)
    else:
        label, xml, display, geometry = from_pinocchio(source, visual_model, collision_model)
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
        _q_simple=_pairs(simple),
        _q_cont=_pairs(cont),
    )
