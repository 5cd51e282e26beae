"""Spreading a generation over workers: any ``concurrent.futures.Executor``.

Threads of this process (:func:`thread_pool`: the native rollout releases the interpreter's
lock, so chunks run truly in parallel with nothing to send), a ``ProcessPoolExecutor`` on one
machine (:func:`process_pool`), or a Dask distributed client's ``client.get_executor()`` for a
cluster (``pip install 'pidga[dist]'``). The population is split into chunks; each chunk is
simulated batched by a worker, whole rollouts with no synchronisation until the generation
ends. With threads the calling thread takes chunks too. To processes what travels is plain data
(the URDF text in a :class:`~pidga.model.robot.RobotSpec`, frozen config dataclasses, the gain
array), never a pickled closure, and each worker process builds its model once per robot and
keeps it. Rows are simulated independently, so any split gives the same costs as one batch:
same seed, same result, serial or distributed.
"""

from __future__ import annotations

import hashlib
import re
import threading
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import replace
from functools import partial
from typing import TYPE_CHECKING, Any

import numpy as np

from pidga.control.controller import Gains, PIDConfig
from pidga.exceptions import ConfigError, WorkerError
from pidga.model.robot import Robot, RobotSpec, load_robot
from pidga.sim.config import SimConfig
from pidga.sim.dynamics import rollout_seconds
from pidga.sim.simulate import Rollouts, advance, finish, simulate
from pidga.sim.task import Task
from pidga.sim.threads import is_thread_pool, run_on_threads, thread_pool
from pidga.tuning.waiting import Pace, wait_for

if TYPE_CHECKING:
    from pidga.tuning.objective import Objective

_ROBOTS: dict[str, Robot] = {}


def _spec_key(spec: RobotSpec) -> str:
    text = repr((spec.urdf_xml, spec.joints, spec.locked, spec.home, spec.armature, spec.mjcf_xml))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def worker_robot(spec: RobotSpec) -> Robot:
    """The robot for ``spec``, built once per worker process and then reused."""
    key = _spec_key(spec)
    robot = _ROBOTS.get(key)
    if robot is None:
        robot = load_robot(spec)
        _ROBOTS[key] = robot
    return robot


def builds_in_this_process() -> int:
    """How many robot models this process has built for chunks (for tests and benchmarks)."""
    return len(_ROBOTS)


def evaluate_chunk(
    spec: RobotSpec, task: Task, controller: PIDConfig, sim: SimConfig, objective: Objective, x: np.ndarray
) -> np.ndarray:
    """Costs ``(m,)`` of gain vectors ``x (m, 3n)``: what a worker runs for one chunk."""
    robot = worker_robot(spec)
    result = simulate(robot, Gains.from_vector(x, robot.n), task, controller, sim)
    return objective(result)


