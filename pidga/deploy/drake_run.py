"""A Drake export run as its user would run it: the file's controller on a Drake plant.

:func:`run_exported` parses the robot's URDF into a continuous ``MultibodyPlant`` (geometry
dropped), executes the exported ``drake_pid.py`` text, and wires what it builds as its header
says: ``weld_base``, ``add_actuators``, ``make_pid_controller`` with the plant's state and the
task's reference (``desired_state`` order). pydrake has no RK4 integrator, so Drake's
fifth-order Runge-Kutta runs in fixed steps of ``dt`` (the reference evaluated at every
stage). The result is a :class:`~pidga.sim.result.SimResult` sampled once a step, so its ISE is
the trapezoidal rule of pidga's.

The file is executed: give it only files you would run yourself (pidga's own export).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Any

import numpy as np

from pidga.exceptions import PidgaError
from pidga.model.robot import Robot
from pidga.sim.metrics import ise
from pidga.sim.reference import Setpoint
from pidga.sim.result import SimResult
from pidga.sim.task import Task


def import_pydrake() -> dict[str, Any]:
    """The pydrake names a run needs, or a one-line error naming the install."""
    try:
        from pydrake.multibody.parsing import Parser
        from pydrake.multibody.plant import MultibodyPlant
        from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
        from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
        from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput
    except ImportError:
        raise PidgaError('Drake is not installed: pip install drake (or pip install -e ".[drake]")') from None
    return {
        "Parser": Parser,
        "MultibodyPlant": MultibodyPlant,
        "ResetIntegratorFromFlags": ResetIntegratorFromFlags,
        "Simulator": Simulator,
        "BasicVector": BasicVector,
        "DiagramBuilder": DiagramBuilder,
        "LeafSystem": LeafSystem,
        "LogVectorOutput": LogVectorOutput,
        "ConstantVectorSource": ConstantVectorSource,
    }


def plant_urdf(robot: Robot) -> str:
    """``robot``'s own URDF as its user parses it into Drake, less what needs files Drake would
    look for (geometry) and MuJoCo's options: its locked joints still move and its ``<mimic>``
    joints are still coupled, as in the user's file, so the exported file's ``weld_locked``
    is what makes the plant the one the gains were tuned on."""
    root = ET.fromstring(robot.urdf_xml)
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    for extra in root.findall("mujoco"):
        root.remove(extra)
    return ET.tostring(root, encoding="unicode")


def run_exported(robot: Robot, text: str, task: Task, dt: float, urdf: str | None = None) -> SimResult:
    """The task under the controller the exported Drake file ``text`` builds (see the module
    docstring); ``urdf``: the plant's URDF text (default: the robot's, geometry dropped)."""
    d = import_pydrake()
    file: dict[str, Any] = {}
    exec(compile(text, "drake_pid.py", "exec"), file)  # noqa: S102 - the user's own exported file

    leaf: Any = d["LeafSystem"]

    class Reference(leaf):  # type: ignore[misc, valid-type]
        def __init__(self, order: list[int]) -> None:
            super().__init__()
            self.order = order
            self.DeclareVectorOutputPort("desired", d["BasicVector"](2 * len(order)), self._calc)

        def _calc(self, context: Any, output: Any) -> None:
            q, v = task.reference.sample(np.array([context.get_time()]))
            output.SetFromVector(np.concatenate([q[0][self.order], v[0][self.order]]))

    builder = d["DiagramBuilder"]()
    plant = builder.AddSystem(d["MultibodyPlant"](0.0))
    d["Parser"](plant).AddModelsFromString(urdf or plant_urdf(robot), "urdf")
    file["weld_base"](plant)
    file["weld_locked"](plant)
    file["add_actuators"](plant)
    plant.Finalize()
    order = file["actuator_order"](plant)
    pid, saturation = file["make_pid_controller"](plant)
    builder.AddSystem(pid)
    builder.AddSystem(saturation)
    if isinstance(task.reference, Setpoint):  # a held target: no Python call at every stage
        q_ref, v_ref = task.reference.sample(np.zeros(1))
        reference = builder.AddSystem(d["ConstantVectorSource"](np.concatenate([q_ref[0][order], v_ref[0][order]])))
    else:
        reference = builder.AddSystem(Reference(order))
    builder.Connect(plant.get_state_output_port(), pid.get_input_port_estimated_state())
    builder.Connect(reference.get_output_port(), pid.get_input_port_desired_state())
    builder.Connect(pid.get_output_port_control(), saturation.get_input_port())
    builder.Connect(saturation.get_output_port(), plant.get_actuation_input_port())
    state_log = d["LogVectorOutput"](plant.get_state_output_port(), builder, dt)
    torque_log = d["LogVectorOutput"](saturation.get_output_port(), builder, dt)
    simulator = d["Simulator"](builder.Build())
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    joints = [plant.GetJointByName(n) for n in robot.joint_names]
    q0 = plant.GetPositions(plant_context)
    v0 = np.zeros(plant.num_velocities())
    start_v = np.zeros(robot.n) if task.v0 is None else task.v0
    for joint, q, v in zip(joints, task.q0, start_v, strict=True):
        q0[joint.position_start()] = q
        v0[joint.velocity_start()] = v
    plant.SetPositions(plant_context, q0)
    plant.SetVelocities(plant_context, v0)
    integrator = d["ResetIntegratorFromFlags"](simulator, "runge_kutta5", dt)
    integrator.set_fixed_step_mode(True)
    simulator.AdvanceTo(task.duration)
    states = state_log.FindLog(context)
    t, x = states.sample_times(), states.data()
    nq = plant.num_positions()
    q = np.stack([x[j.position_start()] for j in joints], axis=1)
    v = np.stack([x[nq + j.velocity_start()] for j in joints], axis=1)
    u = torque_log.FindLog(context).data()  # actuator order
    tau = np.zeros_like(q)
    tau[:, order] = u.T[: len(t)]
    q_ref, v_ref = task.reference.sample(t)
    e = q_ref - q
    return SimResult(
        t=t, q_ref=q_ref, v_ref=v_ref, q=q[None], v=v[None], tau=tau[None], e=e[None],
        diverged=np.array([False]), diverged_time=np.array([t[-1]]),
        integrals={"ise": ise(t, e[None])},
        peak_tau=np.abs(tau).max(axis=0)[None], final_error=e[-1][None],
        peak_excursion=np.maximum(((q - q_ref[-1]) * np.sign(q_ref[-1] - task.q0)).max(axis=0), 0.0)[None],
        step=q_ref[-1] - task.q0, joint_names=robot.joint_names, dt=dt,
    )  # fmt: skip
