"""Checks and repairs of a built Pinocchio model, before pidga reduces and simulates it."""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from typing import Any

import numpy as np
import pinocchio as pin

from pidga.exceptions import JointError, RobotError

#: How many models' scratch data each thread keeps (:func:`scratch_data`).
SCRATCH_MODELS = 4
_SCRATCH = threading.local()


def scratch_data(model: pin.Model) -> pin.Data:
    """A ``pin.Data`` of ``model`` kept for this thread, for helpers that evaluate one pose
    and copy out what they read. ``createData`` costs far more than the algorithm on a large
    model (tiago_dual, 101 joints: ~40 ms against ~0.4 ms for a CRBA), and bounds and checks
    evaluate hundreds of poses. The cache holds the model itself, so an ``id`` is never reused
    while its entry lives; the least recently used of :data:`SCRATCH_MODELS` is dropped."""
    cache = getattr(_SCRATCH, "cache", None)
    if cache is None:
        cache = _SCRATCH.cache = OrderedDict()
    hit = cache.get(id(model))
    if hit is not None and hit[0] is model:
        cache.move_to_end(id(model))
        return hit[1]
    data = model.createData()
    cache[id(model)] = (model, data)
    while len(cache) > SCRATCH_MODELS:
        cache.popitem(last=False)
    return data


def distinct_frame_names(model: pin.Model) -> pin.Model:
    """``model``, or a copy in which each link frame that shares its name with a joint
    (``gripper`` in example-robot-data's SO-100) is called ``<name>_link``: Pinocchio's model
    reduction looks frames up by name and refuses the clash. The full model (which the viewer
    loads geometry into, by link name) keeps its names."""
    joints = set(model.names)
    clashes = [i for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY and f.name in joints]
    if not clashes:
        return model
    model = model.copy()
    taken = {f.name for f in model.frames}
    for i in clashes:
        frame = model.frames[i]
        new = frame.name + "_link"
        while new in taken:
            new += "_"
        taken.add(new)
        frame.name = new
        model.frames[i] = frame
    return model


#: A joint the URDF gives no effort limit is bounded at the torque that gives its own inertia
#: this acceleration [rad/s^2 or m/s^2] (the default gains' w^2 x 0.5 rad, w = 10 rad/s) ...
DEFAULT_EFFORT_ACCELERATION = 50.0
#: ... plus this many times the largest gravity torque it holds over its workspace
#: (:data:`GRAVITY_SAMPLES` seeded poses within the joint limits, and home).
DEFAULT_EFFORT_GRAVITY = 2.0
GRAVITY_SAMPLES = 64


def configuration(
    model: pin.Model, q: np.ndarray, simple: list[tuple[int, int]], cont: list[tuple[int, int]]
) -> np.ndarray:
    """Pinocchio's configuration vector of joint coordinates ``q`` (cos, sin for continuous joints)."""
    q_pin = pin.neutral(model)
    for iq, iv in simple:
        q_pin[iq] = q[iv]
    for iq, iv in cont:
        q_pin[iq], q_pin[iq + 1] = math.cos(q[iv]), math.sin(q[iv])
    return q_pin


def default_effort(model: pin.Model, q_pin: np.ndarray) -> np.ndarray:
    """A torque bound per joint for joints without an URDF effort limit:
    ``M_jj(home) * DEFAULT_EFFORT_ACCELERATION + DEFAULT_EFFORT_GRAVITY * max |G_j|`` [N*m or N],
    the gravity maximum taken over home and :data:`GRAVITY_SAMPLES` seeded poses within the
    limits (unbounded joints: a full turn): enough to accelerate the joint's own inertia
    briskly and to hold gravity twice over anywhere, the range of a real arm's drive."""
    data = model.createData()
    inertia = np.diag(pin.crba(model, data, q_pin))  # Pinocchio's CRBA holds the armature
    gravity = np.abs(pin.computeGeneralizedGravity(model, data, q_pin))
    lo, hi = np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit)
    bounded = (np.abs(lo) < 1e6) & (np.abs(hi) < 1e6) & (hi > lo)  # else unset: a full turn
    lower, upper = np.where(bounded, lo, -math.pi), np.where(bounded, hi, math.pi)
    rng = np.random.default_rng(0)
    for _ in range(GRAVITY_SAMPLES):
        q = pin.normalize(model, rng.uniform(lower, upper))  # continuous joints: normalised (cos, sin)
        gravity = np.maximum(gravity, np.abs(pin.computeGeneralizedGravity(model, data, q)))
    return DEFAULT_EFFORT_ACCELERATION * inertia + DEFAULT_EFFORT_GRAVITY * gravity


def check_inertia(
    model: pin.Model,
    names: tuple[str, ...],
    q: np.ndarray,
    simple: list[tuple[int, int]],
    cont: list[tuple[int, int]],
    label: str,
) -> None:
    """Refuse a model whose mass matrix is singular: some joint would move nothing."""
    m = pin.crba(model, model.createData(), configuration(model, q, simple, cont))
    m = np.triu(m) + np.triu(m, 1).T  # the armature is in it (Pinocchio's CRBA adds it)
    diag = np.diag(m)
    scale = max(float(np.abs(diag).max()), 1e-300)
    for j, name in enumerate(names):
        if not diag[j] > 1e-12 * scale or not math.isfinite(diag[j]):
            raise JointError(
                name, f"moves no mass or inertia in {label} (M(q) is singular): check the links it carries"
            )
    eig = np.linalg.eigvalsh(m)
    if not eig.min() > 1e-12 * eig.max():
        raise RobotError(label, f"the joint-space inertia matrix is singular (eigenvalues {eig.round(12).tolist()})")


def into_limits(value: float, joint: Any) -> float:
    """A posture value moved into the joint's limits: by a whole turn if that fits, else clipped."""
    lo, hi = joint.lower, joint.upper
    if lo <= value <= hi:
        return value
    if joint.type != "prismatic":
        for turn in (2 * math.pi, -2 * math.pi):
            if lo <= value + turn <= hi:
                return value + turn
    return min(max(value, lo), hi)


def default_home(joint: Any) -> float:
    """Zero, or the middle of the range when zero is outside the joint's limits."""
    if joint is None:
        return 0.0
    lo, hi = joint.lower, joint.upper
    if lo <= 0.0 <= hi:
        return 0.0
    return 0.5 * (lo + hi)
