"""The Drake export: a Python file that builds pydrake's ``PidController`` for a real plant.

Checked with the real ``drake`` package (``tests/deploy/test_drake.py``): on a
``MultibodyPlant`` of the paper's arm and of the UR5 the exported file's controller runs the
task, and its ISE equals pidga's under RK4. What the file does for the user's plant:

- **Actuators**: a URDF without ``<transmission>`` elements (the paper's arm) gives Drake no
  actuators, and a ``PidController`` built for none is a silent no-op; ``add_actuators(plant)``
  adds one per joint of ``JOINTS`` that lacks one (before ``Finalize()``), and
  ``make_pid_controller`` refuses a plant whose actuators do not cover ``JOINTS``.
- **The base**: ``weld_base(plant)`` welds the URDF's root link to the world (a fixed-base
  arm; without it the base falls).
- **Locked joints**: pidga tunes with the joints it does not control held (a gripper's fingers,
  at ``LOCKED``'s positions); ``weld_locked(plant)`` welds them there in the plant parsed from
  the user's own URDF, after removing the URDF's ``<mimic>`` couplers (Drake parses each as a
  constraint, which a continuous-time plant refuses to run: "Continuous time does not support
  constraints"), and ``make_pid_controller`` refuses a plant with a joint free that pidga
  neither controlled nor held, naming it.
- **Order**: the controller reads the plant's state through a state projection built from each
  actuator's joint, so the gains, the effort limits and the desired state follow the plant's
  actuator order whatever it is (``actuator_order``, ``desired_state``).
- **The law**: Drake's ``PidController`` is continuous-time, acts on the error and its
  derivative ``v_d - v``, and has no anti-windup: its integral keeps growing while the
  ``Saturation`` after it clips the torque. That is pidga's ``"paper"`` law with
  ``--no-anti-windup`` (or with no effort limit reached), without filter, measured derivative,
  gravity feed-forward or a control period; gains tuned otherwise are refused unless forced
  (:func:`differences`).
"""

from __future__ import annotations

import math

import numpy as np

from pidga.deploy.gainset import GainSet, header


def differences(source: GainSet) -> list[str]:
    """What Drake's ``PidController`` plus ``Saturation`` would run differently from the law
    ``source`` was tuned with (empty: the same)."""
    out = []
    if source.law != "paper":
        out.append(f"Drake runs pidga's 'paper' PID, the gains were tuned for law '{source.law}'")
    clipped = source.saturate and bool(np.isfinite(source.limits).any())
    if source.anti_windup and clipped:
        out.append("Drake's PidController has no anti-windup (tune with --no-anti-windup to simulate what it runs)")
    if not source.plain:
        out.append("Drake's PidController has no derivative filter, measured derivative or gravity feed-forward")
    if source.control_period is not None:
        period = source.control_period
        out.append(f"Drake's PidController is continuous-time, the gains were tuned at a {period:g} s period")
    return out


