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
    that link's frame, principal moments ``inertia`` [kg*m^2] about it (0: a point mass, made
    a tiny solid so every inertia check passes)."""
    if frame not in {link.get("name") for link in root.findall("link")}:
        raise ConfigError("payload_frame", f"'{frame}' is not a link of {robot}")
    ix, iy, iz = (float(x) for x in inertia)
    small = 1e-6 * float(mass)
    body = ET.SubElement(root, "link", name=PAYLOAD_LINK)
    inertial = ET.SubElement(body, "inertial")
    ET.SubElement(inertial, "mass", value=repr(float(mass)))
    moments = {k: repr(float(x + small)) for k, x in (("ixx", ix), ("iyy", iy), ("izz", iz))}
    ET.SubElement(inertial, "inertia", {"ixy": "0", "ixz": "0", "iyz": "0", **moments})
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
