"""Faults never hang a run: lost Dask workers, ports that are no scheduler, Ctrl-C while a
generation is out. Every server here listens on loopback, is started by the test and stopped."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import replace

import numpy as np
import pytest

import pidga
from pidga.optim.ga import GAConfig
from pidga.tuning import distributed, waiting
from pidga.tuning.config import TuneConfig
from pidga.tuning.run import Run
from pidga.tuning.tune import tune

dask = pytest.importorskip("distributed")


def _preset() -> pidga.Preset:
    preset = pidga.paper_preset()
    return replace(preset, task=pidga.Task.step(preset.task.q0, preset.task.reference.target, 0.3))


def _config(generations: int = 5) -> TuneConfig:
    preset = _preset()
    return TuneConfig(preset.lower, preset.upper, ga=GAConfig(population=6, max_generations=generations))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_cluster_without_workers_is_a_fault_not_a_hang(monkeypatch, tmp_path):
    monkeypatch.setattr(waiting, "WORKER_WAIT_S", 0.5)
    with dask.LocalCluster(n_workers=0, processes=False, dashboard_address=":0") as cluster:
        executor, client = distributed.dask_executor(cluster.scheduler_address)
        try:
            start = time.monotonic()
            with pytest.raises(pidga.WorkerError, match="no live worker for 0.5 s"):
                tune(_preset(), _config(), executor=executor, chunks=2, out=tmp_path / "run")
            assert time.monotonic() - start < 20
        finally:
            client.close()


def _wait_for_a_listener(port: int, timeout: float = 30.0) -> None:
    """Until something accepts connections on 127.0.0.1:port (the server this test started)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1.0).close()
            return
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.05)


