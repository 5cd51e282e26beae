"""The robot: a Pinocchio model reduced to the joints pidga controls, and the plain data it
is rebuilt from (:func:`pidga.model.robot.load_robot` builds both).

Everything outside this module and :mod:`pidga.sim.simulate` speaks in *joint coordinates*: one
number per controlled joint, the angle [rad] of a revolute or continuous joint or the
displacement [m] of a prismatic one. Pinocchio stores a continuous joint as ``(cos, sin)``
(``nq != nv``); :meth:`Robot.to_pin_q` maps joint coordinates to Pinocchio's configuration.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from pidga.model.pinmodel import scratch_data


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
        armature: Rotor inertia per controlled joint [kg*m^2 or kg] (empty: none), which a
            URDF cannot hold.
        mjcf_xml: The MuJoCo MJCF text the robot was read from (empty for a URDF robot).
    """

    urdf_xml: str
    source: str
    joints: tuple[str, ...]
    locked: tuple[tuple[str, float], ...]
    home: tuple[float, ...]
    package_dirs: tuple[str, ...] = ()
    armature: tuple[float, ...] = ()
    mjcf_xml: str = ""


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
        mjcf_xml: The MuJoCo MJCF text of a robot read from MJCF (what ``pidga verify`` runs
            in MuJoCo), else empty.

    The armature (rotor inertia reflected through the gearbox) of each controlled joint is
    ``model.armature`` (:attr:`armature`): Pinocchio's CRBA, ABA and RNEA include it, so
    :meth:`mass_matrix` and every simulation do.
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
    mjcf_xml: str = field(default="", repr=False)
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
    def armature(self) -> np.ndarray:
        """Armature of each controlled joint ``(n,)`` [kg*m^2 or kg] (a copy)."""
        return np.array(self.model.armature, dtype=float)

    def joint_inertia(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Effective inertia of each joint with the others locked, ``M_jj(q)`` ``(n,)``
        [kg*m^2 or kg]: the link inertia the joint drives plus its armature (the diagonal of
        :meth:`mass_matrix`; the one helper every gain, bound and step rule uses)."""
        return np.diag(self.mass_matrix(q)).copy()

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
            armature=tuple(float(x) for x in self.model.armature) if np.any(self.model.armature) else (),
            mjcf_xml=self.mjcf_xml,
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
        """Joint-space inertia matrix M(q) ``(n, n)`` [kg*m^2], armature included, at one configuration."""
        data = scratch_data(self.model)
        m = pin.crba(self.model, data, self.to_pin_q(np.asarray(q, dtype=float)))
        return np.triu(m) + np.triu(m, 1).T

    def inverse_mass_matrix(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Inverse joint-space inertia M(q)^-1 ``(n, n)`` at one configuration."""
        data = scratch_data(self.model)
        m = pin.computeMinverse(self.model, data, self.to_pin_q(np.asarray(q, dtype=float)))
        return np.triu(m) + np.triu(m, 1).T

    def gravity(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Gravity torque G(q) ``(n,)`` [N*m or N]: what holds the robot still at ``q``."""
        data = scratch_data(self.model)
        return np.array(pin.computeGeneralizedGravity(self.model, data, self.to_pin_q(np.asarray(q, dtype=float))))

    def nonlinear_effects(self, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray) -> np.ndarray:
        """Coriolis, centrifugal and gravity torques C(q, v) v + G(q) ``(n,)``."""
        data = scratch_data(self.model)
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
