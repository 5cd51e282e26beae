"""Meta-tests of the public API: everything exported exists, is documented, and dataclass
configurations refuse unknown options."""

from __future__ import annotations

import dataclasses
import inspect

import pytest

import pidga

#: The public names, pinned: a restructure of the modules behind them must not change this list.
PUBLIC = [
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


@pytest.mark.parametrize("name", pidga.__all__)
def test_public_names_exist_and_are_documented(name):
    obj = getattr(pidga, name)
    if name == "__version__":
        assert isinstance(obj, str)
        return
    assert inspect.getdoc(obj), f"{name} has no docstring"


@pytest.mark.parametrize("cls", [pidga.SimConfig, pidga.PIDConfig, pidga.GAConfig, pidga.Objective])
def test_configs_are_frozen_and_refuse_unknown_options(cls):
    with pytest.raises(TypeError):
        cls(no_such_option=1)
    cfg = cls()
    field = dataclasses.fields(cls)[0].name
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(cfg, field, getattr(cfg, field))


@pytest.mark.parametrize("cls", [pidga.SimConfig, pidga.PIDConfig, pidga.GAConfig, pidga.Objective, pidga.Task])
def test_every_config_field_is_documented(cls):
    doc = inspect.getdoc(cls) or ""
    for f in dataclasses.fields(cls):
        assert f.name in doc, f"{cls.__name__}.{f.name} is not documented"


def test_the_public_names_are_pinned():
    assert sorted(pidga.__all__) == sorted(PUBLIC)
    assert len(set(pidga.__all__)) == len(pidga.__all__)


def test_result_objects_have_a_short_repr():
    """A result's repr is one line a user can read (``repr(TuneResult)`` ran to 19 KB)."""
    import pidga

    res = pidga.simulate(pidga.paper_robot(), pidga.paper_preset().baseline, pidga.paper_task())
    text = repr(res)
    assert text.startswith("SimResult(1 x 5001 samples x 2 joints") and len(text) < 200 and "\n" not in text
