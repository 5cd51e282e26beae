"""A stand-in real robot: the arm pidga is given, as it may really be, run in MuJoCo.

A user's robot differs from its URDF: its joints carry a rotor inertia (armature), viscous
damping and dry friction the URDF does not list, and it holds a payload. :class:`StandIn` is
such a difference; :func:`standin_robot` the robot it makes (the URDF edited, the armature
set), which :func:`pidga.deploy.mujoco_run.run_mujoco` runs in MuJoCo, where the dry friction is
MuJoCo's own ``frictionloss`` constraint, not pidga's smoothed model. :func:`record` drives it
along a trajectory under a PID at the control rate and logs it as a robot logs itself: positions
quantized by an encoder, efforts with noise (:class:`pidga.ident.log.JointLog`). What pidga is
told is only the URDF; what it should find is the :class:`StandIn`.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from pidga.control.controller import Gains, PIDConfig
from pidga.exceptions import PidgaError
from pidga.ident.log import JointLog
from pidga.model.robot import Robot, RobotSpec, load_robot
from pidga.model.urdf_edit import add_payload, child_link, set_joint_dynamics
from pidga.sim.config import SimConfig
from pidga.sim.reference import Sampled
from pidga.sim.task import Task


@dataclass(frozen=True)
class StandIn:
    """How the stand-in differs from the URDF (per joint arrays in the robot's joint order).

    Attributes:
        armature: Rotor inertia [kg*m^2] per joint.
        damping: Viscous friction [N*m*s/rad] per joint (replacing the URDF's).
        friction: Dry friction [N*m] per joint (MuJoCo's frictionloss; replacing the URDF's).
        payload: Mass [kg] fixed to ``payload_frame`` (default the last controlled link) at
            ``payload_com`` [m] in its axes, with principal moments ``payload_inertia``
            [kg*m^2] about its centre (a tool; zeros: a point mass).
        mass_scale: Factor on every link's mass and rotational inertia (the URDF's are off).
        removed: Links taken off the arm with everything beyond them (a tool or hand the URDF
            has and the robot does not: ``("panda_hand",)``).
    """

    armature: tuple[float, ...]
    damping: tuple[float, ...]
    friction: tuple[float, ...]
    payload: float = 0.0
    payload_com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    payload_frame: str | None = None
    payload_inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mass_scale: float = 1.0
    removed: tuple[str, ...] = ()


def _remove_subtree(root: ET.Element, link: str) -> set[str]:
    """Take ``link``, the joint that carries it and everything beyond off the URDF tree; the
    names of the joints removed."""
    joints = {}
    for j in root.findall("joint"):
        child = j.find("child")
        joints[child.get("link", "") if child is not None else ""] = j
    gone: set[str] = set()
    todo = [link]
    while todo:
        name = todo.pop()
        for el in root.findall("link"):
            if el.get("name") == name:
                root.remove(el)
        joint = joints.get(name)
        if joint is not None and joint in list(root):
            root.remove(joint)
            gone.add(joint.get("name", ""))
        for j in list(root.findall("joint")):
            parent = j.find("parent")
            if parent is not None and parent.get("link") == name:
                child = j.find("child")
                todo.append(child.get("link", "") if child is not None else "")
    return gone


def standin_robot(robot: Robot, truth: StandIn) -> Robot:
    """``robot`` as the stand-in really is (see the module docstring)."""
    root = ET.fromstring(robot.urdf_xml)
    names = robot.joint_names
    set_joint_dynamics(
        root, dict(zip(names, truth.damping, strict=True)), dict(zip(names, truth.friction, strict=True))
    )
    if truth.mass_scale != 1.0:
        for inertial in root.iter("inertial"):
            for el in inertial:
                for key in ("value", "ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
                    if el.tag in ("mass", "inertia") and el.get(key) is not None:
                        el.set(key, repr(float(el.get(key, "0")) * truth.mass_scale))
    if truth.payload > 0:
        frame = truth.payload_frame or child_link(root, names[-1])
        add_payload(root, frame, truth.payload, truth.payload_com, truth.payload_inertia, robot=robot.name)
    gone: set[str] = set()
    for link in truth.removed:
        gone |= _remove_subtree(root, link)
    spec = robot.spec()
    locked = tuple((name, value) for name, value in spec.locked if name not in gone)
    xml = ET.tostring(root, encoding="unicode")
    return load_robot(RobotSpec(xml, f"{robot.source} (stand-in)", spec.joints, locked, spec.home,
                                spec.package_dirs, tuple(float(a) for a in truth.armature)))  # fmt: skip


def record(
    standin: Robot,
    t: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    gains: Gains,
    dt: float = 1e-3,
    encoder_counts: float = 2**20,
    effort_noise: float = 0.01,
    seed: int = 0,
) -> JointLog:
    """Drive ``standin`` along ``(t, q, v)`` in MuJoCo under ``gains`` (pidga's PID, the
    paper's law, at every step of ``dt``) and log it: positions
    rounded to ``encoder_counts`` per turn, efforts (the commanded torque) with Gaussian noise
    of ``effort_noise`` times each joint's effort spread."""
    from pidga.deploy.mujoco_run import run_mujoco

    task = Task(q[0].copy(), Sampled(t, q, v), float(t[-1]))
    result, _, _ = run_mujoco(standin, gains, task, PIDConfig(), SimConfig(dt=dt))
    if bool(result.diverged[0]) or result.q is None or result.tau is None:
        raise PidgaError("the stand-in diverged under the given gains")
    rng = np.random.default_rng(seed)
    tick = 2 * math.pi / encoder_counts if encoder_counts else 0.0
    q = np.asarray(result.q[0], dtype=float)
    q_meas = np.round(q / tick) * tick if tick else q.copy()
    tau = np.asarray(result.tau[0], dtype=float)
    tau_meas = tau + rng.normal(0.0, 1.0, tau.shape) * effort_noise * tau.std(axis=0)
    return JointLog(result.t, q_meas, tau_meas, None, standin.joint_names, f"stand-in of {standin.source}")
