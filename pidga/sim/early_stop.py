"""Racing inside a rollout: rows whose cost already passes their limit stop before the horizon.

A tuner's cost is a sum of terms that only grow as a rollout goes on (integrals of non-negative
integrands, peaks, excesses over limits), so the cost of a row's motion so far is a lower bound
of its final cost. A raced caller (:class:`pidga.tuning.racing.RacedCost`) knows, per row, a
limit above which the row cannot be among the individuals it keeps. :func:`run` advances the
rollout in pieces; after each piece the rows whose bound passes their limit are taken out of the
batch, and the rows left are compacted to the front of every per-row array, so the compiled loop
and Pinocchio's ABA spend nothing on the stopped ones. A stopped row keeps its state at the
stop: the rollout's result reads it as a run that ended there (its costs are the bounds) and
:attr:`Rollout.stopped <pidga.sim.rollout.Rollout.stopped>` names it. Every row that runs to the
horizon has the numbers of a run without racing, bit for bit: no row's arithmetic reads another
row, and the pieces take the steps of one loop in the same order.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pidga.sim.native_rollout import SCRATCH_ROWS
from pidga.sim.rollout import Rollout

#: The rollout's per-row arrays (rows on axis 0).
ROWS = ("q_pin", "v", "a", "tau", "gravity", "state", "history", "individuals")


@dataclass(frozen=True)
class Race:
    """Per-row limits and the bound they are held against.

    Attributes:
        limit: ``(B,)`` or ``(B, K)``; a row stops once any of its bounds exceeds its limit
            (``inf``: never).
        bound: ``bound(r, rows)``: lower bounds ``(B',)`` or ``(B', K)`` of what the rows still
            running (``rows``: their indices in the whole batch) end with, from the rollout as
            it stands (the caller's own cost applied to the partial run).
        pieces: How many times over the horizon the bounds are looked at, at most.
    """

    limit: np.ndarray
    bound: Callable[[Rollout, np.ndarray], np.ndarray]
    pieces: int = 8


def run(r: Rollout, race: Race, runner: Callable[[Rollout, int, int], None]) -> None:
    """Advance ``r`` over its horizon with ``runner(r, k0, k1)`` (a native loop run from step
    ``k0`` to ``k1``), stopping the rows whose bound passes their limit."""
    B, steps = r.B, r.steps
    limit = np.asarray(race.limit, dtype=float)
    if limit.ndim not in (1, 2) or limit.shape[0] != B:
        raise ValueError(f"a race over {B} rows needs {B} limits, got shape {limit.shape}")
    limit = limit.reshape(B, -1)
    if np.all(limit == np.inf):
        runner(r, 0, steps)  # nothing can stop: one piece, no looks
        r.stopped = np.zeros(B, dtype=bool)
        return
    edges = np.unique(np.linspace(0, steps, max(1, int(race.pieces)) + 1).round().astype(np.int64))
    rows = np.arange(B)
    saved: dict[str, np.ndarray] = {}
    stopped = np.zeros(B, dtype=bool)
    for k0, k1 in zip(edges[:-1], edges[1:], strict=True):
        runner(r, int(k0), int(k1))
        if k1 >= steps:
            break
        low = np.asarray(race.bound(r, rows), dtype=float).reshape(len(rows), -1)
        stop: np.ndarray = np.asarray((low > limit[rows]).any(axis=1))
        if not stop.any():
            continue
        if not saved:
            saved = {name: np.empty((B, *getattr(r, name).shape[1:]), getattr(r, name).dtype) for name in ROWS}
        for name in ROWS:
            saved[name][rows[stop]] = getattr(r, name)[stop]
        stopped[rows[stop]] = True
        _compact(r, ~stop)
        rows = rows[~stop]
        if not len(rows):
            break
    if saved:
        for name in ROWS:
            saved[name][rows] = getattr(r, name)
            setattr(r, name, saved[name])
        r.B = B
    r.stopped = stopped


def _compact(r: Rollout, keep: np.ndarray) -> None:
    """The rows ``keep`` of every per-row array of ``r`` (and of its scratch), contiguous."""
    for name in ROWS:
        setattr(r, name, np.ascontiguousarray(getattr(r, name)[keep]))
    for name, axis in SCRATCH_ROWS.items():
        if name in r.scratch:
            r.scratch[name] = np.ascontiguousarray(np.compress(keep, r.scratch[name], axis=axis))
    r.B = int(keep.sum())
