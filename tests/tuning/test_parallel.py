"""Using the cores: the thread rule, worker processes, and bit-identical results for any split."""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool

import numpy as np
import pytest

import pidga
from pidga.optim.ga import GAConfig
from pidga.sim import dynamics
from pidga.tuning.config import TuneConfig
from pidga.tuning.distributed import DistributedCost, auto_workers
from pidga.tuning.objective import Objective
from pidga.tuning.tune import make_cost, tune


def test_thread_rule_is_one_thread_unless_a_step_is_long(monkeypatch):
    monkeypatch.setattr(dynamics, "idle_cores", lambda: 2)
    assert dynamics.default_threads(20, 2) == 1
    assert dynamics.default_threads(200, 6) == 1  # 360 us of ABA per step: below the rule's 1000 us
    long_batch = int(dynamics.PARALLEL_STEP_US / (6 * dynamics.ABA_US_PER_DOF)) + 1
    assert dynamics.default_threads(long_batch, 6) == 2
    monkeypatch.setattr(dynamics, "idle_cores", lambda: 1)
    assert dynamics.default_threads(long_batch, 6) == 1  # never more threads than idle cores


def test_idle_cores_is_within_the_machine():
    assert 1 <= dynamics.idle_cores(max_age=0.0) <= dynamics.machine_cores()


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_results_bit_identical_across_thread_counts(ur5, rng, integrator):
    task = pidga.default_task(ur5, duration=0.3)
    gains = pidga.Gains.from_vector(pidga.default_gains(ur5).to_vector() * rng.uniform(0.5, 2, (9, 18)), 6)
    one, two = (
        pidga.simulate(ur5, gains, task, config=pidga.SimConfig(threads=t, integrator=integrator)) for t in (1, 2)
    )
    for key in ("q", "v", "tau", "e"):
        np.testing.assert_array_equal(getattr(one, key), getattr(two, key))
    for key in one.integrals:
        np.testing.assert_array_equal(one.integrals[key], two.integrals[key])


def test_costs_bit_identical_for_any_chunking(arm, rng):
    preset = pidga.paper_preset()
    task = pidga.Task.step(preset.task.q0, preset.task.reference.target, 0.5)
    config = TuneConfig(preset.lower, preset.upper)
    x = rng.uniform(0, 100, (23, 6))
    serial = make_cost(arm, task, config)(x)
    with ThreadPoolExecutor(2) as pool:
        for chunks in (None, 1, 2, 3, 7, 23):
            np.testing.assert_array_equal(make_cost(arm, task, config, pool, chunks)(x), serial)


def test_auto_workers_only_when_it_pays(arm, monkeypatch):
    import pidga.sim.dynamics as dyn
    import pidga.tuning.distributed as dist

    monkeypatch.setattr(dyn, "idle_cores", lambda: 2)
    task, sim = pidga.paper_task(), pidga.SimConfig()
    short = pidga.Task.step(task.q0, task.reference.target, 0.05)
    # Worker processes: the run must pay for starting them, a generation for sending it.
    monkeypatch.setattr(dist, "uses_threads", lambda robot, sim: False)
    assert auto_workers(arm, task, sim, 20, generations=1000) == 2  # the paper's run: about 70 s serial
    assert auto_workers(arm, task, sim, 20, generations=3) == 0  # too short to pay for starting them
    assert auto_workers(arm, short, sim, 20) == 0
    # Threads start nothing: a generation of 5 ms serial is enough, however short the run.
    monkeypatch.setattr(dist, "uses_threads", lambda robot, sim: True)
    assert auto_workers(arm, task, sim, 20, generations=3) == 2
    assert auto_workers(arm, pidga.Task.step(task.q0, task.reference.target, 0.4), sim, 20) == 2  # ~5.6 ms
    assert auto_workers(arm, short, sim, 20) == 0  # 0.7 ms: one thread
    assert auto_workers(arm, task, sim, 1) == 0
    monkeypatch.setattr(dyn, "idle_cores", lambda: 1)
    assert auto_workers(arm, task, sim, 20, generations=1000) == 0  # a busy machine: stay serial