@pytest.mark.parametrize("kind", ["http", "garbage"])
def test_a_port_that_is_not_a_scheduler_is_one_error(kind):
    port = _free_port()
    if kind == "http":
        server = subprocess.Popen([sys.executable, "-m", "http.server", str(port), "--bind", "127.0.0.1"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    else:
        code = (
            "import socket,os\ns=socket.socket();s.setsockopt(socket.SOL_SOCKET,socket.SO_REUSEADDR,1)\n"
            f"s.bind(('127.0.0.1',{port}));s.listen()\n"
            "while True:\n c,_=s.accept()\n try:\n  c.sendall(b'\\xff'*64+os.urandom(4096))\n except OSError: pass\n"
        )
        server = subprocess.Popen([sys.executable, "-c", code])
    try:
        _wait_for_a_listener(port)
        start = time.monotonic()
        with pytest.raises(pidga.ConfigError, match="--scheduler"):
            distributed.dask_executor(f"tcp://127.0.0.1:{port}", timeout=1.0)
        assert time.monotonic() - start < 15
    finally:
        server.kill()
        server.wait(timeout=10)


def test_scheduler_address_must_look_like_one(capsys):
    from pidga.cli import main

    assert main(["tune", "--generations", "1", "--scheduler", "not a url"]) == 2
    err = capsys.readouterr().err
    assert "not a scheduler address" in err and err.count("\n") == 1


class _HangsAfter:
    """An executor whose futures stop completing after ``good`` generations (a cluster that
    went silent)."""

    def __init__(self, good: int) -> None:
        self.good, self.calls, self.inner = good, 0, ThreadPoolExecutor(1)
        self.hanging = threading.Event()  # set once a future that never completes is handed out

    def submit(self, fn, *args):
        self.calls += 1
        if self.calls <= 2 * self.good:
            return self.inner.submit(fn, *args)
        self.hanging.set()
        return Future()


def test_stop_request_while_a_generation_hangs_stops_the_run(tmp_path):
    run = Run(tmp_path / "run", handle_signals=False)
    executor = _HangsAfter(2)

    def stop_once_hanging() -> None:  # the stop request arrives while the run waits on the hung futures
        executor.hanging.wait(60)
        time.sleep(0.3)
        run.interrupts.signal = signal.SIGINT

    threading.Thread(target=stop_once_hanging, daemon=True).start()
    start = time.monotonic()
    result = tune(_preset(), _config(50), executor=executor, chunks=2, run=run)
    assert time.monotonic() - start < 10
    assert result.interrupted and result.ga.generations == 2
    resumed = tune(_preset(), _config(50), out=tmp_path / "run", resume=True)
    straight = tune(_preset(), _config(50))
    np.testing.assert_array_equal(resumed.best.gains.to_vector(), straight.best.gains.to_vector())


def _wait_for_a_worker(port: int, timeout: float = 90.0) -> None:
    """Until the scheduler on 127.0.0.1:port answers and has a worker (it may still be starting)."""
    from distributed import Client

    deadline = time.monotonic() + timeout
    while True:
        try:
            with Client(f"tcp://127.0.0.1:{port}", timeout=5) as client:
                client.wait_for_workers(1, timeout=max(1.0, deadline - time.monotonic()))
                return
        except (OSError, TimeoutError):
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


def test_killing_the_scheduler_mid_run_is_one_error_without_dask_logs(tmp_path):
    """A scheduler (and its worker) on 127.0.0.1, started here; killed while pidga tunes on it."""
    port = _free_port()
    sched = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                              "--port", str(port), "--no-dashboard"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)  # fmt: skip
    work = None
    tune_proc = None
    try:
        work = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", f"tcp://127.0.0.1:{port}",
                                 "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
        _wait_for_a_worker(port)  # the worker registered with the scheduler: no fixed sleeps
        tune_proc = subprocess.Popen([sys.executable, "-m", "pidga.cli", "tune", "--scheduler",
                                      f"tcp://127.0.0.1:{port}", "--generations", "2000", "--quiet",
                                      "--out", str(tmp_path / "run")],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
        deadline = time.monotonic() + 60
        while not (tmp_path / "run" / "checkpoint.json").exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        sched.kill()  # a generation is done and the next one is running
        _, err = tune_proc.communicate(timeout=150)
        lines = err.strip().splitlines()
        assert tune_proc.returncode == 2 and len(lines) == 1, err  # no Dask log lines before it
        assert "continue with: pidga tune --resume" in lines[0]
    finally:
        for proc in (tune_proc, work, sched):
            if proc is not None:
                proc.kill()
                proc.wait(timeout=30)


def test_stopped_workers_are_one_error_naming_the_checkpoint_and_are_let_go(tmp_path, monkeypatch):
    """Worker processes stopped mid-run (``kill -STOP``: a hung node) hold the generation without
    dying, so no broken pool ends the wait: the generation not back long after its rollouts
    should have taken is a WorkerError naming the checkpoint (it waited forever), and
    close_executor kills what does not end (shutdown(wait=True) and the interpreter's exit
    waited forever for them)."""
    import os

    monkeypatch.setattr(waiting, "POLL_S", 0.05)
    monkeypatch.setattr(waiting, "CLOSE_GRACE_S", 1.0)
    executor = distributed.process_pool(2)
    stopped: list[int] = []

    def stop_workers(opt) -> None:
        # The first generation started the workers (seconds) within the default least wait.
        monkeypatch.setattr(waiting, "WORKER_WAIT_S", 2.0)
        if opt.generation == 3 and not stopped:
            for pid in list(executor._processes):
                os.kill(pid, signal.SIGSTOP)
                stopped.append(pid)

    out = tmp_path / "run"
    try:
        start = time.monotonic()
        expected = r"not back after 2 s.*does not answer.*after generation 3.*--resume"
        with pytest.raises(pidga.WorkerError, match=expected):
            tune(_preset(), _config(50), executor=executor, chunks=2, out=out, callback=stop_workers)
        assert time.monotonic() - start < 60
    finally:
        start = time.monotonic()
        waiting.close_executor(executor, finished=False)
        assert time.monotonic() - start < 10, "closing waited on the stopped workers"
    assert len(stopped) == 2
    for pid in stopped:  # killed and reaped: no such process any more
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    resumed = tune(_preset(), _config(50), out=out, resume=True)
    straight = tune(_preset(), _config(50))
    np.testing.assert_array_equal(resumed.best.gains.to_vector(), straight.best.gains.to_vector())


def test_the_pace_allows_slow_generations_and_a_first_one_that_starts_the_workers():
    """The limit is the least wait, or many times the expected time: the estimate, stretched as
    much as the previous generation took longer than its estimate."""
    pace = waiting.Pace(floor=10.0, factor=20.0)
    assert pace.limit(0.01) == 10.0
    assert pace.limit(2.0) == 40.0
    pace.record(30.0, 0.01)  # a first generation that started the workers: 3000 times its estimate
    assert pace.limit(0.01) == pytest.approx(600.0)
    pace.record(0.02, 0.01)  # then at two times the estimate
    assert pace.limit(0.01) == 10.0 and pace.limit(1.0) == pytest.approx(40.0)


def test_a_client_that_cannot_close_after_a_fault_adds_no_second_error():
    """After a lost scheduler, Client.close may itself time out or raise (seen once on a
    loaded machine: a traceback after the fault's one-line error): it is dropped then, and
    is one error after a finished run."""
    from pidga.exceptions import WorkerError
    from pidga.tuning.waiting import close_client, close_executor

    class Stuck:
        def close(self, timeout=None):
            raise TimeoutError("Timed out trying to connect to tcp://127.0.0.1:1")

        def shutdown(self, wait=True):
            raise OSError("scheduler gone")

    close_client(Stuck(), finished=False)
    close_executor(Stuck(), finished=False)  # type: ignore[arg-type]
    with pytest.raises(WorkerError, match="did not close .*TimeoutError.*outputs are complete"):
        close_client(Stuck(), finished=True)
    with pytest.raises(WorkerError, match="did not shut down .*OSError"):
        close_executor(Stuck(), finished=True)  # type: ignore[arg-type]
