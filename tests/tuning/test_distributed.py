"""Generations spread over executors give exactly the serial result."""

from __future__ import annotations

import importlib
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import pidga
from pidga.optim.ga import GAConfig
from pidga.tuning.config import TuneConfig
from pidga.tuning.tune import make_cost, tune


def _config(preset, generations=4):
    return TuneConfig(lower=preset.lower, upper=preset.upper, seed=3, ga=GAConfig(max_generations=generations))


def test_chunked_costs_equal_one_batch(ur5, rng):
    preset = pidga.robot_preset(ur5)
    task = pidga.default_task(ur5, duration=0.5)
    x = rng.uniform(preset.lower.ravel(), preset.upper.ravel(), (9, 18))
    serial = make_cost(ur5, task, _config(preset))(x)
    with ThreadPoolExecutor(3) as pool:
        chunked = make_cost(ur5, task, _config(preset), pool, chunks=4)(x)
    np.testing.assert_array_equal(serial, chunked)


def test_process_pool_tuning_equals_serial():
    from pidga.tuning.distributed import process_pool

    preset = pidga.paper_preset()
    serial = tune(preset, _config(preset))
    with process_pool(2) as pool:
        spread = tune(preset, _config(preset), executor=pool, chunks=2)
    np.testing.assert_array_equal(serial.ga.best, spread.ga.best)
    np.testing.assert_array_equal(serial.gains.to_vector(), spread.gains.to_vector())


def test_dask_local_cluster_tuning_equals_serial():
    distributed = pytest.importorskip("distributed")
    preset = pidga.robot_preset(pidga.load_robot("ur5"), pidga.default_task(pidga.load_robot("ur5"), duration=0.5))
    serial = tune(preset, _config(preset, 3))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            spread = tune(preset, _config(preset, 3), executor=client.get_executor(pure=False), chunks=2)
            # Each worker built the UR5 model once, not once per chunk.
            builds = client.run(lambda: importlib.import_module("pidga.tuning.distributed").builds_in_this_process())
    np.testing.assert_array_equal(serial.gains.to_vector(), spread.gains.to_vector())
    assert set(builds.values()) == {1}


def test_cli_workers(capsys):
    from pidga.cli import main

    assert main(["tune", "--generations", "2", "--population", "6", "--workers", "2", "--json"]) == 0
    import json

    data = json.loads(capsys.readouterr().out)
    assert data["evaluations"] == 6 + 4


def test_cli_bad_scheduler_is_one_line(capsys):
    from pidga.cli import main

    pytest.importorskip("distributed")
    assert main(["tune", "--generations", "1", "--scheduler", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err
    assert "cannot reach a Dask scheduler" in err and err.count("\n") == 1
