"""Waiting for workers, never forever, and letting them go.

A generation sent to workers (processes of this machine, a Dask cluster) comes back, or the
wait ends in one of three ways: a stop request (Ctrl-C, SIGTERM) abandons it
(:class:`Abandoned`: the last finished generation stands); a cluster without a live worker for
:data:`WORKER_WAIT_S` is a :class:`~pidga.WorkerError`; and so is a generation that is not back
long after its work should have taken (:class:`Pace`): a worker that hangs, or was stopped
(``kill -STOP``), holds its chunk without dying, so nothing else would end the wait. The run
then names its checkpoint (``pidga tune --resume``). :func:`close_executor` lets the workers
go without waiting on one that does not answer.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor
from typing import Any

from pidga.exceptions import WorkerError

#: Seconds between two looks at a generation's chunks and the cluster while waiting.
POLL_S = 0.5
#: Seconds a generation waits on a cluster without a live worker before it is a fault; also the
#: least a generation may take before a worker is said not to answer (:class:`Pace`).
WORKER_WAIT_S = 60.0
#: A generation not back within this many times its expected time (and :data:`WORKER_WAIT_S`)
#: has a worker that does not answer. Expected: the estimated single-core time of its
#: rollouts, or as many times longer as the previous generation took against its estimate
#: (a slow or busy cluster).
STALL_FACTOR = 20.0
#: Seconds :func:`close_executor` gives worker processes to end before it kills them.
CLOSE_GRACE_S = 5.0


class Abandoned(WorkerError):
    """A generation was abandoned before its costs came back (a stop request)."""


def in_slices(count: int, rows: int, should_stop: Callable[[], bool] | None) -> Iterator[slice]:
    """The rows ``0..count`` of a huge generation, ``rows`` at a time, with the stop request
    looked at before each slice (:class:`Abandoned` when it is set): what lets a Ctrl-C land
    within a generation whose compiled loops and eigenvalue problems do not look at signals."""
    for start in range(0, count, rows):
        if should_stop is not None and should_stop():
            raise Abandoned("stopped within a generation")
        yield slice(start, start + rows)


class Pace:
    """How long a generation may take on the workers before one is said not to answer.

    Args:
        floor: The least limit [s] (default :data:`WORKER_WAIT_S`).
        factor: Times the expected time (default :data:`STALL_FACTOR`).
    """

    def __init__(self, floor: float | None = None, factor: float | None = None) -> None:
        self.floor = floor
        self.factor = STALL_FACTOR if factor is None else factor
        self._ratio = 1.0  # the previous generation's measured time over its estimate

    def expected(self, estimate: float) -> float:
        """The expected time [s] of a generation whose rollouts are estimated at ``estimate``."""
        return estimate * max(1.0, self._ratio)

    def limit(self, estimate: float) -> float:
        floor = WORKER_WAIT_S if self.floor is None else self.floor
        return max(floor, self.factor * self.expected(estimate))

    def record(self, seconds: float, estimate: float) -> None:
        """A generation estimated at ``estimate`` took ``seconds``."""
        if estimate > 0:
            self._ratio = seconds / estimate

    def wait(
        self,
        futures: list[Any],
        estimate: float,
        should_stop: Callable[[], bool] | None = None,
        live_workers: Callable[[], int] | None = None,
        worker_wait: float | None = None,
    ) -> None:
        """:func:`wait_for` these futures within :meth:`limit`, then record the time taken."""
        start = time.monotonic()
        limit, expected = self.limit(estimate), self.expected(estimate)
        wait_for(futures, should_stop, live_workers, worker_wait, limit=limit, expected=expected)
        self.record(time.monotonic() - start, estimate)


def wait_for(
    futures: list[Any],
    should_stop: Callable[[], bool] | None = None,
    live_workers: Callable[[], int] | None = None,
    worker_wait: float | None = None,
    limit: float | None = None,
    expected: float | None = None,
) -> None:
    """Wait for a generation's futures, never forever: a stop request (Ctrl-C) abandons the
    generation (:class:`Abandoned`); a cluster without a live worker for ``worker_wait``
    seconds (default :data:`WORKER_WAIT_S`), or futures not all back after ``limit`` seconds
    (a generation ``expected`` to take that long), is a :class:`~pidga.WorkerError`."""
    from concurrent.futures import wait

    lonely_limit = WORKER_WAIT_S if worker_wait is None else worker_wait
    start = time.monotonic()
    lonely_since: float | None = None
    while True:
        _, pending = wait(futures, timeout=POLL_S)
        if not pending:
            return
        if should_stop is not None and should_stop():
            for f in pending:
                f.cancel()
            raise Abandoned("the generation was abandoned on request")
        now = time.monotonic()
        if live_workers is not None:
            if live_workers() > 0:
                lonely_since = None
            elif lonely_since is None:
                lonely_since = now
            elif now - lonely_since > lonely_limit:
                raise WorkerError(f"the cluster has had no live worker for {lonely_limit:g} s")
        if limit is not None and lonely_since is None and now - start > limit:  # workers, not answering
            for f in pending:
                f.cancel()
            about = f" (its rollouts were expected to take about {expected:.2g} s)" if expected is not None else ""
            raise WorkerError(
                f"{len(pending)} of {len(futures)} chunks of a generation are not back after {limit:.0f} s{about}: "
                "a worker does not answer (it hangs, or was stopped)"
            )


def close_client(client: Any, finished: bool) -> None:
    """Close a Dask client within :data:`CLOSE_GRACE_S`. After a fault (a lost scheduler) a
    close that fails or times out is dropped: the fault's own one-line error, raised already,
    is what the user needs, not a second traceback from the client. After a finished run (the
    outputs are complete) it is one error that says so."""
    try:
        client.close(timeout=CLOSE_GRACE_S)
    except Exception as exc:  # distributed raises OSError, TimeoutError, CancelledError, CommClosedError
        if finished:
            what = f"{type(exc).__name__}: {exc}"
            raise WorkerError(f"the Dask client did not close ({what}); the run's outputs are complete") from None


def close_executor(executor: Executor, finished: bool) -> None:
    """Shut ``executor`` down without ever waiting on a worker that does not answer.

    Local worker processes are asked to end and, after :data:`CLOSE_GRACE_S`, killed (a stopped
    or hung one never reads the request, and ``shutdown(wait=True)`` would wait for it forever,
    as would the interpreter's exit). Other executors (threads, Dask) are shut down waiting
    only after a ``finished`` run: after a fault what is still out is dropped (Dask's executor
    waits for every future, and a cluster without workers runs none)."""
    processes = list((getattr(executor, "_processes", None) or {}).values())
    if not processes:
        try:
            executor.shutdown(wait=finished)
        except Exception as exc:  # a Dask executor whose scheduler is gone
            if finished:
                raise WorkerError(f"the executor did not shut down ({type(exc).__name__}: {exc})") from None
        return
    executor.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + CLOSE_GRACE_S
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
    for process in processes:
        if process.is_alive():
            process.kill()  # SIGKILL ends a stopped process too
            process.join(CLOSE_GRACE_S)
