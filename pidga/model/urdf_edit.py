"""Edits of a URDF's XML tree that model the real arm: a payload fixed to a link, and the
joints' damping and friction (what robust scenarios vary and what identification measures)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence

from pidga.exceptions import ConfigError

#: The name of the link a payload becomes in an edited URDF.
PAYLOAD_LINK = "pidga_payload"


def add_payload(
    root: ET.Element,
    frame: str,
    mass: float,
    com: Sequence[float] = (0.0, 0.0, 0.0),
    inertia: Sequence[float] = (0.0, 0.0, 0.0),
    robot: str = "the robot",
) -> None:
    """Fix a payload of ``mass`` [kg] to link ``frame``: its centre of mass at ``com`` [m] in
    that link's frame, its inertia about it [kg*m^2] in the link's axes: principal moments
    ``(ixx, iyy, izz)`` or a full 3x3 tensor (0: a point mass, made a tiny solid so every
    inertia check passes)."""
    import numpy as np

    if frame not in {link.get("name") for link in root.findall("link")}:
        raise ConfigError("payload_frame", f"'{frame}' is not a link of {robot}")
    tensor = np.asarray(inertia, dtype=float)
    tensor = np.diag(tensor) if tensor.shape == (3,) else tensor.reshape(3, 3)
    tensor = tensor + 1e-6 * float(mass) * np.eye(3)
    body = ET.SubElement(root, "link", name=PAYLOAD_LINK)
    inertial = ET.SubElement(body, "inertial")
    ET.SubElement(inertial, "mass", value=repr(float(mass)))
    keys = (("ixx", 0, 0), ("ixy", 0, 1), ("ixz", 0, 2), ("iyy", 1, 1), ("iyz", 1, 2), ("izz", 2, 2))
    ET.SubElement(inertial, "inertia", {k: repr(float(tensor[a, b])) for k, a, b in keys})
    joint = ET.SubElement(root, "joint", name=f"{PAYLOAD_LINK}_joint", type="fixed")
    ET.SubElement(joint, "parent", link=frame)
    ET.SubElement(joint, "child", link=PAYLOAD_LINK)
    ET.SubElement(joint, "origin", xyz=" ".join(repr(float(c)) for c in com), rpy="0 0 0")


def set_joint_dynamics(root: ET.Element, damping: Mapping[str, float], friction: Mapping[str, float]) -> None:
    """Write each named joint's ``<dynamics damping friction>`` (the others keep theirs)."""
    for joint in root.findall("joint"):
        name = joint.get("name", "")
        if name not in damping and name not in friction:
            continue
        dyn = joint.find("dynamics")
        if dyn is None:
            dyn = ET.SubElement(joint, "dynamics")
        if name in damping:
            dyn.set("damping", repr(float(damping[name])))
        if name in friction:
            dyn.set("friction", repr(float(friction[name])))


def child_link(root: ET.Element, joint_name: str) -> str:
    """The child link of joint ``joint_name``."""
    for joint in root.findall("joint"):
        if joint.get("name") == joint_name:
            child = joint.find("child")
            if child is not None and child.get("link"):
                return str(child.get("link"))
    raise ConfigError("payload_frame", f"cannot find the link after joint '{joint_name}'")


def remove_mass(root: ET.Element, frame: str, mass: float, com: Sequence[float], robot: str = "the robot") -> None:
    """Take a point ``mass`` [kg] at ``com`` [m] (in link ``frame``'s axes) off the rigid body of
    that link and the links fixed to it (a tool or hand the URDF has and the arm does not): their
    inertials are merged onto ``frame`` and what is left written there, refused when it is not a
    physical body (positive mass, positive moments that satisfy the triangle inequality)."""
    import numpy as np
    import pinocchio as pin

    links = {el.get("name"): el for el in root.findall("link")}
    if frame not in links:
        raise ConfigError("payload_frame", f"'{frame}' is not a link of {robot}")

    def pose(el: ET.Element | None) -> pin.SE3:
        xyz = [float(x) for x in (el.get("xyz", "0 0 0") if el is not None else "0 0 0").split()]
        rpy = [float(x) for x in (el.get("rpy", "0 0 0") if el is not None else "0 0 0").split()]
        return pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz))

    def own(el: ET.Element) -> pin.Inertia:
        inertial = el.find("inertial")
        if inertial is None or inertial.find("mass") is None:
            return pin.Inertia.Zero()
        t = inertial.find("inertia")
        i = {k: float(t.get(k, "0")) if t is not None else 0.0 for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        local = np.array(
            [[i["ixx"], i["ixy"], i["ixz"]], [i["ixy"], i["iyy"], i["iyz"]], [i["ixz"], i["iyz"], i["izz"]]]
        )
        mass_el = inertial.find("mass")
        assert mass_el is not None
        return pose(inertial.find("origin")).act(pin.Inertia(float(mass_el.get("value", "0")), np.zeros(3), local))

    # The rigid body the mass comes off: the link and every link fixed to it, merged onto it.
    body, todo = own(links[frame]), [(frame, pin.SE3.Identity())]
    while todo:
        parent, placement = todo.pop()
        for joint in root.findall("joint"):
            p_el, c_el = joint.find("parent"), joint.find("child")
            if joint.get("type") != "fixed" or p_el is None or c_el is None or p_el.get("link") != parent:
                continue
            child = str(c_el.get("link"))
            where = placement * pose(joint.find("origin"))
            body += where.act(own(links[child]))
            for old in links[child].findall("inertial"):
                links[child].remove(old)
            todo.append((child, where))
    taken = pin.Inertia(-abs(float(mass)), np.asarray(com, dtype=float), np.zeros((3, 3)))
    left = body + taken
    moments = np.linalg.eigvalsh(left.inertia)
    a, b, c = sorted(moments)
    if left.mass <= 0 or a <= 0 or a + b < c:
        raise ConfigError(
            "payload", f"{robot}: taking {abs(mass):.3g} kg off '{frame}' leaves no physical body "
            f"(mass {left.mass:.3g} kg, moments {a:.3g}, {b:.3g}, {c:.3g})",
        )  # fmt: skip
    for old in links[frame].findall("inertial"):
        links[frame].remove(old)
    inertial = ET.SubElement(links[frame], "inertial")
    ET.SubElement(inertial, "origin", xyz=" ".join(repr(float(x)) for x in left.lever), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=repr(float(left.mass)))
    tensor = ET.SubElement(inertial, "inertia")
    m = left.inertia
    for key, value in (("ixx", m[0, 0]), ("ixy", m[0, 1]), ("ixz", m[0, 2]), ("iyy", m[1, 1]), ("iyz", m[1, 2]),
                       ("izz", m[2, 2])):  # fmt: skip
        tensor.set(key, repr(float(value)))
