"""pidga: tune the joint PID controllers of any URDF robot arm with a genetic algorithm.

Pinocchio gives the dynamics (ABA over a whole population at once), yourdfpy reads and checks
the URDF, and a real-coded GA with an ask/tell interface searches the gains. The tuning loop is
``pidga.tune.tune``, with :class:`Run` for checkpoints, resume and output files; the viewer is
``pidga.viewer`` (meshcat, imported on use).
"""

from . import startup

startup.guard()  # before the heavy imports below: a Ctrl-C now is seen, not lost

from .actuators import ActuatorConfig
from .controller import Gains, PIDConfig
from .exceptions import ConfigError, JointError, PidgaError, PidgaWarning, ResumeError, RobotError, WorkerError
from .ga import GAConfig, GAResult, GeneticAlgorithm, minimize
from .metrics import Metrics, compute_metrics
from .optimizer import Optimizer, OptimizerResult
from .presets import Preset, default_bounds, default_gains, paper_preset, paper_robot, paper_task, robot_preset
from .reference import QuinticMove, Sampled, Setpoint, Sinusoid
from .robot import Robot, RobotSpec, load_robot
from .run import Run
from .sensors import SensorConfig
from .simulate import SimConfig, SimResult, simulate
from .task import Task, default_task
from .tune import Objective, TuneConfig, TuneResult
from .urdf import scale_link_mass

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
]
