"""pidga: tune the joint PID controllers of any URDF robot arm with a genetic algorithm.

Pinocchio gives the dynamics (ABA over a whole population at once), yourdfpy reads and checks
the URDF, and a real-coded GA with an ask/tell interface searches the gains.

The package is built in layers, each a subpackage that imports only the ones below it:
:mod:`pidga.model` (the robot), :mod:`pidga.control` (gains and the laws), :mod:`pidga.sim`
(the closed loop in time) beside :mod:`pidga.optim` (optimizers that know nothing of robots),
:mod:`pidga.outputs` (files, figures, report, viewer), :mod:`pidga.tuning` (the search and the
run around it: :func:`pidga.tuning.tune.tune`, :class:`Run`), :mod:`pidga.deploy` (export,
import, MuJoCo) and :mod:`pidga.cli` on top. This module re-exports the public names.
"""

from pidga import startup

startup.guard()  # before the heavy imports below: a Ctrl-C now is seen, not lost

from pidga.control.actuators import ActuatorConfig
from pidga.control.controller import Gains, PIDConfig
from pidga.control.sensors import SensorConfig
from pidga.exceptions import ConfigError, JointError, PidgaError, PidgaWarning, ResumeError, RobotError, WorkerError
from pidga.model.robot import Robot, RobotSpec, load_robot
from pidga.model.urdf import scale_link_mass
from pidga.optim.ga import GAConfig, GAResult, GeneticAlgorithm, minimize
from pidga.optim.optimizer import Optimizer, OptimizerResult
from pidga.sim.config import SimConfig
from pidga.sim.metrics import Metrics, compute_metrics
from pidga.sim.reference import QuinticMove, Sampled, Setpoint, Sinusoid
from pidga.sim.result import SimResult
from pidga.sim.simulate import simulate
from pidga.sim.task import Task, default_task
from pidga.tuning.config import TuneConfig
from pidga.tuning.objective import Objective
from pidga.tuning.presets import (
    Preset,
    default_bounds,
    default_gains,
    paper_preset,
    paper_robot,
    paper_task,
    robot_preset,
)
from pidga.tuning.record import TuneResult
from pidga.tuning.run import Run
from pidga.tuning.tune import tune

__version__ = "0.1.0"

__all__ = [
    "ActuatorConfig",
    "ConfigError",
    "GAConfig",
    "GAResult",
    "Gains",
    "GeneticAlgorithm",
    "JointError",
    "Metrics",
    "Objective",
    "Optimizer",
    "OptimizerResult",
    "PIDConfig",
    "PidgaError",
    "PidgaWarning",
    "Preset",
    "QuinticMove",
    "ResumeError",
    "Robot",
    "RobotError",
    "RobotSpec",
    "Run",
    "Sampled",
    "SensorConfig",
    "Setpoint",
    "SimConfig",
    "SimResult",
    "Sinusoid",
    "Task",
    "TuneConfig",
    "TuneResult",
    "WorkerError",
    "__version__",
    "compute_metrics",
    "default_bounds",
    "default_gains",
    "default_task",
    "load_robot",
    "minimize",
    "paper_preset",
    "paper_robot",
    "paper_task",
    "robot_preset",
    "scale_link_mass",
    "simulate",
    "tune",
]