def snippet(source: GainSet) -> str:
    """The text of ``drake_pid.py`` for ``source``."""
    g = source.gains

    def vector(values: np.ndarray) -> str:
        return "np.array([" + ", ".join(repr(float(v)) for v in values) + "])"

    limits = ", ".join("math.inf" if not math.isfinite(x) else repr(float(x)) for x in source.limits)
    lines = ["# " + line for line in header(source, "drake", "")]
    lines += [
        "# The law: u = kp (q_d - q) + ki int(q_d - q) dt + kd (v_d - v) per joint, continuous in",
        "# time, clipped at EFFORT_LIMIT by a Saturation; no anti-windup (Drake has none).",
        "# Use: Parser(plant).AddModels(<the robot's URDF>); weld_base(plant); weld_locked(plant);",
        "#      add_actuators(plant); plant.Finalize();",
        "#      pid, saturation = make_pid_controller(plant); connect the plant's state to",
        "#      pid's estimated state, desired_state(plant, q_d, v_d) to its desired state, pid's",
        "#      control to saturation, saturation to the plant's actuation input.",
        "",
        "import math",
        "",
        "import numpy as np",
        "",
        f"JOINTS = {[str(n) for n in source.joint_names]!r}",
        f"BASE = {str(source.base)!r}",
        f"KP = {vector(g.kp[0])}",
        f"KI = {vector(g.ki[0])}",
        f"KD = {vector(g.kd[0])}",
        f"EFFORT_LIMIT = np.array([{limits}])",
        "# The armature [kg*m^2 or kg] the gains were tuned with (zeros: none).",
        f"ARMATURE = {vector(np.array(source.armature or [0.0] * len(source.joint_names)))}",
        "# The joints pidga held fixed while tuning, at these positions [rad or m], and how many",
        "# <mimic> joints the URDF has (each a coupler constraint in Drake).",
        f"LOCKED = {dict((str(k), float(v)) for k, v in source.locked)!r}",
        f"COUPLERS = {int(source.couplers)!r}",
        "",
        "",
        "def weld_base(plant, link=None):",
        '    """Weld the URDF\'s root link (``BASE``) to the world: a fixed-base arm (nothing to do',
        "    when the URDF's root is a link named world, which Drake takes as its world). Before",
        '    Finalize()."""',
        "    name = link or BASE",
        "    if not name:",
        '        raise ValueError("the root link is unknown: pass weld_base(plant, link=...)")',
        "    body = plant.GetBodyByName(name)",
        "    if body.index() != plant.world_body().index():  # a root link named world is Drake's world",
        "        plant.WeldFrames(plant.world_frame(), body.body_frame())",
        "",
        "",
        "def weld_locked(plant):",
        '    """Weld each joint of LOCKED at its position, as pidga held it while tuning, after removing',
        "    the URDF's <mimic> couplers (a continuous-time plant runs no constraints; a joint's actuator",
        '    goes with it). Before Finalize(); a joint already fixed is left as it is."""',
        "    from pydrake.common.eigen_geometry import AngleAxis",
        "    from pydrake.math import RigidTransform, RotationMatrix",
        "    from pydrake.multibody.tree import PrismaticJoint, RevoluteJoint, WeldJoint",
        "",
        "    constraints = list(plant.GetConstraintIds())",
        "    if len(constraints) > COUPLERS:",
        '        found = f"the plant has {len(constraints)} constraints"',
        '        raise ValueError(f"{found}, the URDF pidga tuned on {COUPLERS} <mimic> joints")',
        "    if LOCKED:",
        "        for constraint in constraints:",
        "            plant.RemoveConstraint(constraint)",
        "    for name, position in LOCKED.items():",
        "        joint = plant.GetJointByName(name)",
        "        if joint.num_velocities() == 0:",
        "            continue",
        "        if isinstance(joint, PrismaticJoint):",
        "            pose = RigidTransform(np.asarray(joint.translation_axis()) * position)",
        "        elif isinstance(joint, RevoluteJoint):",
        "            pose = RigidTransform(RotationMatrix(AngleAxis(position, np.asarray(joint.revolute_axis()))))",
        "        else:",
        '            raise ValueError(f"joint {name} is a {type(joint).__name__}: weld it at {position} by hand")',
        "        for index in list(plant.GetJointActuatorIndices()):",
        "            if plant.get_joint_actuator(index).joint().name() == name:",
        "                plant.RemoveJointActuator(plant.get_joint_actuator(index))",
        "        parent, child = joint.frame_on_parent(), joint.frame_on_child()",
        "        plant.RemoveJoint(joint)",
        "        plant.AddJoint(WeldJoint(name, parent, child, pose))",
        "",
        "",
        "def free_joints(plant):",
        '    """The plant\'s joints that move but have no pidga gains (pidga held or never had them)."""',
        "    out = []",
        "    for index in plant.GetJointIndices():",
        "        joint = plant.get_joint(index)",
        "        if joint.num_velocities() > 0 and joint.name() not in JOINTS:",
        "            out.append(joint.name())",
        "    return out",
        "",
        "",
        "def add_actuators(plant):",
        '    """An actuator for every joint of JOINTS that has none (a URDF without <transmission>),',
        "    limited at its EFFORT_LIMIT; each joint's ARMATURE (which a URDF cannot hold) as its",
        '    actuator\'s reflected inertia. Before Finalize()."""',
        "    have = {plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices()}",
        "    for name, limit in zip(JOINTS, EFFORT_LIMIT):",
        "        if name not in have:",
        "            plant.AddJointActuator(name, plant.GetJointByName(name), float(limit))",
        "    for index in plant.GetJointActuatorIndices():",
        "        actuator = plant.get_joint_actuator(index)",
        "        if actuator.joint().name() in JOINTS and ARMATURE.any():",
        "            # pidga's armature as Drake's reflected inertia: rotor inertia x gear ratio^2",
        "            actuator.set_default_rotor_inertia(float(ARMATURE[JOINTS.index(actuator.joint().name())]))",
        "            actuator.set_default_gear_ratio(1.0)",
        "",
        "",
        "def actuator_order(plant):",
        '    """Indices into JOINTS of the plant\'s actuators, in the plant\'s actuator order."""',
        "    names = [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices()]",
        "    missing = [n for n in JOINTS if n not in names]",
        "    if missing:",
        '        raise ValueError(f"the plant has no actuator for {missing}: call add_actuators(plant) first")',
        "    twice = sorted({n for n in names if names.count(n) > 1})",
        "    if twice:",
        '        raise ValueError(f"joints {twice} have more than one actuator")',
        "    extra = [n for n in names if n not in JOINTS]",
        "    if extra:",
        '        raise ValueError(f"no pidga gains for the actuated joints {extra}")',
        "    return [JOINTS.index(n) for n in names]",
        "",
        "",
        "def desired_state(plant, q_d, v_d):",
        '    """The PID\'s desired state [q_d, v_d] in actuator order, from values in JOINTS order."""',
        "    order = actuator_order(plant)",
        "    return np.concatenate([np.asarray(q_d, float)[order], np.asarray(v_d, float)[order]])",
        "",
        "",
        "def make_pid_controller(plant):",
        '    """(pid, saturation): a PidController reading each actuator\'s joint through a state',
        '    projection, and a Saturation at the effort limits, both in actuator order."""',
        "    from pydrake.systems.controllers import PidController",
        "    from pydrake.systems.primitives import Saturation",
        "",
        "    free = free_joints(plant)",
        "    if free:",
        "        held = [n for n in free if n in LOCKED]",
        "        raise ValueError(",
        '            f"joints {free} move freely in the plant: pidga tuned with "',
        '            + (f"{held} held (call weld_locked(plant) before Finalize())" if held else "no such joints")',
        "        )",
        "    order = actuator_order(plant)",
        "    nq, nv, n = plant.num_positions(), plant.num_velocities(), len(order)",
        "    projection = np.zeros((2 * n, nq + nv))",
        "    for k, i in enumerate(order):",
        "        joint = plant.GetJointByName(JOINTS[i])",
        "        projection[k, joint.position_start()] = 1.0",
        "        projection[n + k, nq + joint.velocity_start()] = 1.0",
        "    pid = PidController(projection, KP[order], KI[order], KD[order])",
        "    limit = EFFORT_LIMIT[order]",
        "    return pid, Saturation(-limit, limit)",
        "",
    ]
    return "\n".join(lines)