class DistributedCost:
    """A GA cost function that splits each generation over an executor's workers.

    Args:
        robot: The robot (only its :class:`RobotSpec` is sent).
        task, controller, sim, objective: As for a serial evaluation.
        executor: Where the chunks run.
        should_stop: Polled while waiting; ``True`` abandons the generation (:class:`Abandoned`).
        live_workers: How many workers the cluster has now (Dask); none for
            ``worker_wait`` seconds is a :class:`~pidga.WorkerError`.
        pace: How long a generation may take before a worker is said not to answer
            (:class:`~pidga.tuning.waiting.Pace`; a :class:`~pidga.WorkerError`).
        chunks: Number of chunks per generation; default: the executor's worker count
            (``_max_workers`` of a process pool, else 2), or twice that for generations of at
            least 64 individuals per worker, so that a worker slowed by other work on its core
            takes fewer chunks (the others pull the rest from the queue).
    """

    def __init__(
        self,
        robot: Robot,
        task: Task,
        controller: PIDConfig,
        sim: SimConfig,
        objective: Objective,
        executor: Executor,
        chunks: int | None = None,
        should_stop: Callable[[], bool] | None = None,
        live_workers: Callable[[], int] | None = None,
        worker_wait: float | None = None,
        pace: Pace | None = None,
    ) -> None:
        self.robot = robot
        self.spec = robot.spec()
        self.local = is_thread_pool(executor)
        # One thread per worker: the workers already fill the cores.
        sim = replace(sim, threads=sim.threads or 1)
        self.task, self.controller, self.sim, self.objective = task, controller, sim, objective
        self._rollouts = Rollouts(robot, task, controller, sim)
        self.executor = executor
        self.workers = int(getattr(executor, "pidga_workers", 0) or getattr(executor, "_max_workers", 0) or 2)
        self.chunks = chunks
        self.should_stop = should_stop
        self.live_workers = live_workers or getattr(executor, "pidga_live_workers", None)
        self.worker_wait = worker_wait  # None: waiting.WORKER_WAIT_S when the wait begins
        self.pace = pace or Pace()

    def __call__(self, x: np.ndarray) -> np.ndarray:
        from concurrent.futures import BrokenExecutor, CancelledError

        x = np.asarray(x, dtype=float)
        chunks = self.chunks or (2 * self.workers if len(x) >= 64 * self.workers else self.workers)
        parts = [p for p in np.array_split(x, chunks) if len(p)]
        if self.local:
            return self._threads(parts)
        try:
            futures = [
                self.executor.submit(evaluate_chunk, self.spec, self.task, self.controller, self.sim, self.objective, p)
                for p in parts
            ]
            estimate = rollout_seconds(len(x), self.task.duration / self.sim.dt, self.robot.model.nv)
            self.pace.wait(futures, estimate, self.should_stop, self.live_workers, self.worker_wait)
            return np.concatenate([f.result() for f in futures])
        except (BrokenExecutor, CancelledError, EOFError, ConnectionError, OSError) as exc:
            kind = type(exc).__name__
            raise WorkerError(f"a worker stopped while evaluating a generation ({kind})") from None

    def _threads(self, parts: list[np.ndarray]) -> np.ndarray:
        """The chunks on this process's threads. This thread prepares them (reused rollouts: the
        interpreter's share is small), the helpers' first; the helpers start on those while it
        prepares its own. Whichever thread advances a chunk finishes it, mostly while the other
        is still in its compiled loop: two threads running interpreter code at once hand its
        lock back and forth, which costs more than the work."""
        rollouts: list[Any] = [None] * len(parts)
        # A helper that is done with its own chunks may take this thread's last one while this
        # thread is still preparing it: it waits for the preparation (set even if it failed).
        prepared = [threading.Event() for _ in parts]

        def prepare(i: int) -> None:
            try:
                rollouts[i] = self._rollouts.prepare(Gains.from_vector(parts[i], self.robot.n), slot=i)
            finally:
                prepared[i].set()

        def chunk(i: int) -> np.ndarray:
            prepared[i].wait()
            if rollouts[i] is None:
                raise RuntimeError(f"chunk {i} of the generation could not be prepared")
            return self.objective(finish(advance(rollouts[i])))  # type: ignore[no-any-return]

        for i in range(1, len(parts)):
            prepare(i)
        jobs: list[Callable[[], Any]] = [partial(chunk, i) for i in range(len(parts))]
        order = list(range(1, len(parts))) + [0]
        return np.concatenate(run_on_threads(self.executor, jobs, self._wait, order, then=partial(prepare, 0)))

    def _wait(self, futures: list[Any]) -> None:
        wait_for(futures, self.should_stop, self.live_workers, self.worker_wait)


def _ignore_interrupts() -> None:
    """Worker start-up: Ctrl-C goes to the whole terminal's process group; only the parent
    decides what it means (stop after this generation), so the workers ignore it."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def process_pool(workers: int) -> Executor:
    """A local pool of ``workers`` persistent processes (spawned: no state forked from the
    parent), each building the robot model once and keeping it for the whole run."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(
        max_workers=workers, mp_context=multiprocessing.get_context("spawn"), initializer=_ignore_interrupts
    )


#: Serial work per generation [s] from which local worker processes pay off (sending a
#: generation to them costs about 1 ms) ...
AUTO_WORKERS_MIN_GENERATION_S = 0.03
#: ... and for the whole run [s] (starting them costs about 1-2 s once).
AUTO_WORKERS_MIN_RUN_S = 5.0
#: Serial work per generation [s] from which threads pay off (waking one costs about 0.1 ms;
#: nothing is started or sent).
AUTO_THREADS_MIN_GENERATION_S = 0.005


def auto_workers(robot: Robot, task: Task, sim: SimConfig, population: int, generations: int = 1000) -> int:
    """Parallel chunk runners for ``--workers auto``: one per idle core (at least two) when a
    generation's serial rollouts are estimated to take at least
    :data:`AUTO_THREADS_MIN_GENERATION_S` on threads (:func:`uses_threads`), or
    :data:`AUTO_WORKERS_MIN_GENERATION_S` and the run :data:`AUTO_WORKERS_MIN_RUN_S` on worker
    processes; 0 (serial) otherwise."""
    from pidga.sim.dynamics import idle_cores

    estimate = rollout_seconds(population, task.duration / sim.dt, robot.model.nv)
    if uses_threads(robot, sim):
        enough = estimate >= AUTO_THREADS_MIN_GENERATION_S
    else:
        enough = estimate >= AUTO_WORKERS_MIN_GENERATION_S and estimate * generations >= AUTO_WORKERS_MIN_RUN_S
    if not enough or population < 2:
        return 0
    idle = idle_cores()
    return min(idle, population) if idle >= 2 else 0