class _Breaking:
    """An executor whose workers die after ``good`` generations."""

    def __init__(self, good: int) -> None:
        self.good = good
        self.calls = 0
        self.inner = ThreadPoolExecutor(1)

    def submit(self, fn, *args):
        self.calls += 1
        if self.calls > 2 * self.good:
            f: Future = Future()
            f.set_exception(BrokenProcessPool("A process in the process pool was terminated abruptly"))
            return f
        return self.inner.submit(fn, *args)


@pytest.mark.parametrize("every", [0.0, 1e9])  # a checkpoint per generation, or only the first so far
def test_a_dead_worker_is_one_error_naming_the_checkpoint(tmp_path, monkeypatch, every):
    import json

    import pidga.tuning.run as run_module

    monkeypatch.setattr(run_module, "CHECKPOINT_EVERY_S", every)
    preset = pidga.paper_preset()
    preset = pidga.Preset(
        **{**preset.__dict__, "task": pidga.Task.step(preset.task.q0, preset.task.reference.target, 0.3)}
    )
    config = TuneConfig(preset.lower, preset.upper, ga=GAConfig(population=6, max_generations=10))
    out = tmp_path / "run"
    with pytest.raises(pidga.WorkerError, match=r"after generation 2 .*--resume") as info:
        tune(preset, config, executor=_Breaking(2), chunks=2, out=out)
    assert "BrokenProcessPool" in str(info.value)
    assert json.loads((out / "checkpoint.json").read_text())["optimizer"]["state"]["generation"] == 2
    resumed = tune(preset, config, out=out, resume=True)
    straight = tune(preset, config)
    np.testing.assert_array_equal(resumed.best.gains.to_vector(), straight.best.gains.to_vector())
    with pytest.raises(pidga.WorkerError, match="no generation had finished"):
        tune(preset, config, executor=_Breaking(0), chunks=2)


def test_distributed_cost_default_chunks_follow_the_batch():
    cost = DistributedCost(pidga.paper_robot(), pidga.paper_task(), pidga.PIDConfig(), pidga.SimConfig(), Objective(),
                           ThreadPoolExecutor(2))  # fmt: skip
    assert cost.workers == 2 and cost.chunks is None


class _Deserted:
    """A cluster whose workers are all gone: the futures never finish and no worker is live."""

    pidga_workers = 2

    def __init__(self) -> None:
        self.pidga_live_workers = lambda: 0

    def submit(self, fn, *args):
        return Future()

    def shutdown(self, wait: bool = True) -> None:
        pass


def test_a_robust_run_on_a_cluster_without_workers_is_one_error_not_a_hang(tmp_path, monkeypatch):
    """The scenario rows wait as a nominal generation does: a cluster with no live worker for
    the wait limit is a WorkerError naming the checkpoint, never a hang."""
    import time

    import pidga.tuning.waiting as waiting
    from pidga.tuning.robust import RobustConfig
    from pidga.tuning.scenarios import ScenarioSpace

    monkeypatch.setattr(waiting, "WORKER_WAIT_S", 0.5)
    monkeypatch.setattr(waiting, "POLL_S", 0.05)
    preset = pidga.paper_preset()
    robust = RobustConfig(ScenarioSpace(payload=(0.0, 1.0), samples=1))
    config = TuneConfig(preset.lower, preset.upper, ga=GAConfig(population=4, max_generations=3), robust=robust)
    import threading

    box: dict[str, BaseException] = {}

    def run() -> None:
        try:
            tune(preset, config, executor=_Deserted(), out=tmp_path / "run")
        except BaseException as exc:  # noqa: BLE001 - what the run raised is the test's subject
            box["error"] = exc

    start = time.monotonic()
    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(30.0)
    assert not thread.is_alive(), "the run still waits on a cluster without workers"
    assert isinstance(box.get("error"), pidga.WorkerError) and "no live worker" in str(box["error"])
    assert time.monotonic() - start < 30
