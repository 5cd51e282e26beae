"""Threads of this process that run whole rollouts: the local pool of :mod:`pidga.tuning.distributed`.

A native rollout (:mod:`pidga.sim.native_rollout`) releases the interpreter's lock for its whole
horizon, so chunks of a generation run truly in parallel on threads: nothing is started, sent
or built twice, and the only synchronisation is once per generation. :func:`run_on_threads`
runs a generation's jobs on the pool's helpers and on the calling thread, each taking the next
job until none is left.

Between two generations a helper first spins on its core for :data:`SPIN_S` (in the native
library, without the interpreter's lock) before it sleeps: on a virtual machine a sleeping CPU
is handed back to the host, and waking it costs about half a millisecond plus a slower start on
cold caches, which at 10-20 ms per generation is most of what the second core can win. The spin
is bounded, and ``pidga tune --workers auto`` only uses threads with two idle cores.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from concurrent.futures import Executor, Future
from typing import Any

import numpy as np

#: Seconds a helper spins for the next job before it sleeps.
SPIN_S = 0.003


class ThreadPool(Executor):
    """``workers - 1`` helper threads (the thread that evaluates a generation is the other one).

    An :class:`concurrent.futures.Executor`: ``submit`` returns a future; ``shutdown`` stops
    the helpers after the jobs already submitted.
    """

    pidga_threads = True

    def __init__(self, workers: int, spin: float = SPIN_S) -> None:
        self.pidga_workers = max(1, int(workers))
        self.spin = float(spin)
        self._jobs: queue.SimpleQueue[tuple[Future[Any], Callable[[], Any]] | None] = queue.SimpleQueue()
        self._posted = np.zeros(1, dtype=np.int64)  # counts the jobs posted; helpers spin on it
        self._lock = threading.Lock()
        self._closed = False
        self._helpers = [
            threading.Thread(target=self._helper, name=f"pidga-chunk-{i}", daemon=True)
            for i in range(max(1, self.pidga_workers - 1))
        ]
        for t in self._helpers:
            t.start()

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        future: Future[Any] = Future()
        with self._lock:
            if self._closed:
                raise RuntimeError("cannot submit to a thread pool that was shut down")
            self._jobs.put((future, lambda: fn(*args, **kwargs)))
            self._posted[0] += 1
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            if self._closed:
                return
            self._closed = True
            for _ in self._helpers:
                self._jobs.put(None)
            self._posted[0] += 1
        if wait:
            for t in self._helpers:
                t.join()

    def _helper(self) -> None:
        spin = _spinner()
        while True:
            seen = int(self._posted[0])  # read first: a job posted after this changes the counter
            try:
                item = self._jobs.get_nowait()
            except queue.Empty:
                if spin is not None and spin(self._posted.ctypes.data, seen, self.spin):
                    continue
                item = self._jobs.get()  # sleep until the next job
            if item is None:
                return
            future, fn = item
            if not future.set_running_or_notify_cancel():
                continue
            try:
                future.set_result(fn())
            except BaseException as exc:  # noqa: BLE001 - handed to the waiting thread
                future.set_exception(exc)


def _spinner() -> Callable[[int, int, float], int] | None:
    """The native ``pidga_spin_wait`` (lock released while it spins), or ``None`` without it."""
    from pidga.sim import native

    return native.spin_wait() if native.enabled() else None


def thread_pool(workers: int) -> Executor:
    """``workers`` parallel chunk runners in this process: ``workers - 1`` helper threads and
    the thread that evaluates the generation. Pays off with the native batch dynamics
    (:mod:`pidga.sim.native`), whose rollouts release the interpreter's lock."""
    return ThreadPool(workers)


def is_thread_pool(executor: Executor | None) -> bool:
    """Whether ``executor`` is a :func:`thread_pool` (chunks see this process's robot objects)."""
    return bool(getattr(executor, "pidga_threads", False))


def run_on_threads(
    executor: Executor,
    jobs: list[Callable[[], Any]],
    wait: Callable[[list[Any]], None] | None = None,
    order: list[int] | None = None,
    then: Callable[[], None] | None = None,
) -> list[Any]:
    """The results of ``jobs`` in order, run by a :func:`thread_pool`'s helpers and the calling
    thread: each takes the next job (in ``order``, default first to last) until none is left, so
    a thread slowed by other work simply takes fewer. ``then`` runs on the calling thread after
    the helpers are started and before it takes a job. ``wait`` waits for the helpers (default:
    without a time limit); the first exception a job raises is raised here."""
    results: list[Any] = [None] * len(jobs)
    queue_ = iter(order if order is not None else range(len(jobs)))
    lock = threading.Lock()

    def drain() -> None:
        while True:
            with lock:
                i = next(queue_, None)
            if i is None:
                return
            results[i] = jobs[i]()

    workers = int(getattr(executor, "pidga_workers", 2))
    helpers = [executor.submit(drain) for _ in range(min(workers, len(jobs)) - 1)]
    try:
        if then is not None:
            then()
        drain()
    finally:
        if wait is not None:
            wait(helpers)
        for f in helpers:
            f.result()
    return results
