"""Reading, checking and editing URDF text with yourdfpy.

Pinocchio's URDF parser accepts several descriptions that make no physical sense (a negative
mass, a zero joint axis; a ``nan`` mass silently becomes 0), so pidga checks each URDF itself
before building a model from it. Edits (for example scaling a link's mass to test robustness)
go through yourdfpy and come back as URDF text.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pidga.exceptions import RobotError

if TYPE_CHECKING:
    import yourdfpy

#: URDF joint types pidga knows; ``fixed`` joints are welded, ``floating`` and ``planar`` are
#: accepted in a file but can only be locked, never controlled.
JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
#: Joint types a per-joint PID can drive.
CONTROLLABLE_TYPES = ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class UrdfJoint:
    """What pidga reads from one URDF ``<joint>``.

    Attributes:
        name: Joint name.
        type: URDF joint type.
        lower: Lower position limit [rad or m]; ``-inf`` when the URDF gives none.
        upper: Upper position limit [rad or m]; ``+inf`` when the URDF gives none.
        effort: Effort limit [N*m or N]; ``inf`` when absent or not positive.
        velocity: Velocity limit [rad/s or m/s]; ``inf`` when absent or not positive.
        damping: Viscous friction coefficient [N*m*s/rad or N*s/m] from ``<dynamics>``.
        friction: Coulomb friction torque [N*m or N] from ``<dynamics>``.
    """

    name: str
    type: str
    lower: float
    upper: float
    effort: float
    velocity: float
    damping: float
    friction: float


def _quiet_load(stream: io.BytesIO) -> yourdfpy.URDF:
    import yourdfpy

    # yourdfpy prints parser fallbacks ("Comment too big found ...") to stdout and stderr; keep
    # a library's output clean.
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        return yourdfpy.URDF.load(
            stream,
            load_meshes=False,
            build_scene_graph=False,
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )


def read_urdf_file(path: str | os.PathLike[str]) -> str:
    """Return the text of a URDF file, or raise :class:`RobotError` naming the file."""
    p = Path(path)
    label = str(p)
    if not p.exists():
        raise RobotError(label, "no such file")
    if p.is_dir():
        raise RobotError(label, "is a directory, not a URDF file")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise RobotError(label, f"cannot be read ({exc.strerror})") from None
    if not data.strip():
        raise RobotError(label, "is empty")
    if b"\x00" in data:
        raise RobotError(label, "is a binary file, not URDF text")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise RobotError(label, "is a binary file (not UTF-8 text), not a URDF") from None


def parse_urdf(xml: str, source: str = "<urdf string>") -> yourdfpy.URDF:
    """Parse URDF text with yourdfpy after checking it is well-formed XML with a ``<robot>``."""
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise RobotError(source, f"is not valid XML ({exc})") from None
    if root.tag != "robot":
        raise RobotError(source, f"is XML but not a URDF (root element <{root.tag}>, expected <robot>)")
    _check_xml_numbers(root, source)
    _check_structure(root, source)
    try:
        urdf = _quiet_load(io.BytesIO(xml.encode("utf-8")))
    except Exception as exc:  # yourdfpy raises bare KeyError/ValueError/TypeError
        raise RobotError(source, f"is not a valid URDF ({type(exc).__name__}: {exc})") from None
    if len(urdf.robot.links) != len(root.findall("link")):
        raise RobotError(
            source,
            f"has {len(root.findall('link'))} <link> elements but the URDF reader saw {len(urdf.robot.links)} "
            "(its XML parser stops at a text or comment over 10 MB)",
        )
    return urdf


#: Longest chain of links accepted (Pinocchio's URDF reader recurses once per link and
#: crashes on chains of several thousand).
MAX_CHAIN_DEPTH = 1000


def _check_structure(root: ET.Element, source: str) -> None:
    """The tree URDF requires, checked on the XML: unique names, one root link, one parent per
    link, a ``<limit>`` on every revolute and prismatic joint, and a bounded depth."""
    links = [link.get("name", "") for link in root.findall("link")]
    if not links:
        raise RobotError(source, "has no <link>")
    for kind, names in (("link", links), ("joint", [j.get("name", "") for j in root.findall("joint")])):
        seen: set[str] = set()
        for name in names:
            if name in seen:
                raise RobotError(source, f"has two <{kind}> elements named '{name}'")
            seen.add(name)
    parent_of: dict[str, str] = {}
    for joint in root.findall("joint"):
        name, kind = joint.get("name", ""), joint.get("type", "")
        parent, child = joint.find("parent"), joint.find("child")
        p = parent.get("link", "") if parent is not None else ""
        c = child.get("link", "") if child is not None else ""
        if c in parent_of:
            raise RobotError(source, f"link '{c}' is the child of two joints (its parents: '{parent_of[c]}', '{p}')")
        parent_of[c] = p
        if kind in ("revolute", "prismatic") and joint.find("limit") is None:
            raise RobotError(source, f"joint '{name}' ({kind}) has no <limit> (URDF requires one for {kind} joints)")
    roots = [link for link in links if link not in parent_of]
    if len(roots) > 1:
        shown = ", ".join(f"'{r}'" for r in roots[:5]) + (" ..." if len(roots) > 5 else "")
        raise RobotError(source, f"has {len(roots)} root links ({shown}); a URDF is one tree with one root")
    for link in links:
        depth, at = 0, link
        while at in parent_of:
            at, depth = parent_of[at], depth + 1
            if depth > MAX_CHAIN_DEPTH:
                raise RobotError(
                    source, f"has a chain deeper than {MAX_CHAIN_DEPTH} links (at link '{link}'), or a loop"
                )


def _check_xml_numbers(root: ET.Element, source: str) -> None:
    """Reject non-numeric values where URDF wants numbers, naming the element."""
    numeric = {
        "mass": ("value",),
        "inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"),
        "limit": ("lower", "upper", "effort", "velocity"),
        "dynamics": ("damping", "friction"),
    }
    for kind, attrs in numeric.items():
        for element in root.iter(kind):
            for attr in attrs:
                text = element.get(attr)
                if text is None:
                    continue
                try:
                    float(text)
                except ValueError:
                    raise RobotError(source, f'<{kind} {attr}="{text}"> is not a number') from None
    for kind, attr, default in (("axis", "xyz", "1 0 0"), ("origin", "xyz", "0 0 0"), ("origin", "rpy", "0 0 0")):
        for element in root.iter(kind):
            text = element.get(attr, default)
            try:
                values = [float(x) for x in text.split()]
            except ValueError:
                values = []
            if len(values) != 3 or not all(math.isfinite(v) for v in values):
                raise RobotError(source, f'<{kind} {attr}="{text}"> must be three finite numbers')


def _largest_moment(link: Any) -> float:
    inertia = None if link.inertial is None else link.inertial.inertia
    if inertia is None:
        return 0.0
    values = np.abs(np.asarray(inertia, dtype=float))
    return float(values.max()) if np.all(np.isfinite(values)) else 0.0


def check_urdf(urdf: yourdfpy.URDF, source: str = "<urdf string>") -> None:
    """Check a parsed URDF for what would make a wrong or singular model.

    Raises :class:`RobotError` naming the joint or link for: a joint whose parent or child link
    does not exist, an unknown joint type, a zero joint axis, a non-finite or negative mass, a
    non-finite inertia or one that is not positive semi-definite, non-finite limits, and a robot
    with no movable joint.
    """
    robot = urdf.robot
    links = {link.name for link in robot.links}
    if not links:
        raise RobotError(source, "has no <link>")
    for joint in robot.joints:
        if joint.type not in JOINT_TYPES:
            raise RobotError(
                source, f"joint '{joint.name}' has unknown type '{joint.type}' (valid: {', '.join(JOINT_TYPES)})"
            )
        for role, link in (("parent", joint.parent), ("child", joint.child)):
            if link not in links:
                raise RobotError(source, f"joint '{joint.name}' names {role} link '{link}', which does not exist")
        if joint.type in CONTROLLABLE_TYPES:
            axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), dtype=float)
            if not np.all(np.isfinite(axis)) or np.linalg.norm(axis) < 1e-9:
                raise RobotError(source, f"joint '{joint.name}' has a zero or non-finite axis {axis.tolist()}")
        if joint.limit is not None:
            for field in ("lower", "upper", "effort", "velocity"):
                value = getattr(joint.limit, field)
                if value is not None and not math.isfinite(float(value)):
                    raise RobotError(source, f"joint '{joint.name}' has a non-finite limit {field}={value}")
            lo, hi = joint.limit.lower, joint.limit.upper
            if joint.type in ("revolute", "prismatic") and lo is not None and hi is not None and lo > hi:
                raise RobotError(source, f"joint '{joint.name}' has limit lower={lo} > upper={hi}")
    # Numerical noise is judged against the robot's inertia scale (its largest principal moment),
    # not the link's own: a -3.5e-8 kg*m^2 eigenvalue on a sensor link of a mobile manipulator is
    # the URDF's rounding, a real violation on a link that matters is not.
    noise = 1e-7 * max([_largest_moment(link) for link in robot.links] + [0.0])
    for link in robot.links:
        inertial = link.inertial
        if inertial is None:
            continue
        mass = inertial.mass
        if mass is not None:
            if not math.isfinite(float(mass)):
                raise RobotError(source, f"link '{link.name}' has a non-finite mass ({mass})")
            if float(mass) < 0:
                raise RobotError(source, f"link '{link.name}' has a negative mass ({mass} kg)")
        if inertial.inertia is not None:
            inertia = np.asarray(inertial.inertia, dtype=float)
            if not np.all(np.isfinite(inertia)):
                raise RobotError(source, f"link '{link.name}' has a non-finite inertia")
            eig = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
            if eig.min() < -1e-12 * max(1.0, abs(eig).max()) - noise:
                raise RobotError(
                    source,
                    f"link '{link.name}' has an inertia that is not positive semi-definite "
                    f"(eigenvalues {np.round(eig, 9).tolist()})",
                )
            # A rigid body's principal moments obey the triangle inequality (each is at most
            # the sum of the other two), with equality only for a flat body.
            if eig[2] > eig[0] + eig[1] + 1e-9 * eig[2] + 1e-12 + 3 * noise:
                raise RobotError(
                    source,
                    f"link '{link.name}' has a physically impossible inertia: principal moment {eig[2]:.6g} "
                    f"exceeds the sum of the other two ({eig[0]:.6g} + {eig[1]:.6g})",
                )
    if not any(joint.type in CONTROLLABLE_TYPES for joint in robot.joints):
        raise RobotError(source, "has no movable joint (revolute, continuous or prismatic)")


def _number(value: Any, default: float) -> float:
    if value is None:
        return default
    return float(value)  # yourdfpy keeps <dynamics> values as strings


def joint_table(urdf: yourdfpy.URDF) -> dict[str, UrdfJoint]:
    """Read limits and friction of every joint, keyed by name."""
    table: dict[str, UrdfJoint] = {}
    for joint in urdf.robot.joints:
        limit = joint.limit
        lower = -math.inf
        upper = math.inf
        effort = math.inf
        velocity = math.inf
        if limit is not None:
            if joint.type != "continuous":
                lower = _number(limit.lower, -math.inf)
                upper = _number(limit.upper, math.inf)
                if joint.type in ("revolute", "prismatic") and lower == 0.0 and upper == 0.0:
                    # URDF's default lower=upper=0 means "no limits given" in practice.
                    lower, upper = -math.inf, math.inf
            effort = _number(limit.effort, math.inf)
            velocity = _number(limit.velocity, math.inf)
        # An effort or velocity limit of 0 would forbid all motion; URDFs that give 0 mean "unset".
        effort = effort if effort > 0 else math.inf
        velocity = velocity if velocity > 0 else math.inf
        dynamics = joint.dynamics
        damping = _number(getattr(dynamics, "damping", None), 0.0)
        friction = _number(getattr(dynamics, "friction", None), 0.0)
        table[joint.name] = UrdfJoint(joint.name, joint.type, lower, upper, effort, velocity, damping, friction)
    return table


def scale_link_mass(xml: str, link: str, factor: float, source: str = "<urdf string>") -> str:
    """Return URDF text with one link's mass and rotational inertia multiplied by ``factor``.

    Args:
        xml: URDF text.
        link: Name of the link to change.
        factor: Positive scale factor [-].
        source: Label used in error messages.
    """
    if not (math.isfinite(factor) and factor > 0):
        raise RobotError(source, f"mass scale factor must be a positive number, got {factor}")
    urdf = parse_urdf(xml, source)
    for item in urdf.robot.links:
        if item.name == link:
            if item.inertial is None or item.inertial.mass is None:
                raise RobotError(source, f"link '{link}' has no <inertial> mass to scale")
            item.inertial.mass = float(item.inertial.mass) * factor
            if item.inertial.inertia is not None:
                item.inertial.inertia = np.asarray(item.inertial.inertia, dtype=float) * factor
            out = urdf.write_xml_string()
            return out.decode("utf-8") if isinstance(out, bytes) else str(out)
    names = ", ".join(item.name for item in urdf.robot.links)
    raise RobotError(source, f"no link named '{link}' (links: {names})")


@contextlib.contextmanager
def captured_stderr() -> Iterator[io.StringIO]:
    """Keep C++ libraries' messages (urdfdom prints to the process's stderr) off the terminal;
    what they wrote is in the yielded buffer afterwards."""
    import sys
    import tempfile

    buffer = io.StringIO()
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):
        yield buffer  # no real stderr (e.g. captured by a test runner): nothing to redirect
        return
    sys.stderr.flush()
    saved = os.dup(fd)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), fd)
        try:
            yield buffer
        finally:
            os.dup2(saved, fd)
            os.close(saved)
            tmp.seek(0)
            buffer.write(tmp.read().decode("utf-8", errors="replace"))


def root_link(urdf_xml: str) -> str:
    """The URDF's root link: the one no joint has as its child (``""`` when there is not one)."""
    try:
        root = ET.fromstring(urdf_xml)
    except ET.ParseError:
        return ""
    children = {c.get("link") for j in root.iter("joint") for c in j.findall("child")}
    links = [link.get("name", "") for link in root.iter("link") if link.get("name") not in children]
    return links[0] if len(links) == 1 else ""


def couplers(urdf_xml: str) -> int:
    """How many joints of the URDF follow another (``<mimic>``): each is a coupler constraint
    in a Drake plant parsed from it."""
    try:
        root = ET.fromstring(urdf_xml)
    except ET.ParseError:
        return 0
    return sum(1 for j in root.iter("joint") if j.find("mimic") is not None)


def collada_visuals(xml: str) -> bool:
    """The URDF draws a link with a COLLADA (``.dae``) mesh (which Meshcat shows without the
    colours pidga gives it), read from the text: loading the visual meshes only to look at
    their names cost two thirds of a UR5 replay's time."""
    try:
        root = ET.fromstring(xml)
    except ET.ParseError:
        return False
    meshes = root.iterfind("link/visual/geometry/mesh")
    return any(str(m.get("filename", "")).strip().lower().endswith(".dae") for m in meshes)
