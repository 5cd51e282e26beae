"""Checks and repairs of a built Pinocchio model, before pidga reduces and simulates it."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .exceptions import JointError, RobotError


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


def check_inertia(
    model: pin.Model,
    names: tuple[str, ...],
    q: np.ndarray,
    simple: list[tuple[int, int]],
    cont: list[tuple[int, int]],
    label: str,
) -> None:
    """Refuse a model whose mass matrix is singular: some joint would move nothing."""
    q_pin = pin.neutral(model)
    for iq, iv in simple:
        q_pin[iq] = q[iv]
    for iq, iv in cont:
        q_pin[iq], q_pin[iq + 1] = math.cos(q[iv]), math.sin(q[iv])
    m = pin.crba(model, model.createData(), q_pin)
    m = np.triu(m) + np.triu(m, 1).T + np.diag(np.asarray(model.armature))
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
