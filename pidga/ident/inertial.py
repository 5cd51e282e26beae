"""The links' masses from a log, kept physical (``--params ...,inertial``).

Each body's ten inertial parameters ``pi_b = (m, m c, I_origin)`` enter the joint efforts
linearly through Pinocchio's joint torque regressor ``Y(q, v, a)``
(``computeJointTorqueRegressor``). pidga fits one factor ``s_b >= 0`` per body on all ten of
the URDF's (its mass and inertia scaled, its centre of mass kept: what a CAD model that is
uniformly off gets wrong, and what robust scenarios vary as ``mass_scale``): the column of
``s_b - 1`` is the effort the URDF's body makes, ``Y_b pi_b``. A scaled real body is a real
body, so the result is physically consistent by construction.

A body whose effort the joint terms already explain is kept at the URDF (factor 1, said): the
first joint's body about a vertical axis acts only through its ``Izz``, which is the same column
as that joint's armature (what the controller feels is their sum, and the armature holds it).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

#: A body's column is kept when what the joint terms leave of it is at least this fraction.
DISTINCT = 1e-2


@dataclass(frozen=True)
class InertialFit:
    """The identified body factors.

    Attributes:
        bodies: The controlled joint moving each body (the robot's joints, in order).
        scale: Factor on each body's mass and inertia ``(nb,)`` (1: kept at the URDF).
        std: Its standard error (0 where kept).
        kept: Bodies held at the URDF because the log cannot tell them from the joint terms.
    """

    bodies: tuple[str, ...]
    scale: np.ndarray
    std: np.ndarray
    kept: tuple[str, ...]


def regressor(model: pin.Model, data: pin.Data, robot, qf: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Pinocchio's joint torque regressor at every sample ``(K, n, 10 nb)``."""
    return np.array(
        [
            np.asarray(pin.computeJointTorqueRegressor(model, data, robot.to_pin_q(qf[k]), v[k], a[k])).reshape(
                model.nv, -1
            )
            for k in range(qf.shape[0])
        ]
    )


def body_columns(model: pin.Model, y: np.ndarray, others: np.ndarray, names: tuple[str, ...]):  # type: ignore[no-untyped-def]
    """``(columns (K, n, r), fitted (r,) body indices, kept names)``: each body's effort
    ``Y_b pi_b``, the bodies the ``others`` columns ``(K, n, p)`` already explain left out."""
    params = np.array([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])
    k, n, _ = y.shape
    cols = np.stack([y[:, :, 10 * b : 10 * b + 10] @ params[b] for b in range(params.shape[0])], axis=2)
    flat = cols.reshape(k * n, -1)
    rest = flat
    if others.size:
        x = others.reshape(k * n, -1)
        rest = flat - x @ np.linalg.lstsq(x, flat, rcond=None)[0]
    norm = np.linalg.norm(flat, axis=0)
    distinct = np.linalg.norm(rest, axis=0) > DISTINCT * np.maximum(norm, 1e-300)
    fitted = np.flatnonzero(distinct & (norm > 0))
    kept = tuple(names[b] for b in range(params.shape[0]) if b not in set(fitted.tolist()))
    return cols[:, :, fitted], fitted, kept


def write_links(root: ET.Element, robot, fit: InertialFit) -> None:  # type: ignore[no-untyped-def]
    """Scale the mass and inertia of every URDF link that belongs to each body (the joint's
    child link and the links fixed or locked below it) by the body's factor."""
    factor = dict(zip(fit.bodies, fit.scale.tolist(), strict=True))
    parent_joint = {j.find("child").get("link"): j for j in root.findall("joint") if j.find("child") is not None}  # type: ignore[union-attr]
    for link in root.findall("link"):
        name, s = link.get("name"), None
        while name in parent_joint:
            joint = parent_joint[name]
            if joint.get("name") in factor:
                s = factor[str(joint.get("name"))]
                break
            parent = joint.find("parent")
            name = parent.get("link") if parent is not None else None
        if s is None or s == 1.0:
            continue
        for el in link.iter():
            for key in ("value", "ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
                if el.tag in ("mass", "inertia") and el.get(key) is not None:
                    el.set(key, repr(float(el.get(key, "0")) * s))
