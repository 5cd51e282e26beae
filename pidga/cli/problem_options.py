"""The robot, task, numerics, controller and sensor options of the commands that simulate."""

from __future__ import annotations

import argparse

from pidga.control.laws import DISTROS, LAWS
from pidga.sim.config import INTEGRATORS


def add_problem_options(
    p: argparse.ArgumentParser, task: bool = True, sensors: bool = True, threads: bool = True
) -> None:
    """The robot, task, numerics, controller and sensor options; a command that does not use a
    group leaves it out (``export`` runs no task, ``verify``'s MuJoCo loop has ideal sensors)."""
    g = p.add_argument_group("robot and task (default: the paper's arm and task)" if task else "robot")
    g.add_argument(
        "--robot",
        help="URDF file, URDF XML text, an example-robot-data name (ur5, panda, z1, ...), or 'paper' (default)",
    )
    g.add_argument("--joints", help="comma-separated joints to control; the others are locked")
    g.add_argument(
        "--package-dir", action="append", metavar="DIR",
        help="a folder where the URDF's package:// paths resolve (the folder holding the package), for its "
        "meshes in the viewer and the replay; repeatable",
    )  # fmt: skip
    g.add_argument(
        "--armature", help="rotor inertia [kg*m^2] at each joint: one value or one per joint (default: none)"
    )
    if task:
        g.add_argument("--q0", help="initial joint positions [rad or m], e.g. 'pi,pi/2'")
        g.add_argument("--target", help="held target positions [rad or m], e.g. 'pi/2,pi'")
        g.add_argument("--duration", help="horizon [s] (paper: 5; other robots: 3)")
    g.add_argument("--dt", help="physics time step [s] (default 0.001)")
    g.add_argument("--integrator", choices=INTEGRATORS, help="time stepping (default euler: semi-implicit)")
    if threads:
        g.add_argument(
            "--threads",
            help="threads for the per-step batched ABA (default 1 unless a step is long: docs/speed.md)",
        )
    c = p.add_argument_group("controller")
    c.add_argument(
        "--no-saturation", action="store_true", default=None, help="do not clip torques at the URDF effort limits"
    )
    c.add_argument(
        "--no-anti-windup", action="store_true", default=None, help="integrate the error even while saturated"
    )
    c.add_argument(
        "--gravity-ff", action="store_true", default=None, help="add gravity feed-forward G(q) to the PID output"
    )
    c.add_argument(
        "--derivative", choices=("error", "measurement"), help="what the D term differentiates (default error)"
    )
    c.add_argument("--derivative-filter", help="D-term low-pass time constant [s] (default 0: off)")
    c.add_argument("--control-period", help="controller period [s], a multiple of --dt (default: every step)")
    c.add_argument(
        "--law",
        choices=LAWS,
        help="control law simulated: paper (default), ros2-jtc (ros2_control's PID), mjcf-position (MuJoCo's)",
    )
    c.add_argument(
        "--distro",
        choices=DISTROS,
        help="ROS 2 target whose PID ros2-jtc runs (default jazzy: ros2_controllers 4.27 or later; "
        "jazzy-4.16 and jazzy-4.26 for earlier Jazzy releases, which run Humble's law; rolling: master)",
    )
    c.add_argument("--ff-velocity-scale", help="ros2-jtc velocity feed-forward k_ff [N*m*s/rad] (default 0)")
    c.add_argument("--i-clamp", help="ros2-jtc integral clamp, as a fraction of the effort limit (default 1)")
    if not sensors:
        return
    h = p.add_argument_group("sensors and actuator (default: the ideal loop); per joint as comma lists")
    h.add_argument("--position-noise", help="std of Gaussian noise on the measured position [rad or m]")
    h.add_argument("--velocity-noise", help="std of Gaussian noise on the measured velocity [rad/s or m/s]")
    h.add_argument("--noise-seed", help="seed of the noise sequence, the same for every individual (default 0)")
    h.add_argument("--encoder-counts", help="encoder counts per revolution (or per metre); 0: exact (default)")
    h.add_argument("--velocity", choices=("measured", "difference"), help="velocity the D term sees (default measured)")
    h.add_argument("--delay", help="control periods between measurement and torque (default 0)")
    h.add_argument("--actuator-lag", help="first-order torque lag time constant [s] (default 0: none)")
    h.add_argument("--torque-rate", help="torque rate limit [N*m/s] (default: none)")