def generation_workload(robot: Robot, task: Task, config: Any) -> tuple[int, float]:
    """``(rollouts, seconds)`` of one generation at most: the population times the scenarios
    (a robust run's tasks on its model variants), and the estimated single-core time of their
    steps (Pinocchio's ABA cost per joint, as :func:`auto_workers`). The stability screen may
    spare some rollouts."""
    durations = [task.duration]
    if config.robust is not None and config.robust.active:
        from pidga.tuning.scenarios import draw

        durations = [s.task.duration for s in draw(robot, task, config.robust.space)]
    steps = sum(durations) / config.sim.dt
    population = generation_size(config, 3 * robot.n)
    seconds = rollout_seconds(population, steps, robot.model.nv)
    return population * len(durations), seconds


def generation_size(config: Any, dimension: int) -> int:
    """Individuals in one generation of ``config``'s optimizer (CMA-ES's first run for CMA-ES)."""
    from pidga.optim.cmaes import default_population

    if config.uses_ga:
        return int(config.ga.population)
    return int(getattr(config.optimizer, "population", None) or default_population(dimension))


def uses_threads(robot: Robot, sim: SimConfig) -> bool:
    """Whether local workers are threads (the native batch dynamics holds this robot and the
    rollouts run one thread each) rather than processes."""
    from pidga.sim import native

    return (sim.threads or 1) == 1 and native.enabled() and native.batch(robot.model) is not None


def local_pool(robot: Robot, sim: SimConfig, workers: int) -> Executor:
    """``workers`` local chunk runners: :func:`thread_pool` where :func:`uses_threads`, else
    :func:`process_pool`."""
    return thread_pool(workers) if uses_threads(robot, sim) else process_pool(workers)


def dask_executor(address: str, timeout: float = 15.0) -> tuple[Executor, object]:
    """An executor on the Dask scheduler at ``address``; returns (executor, client).

    The connection is bounded by ``timeout`` seconds whatever answers on the port (a web
    server, garbage, nothing), and every failure is one :class:`~pidga.ConfigError`. The
    executor reports the cluster's live workers, so that a generation never waits forever on
    a cluster that lost them. Dask's own log lines are kept off the terminal.
    """
    import logging

    try:
        from distributed import Client
    except ImportError:
        raise ConfigError("--scheduler", "needs Dask: pip install 'pidga[dist]'") from None
    text = str(address).strip()
    if not re.fullmatch(r"(tcp|tls|inproc|ws|wss|ucx)://\S+|[A-Za-z0-9_.\-]+:\d+", text):
        raise ConfigError("--scheduler", f"'{address}' is not a scheduler address (like tcp://host:8786)")
    _refuse_closed_port(text)
    quiet = ("distributed", "tornado", "asyncio")
    names = [n for n in logging.root.manager.loggerDict if n.split(".")[0] in quiet]  # child levels too
    for name in (*quiet, *names):
        logging.getLogger(name).setLevel(logging.CRITICAL)
    box: dict[str, Any] = {}

    def connect() -> None:
        try:
            box["client"] = Client(text, timeout=timeout, set_as_default=False)
        except BaseException as exc:  # noqa: BLE001 - anything the other end provokes is reported
            box["error"] = exc

    thread = threading.Thread(target=connect, daemon=True, name="pidga-dask-connect")
    thread.start()
    thread.join(timeout + min(5.0, timeout))  # the client's own timeout first, for its reason
    if thread.is_alive():
        raise ConfigError("--scheduler", f"no Dask scheduler answered at {text} within {timeout:g} s")
    if "error" in box:
        exc = box["error"]
        detail = f"{type(exc).__name__}: {str(exc)[:200]}"
        raise ConfigError("--scheduler", f"cannot reach a Dask scheduler at {text} ({detail})") from None
    client = box["client"]
    executor = client.get_executor(pure=False)  # every generation is new work; never reuse a cached result

    def live() -> int:
        try:
            return len(client.scheduler_info().get("workers", {}))
        except Exception:  # noqa: BLE001 - a lost scheduler has no workers
            return 0

    executor.pidga_live_workers = live
    return executor, client


def _refuse_closed_port(address: str) -> None:
    """A TCP address whose port refuses the connection is said at once (Dask itself would retry
    for the whole timeout); anything that answers, or does not answer, goes on to Dask."""
    import socket

    match = re.fullmatch(r"(?:tcp://)?\[?([^\]/]+?)\]?:(\d+)/?", address)
    if not match:
        return
    try:
        with socket.create_connection((match[1], int(match[2])), timeout=2.0):
            pass
    except ConnectionRefusedError:
        raise ConfigError("--scheduler", f"cannot reach a Dask scheduler at {address} (connection refused)") from None
    except OSError:
        return
