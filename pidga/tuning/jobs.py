"""A round of scenario jobs spread over threads: each job (scenario, rows) split by rows so that
every thread has work to the end of the round, and the pieces' answers joined back per job.

Each row's rollout is its own, so the pieces give the numbers of the whole job, bit for bit
(``tests/tuning/test_robust.py``)."""

from __future__ import annotations

import numpy as np

#: One job's ``(costs, violations, exact)``, per row (:func:`pidga.tuning.robust.scenario_rows`).
Rows = tuple[np.ndarray, np.ndarray, np.ndarray]


def split_jobs(
    jobs: list[tuple[int, np.ndarray]], horizon: list[float], pieces: int
) -> tuple[list[tuple[int, np.ndarray]], list[int]]:
    """``jobs`` (scenario, rows) with the largest (horizon x rows) halved by rows until there are
    ``pieces`` of them or the largest is no more than a fair share: a round of one scenario on
    every row, or of a few scenarios on a few rows, then keeps every thread busy. Each row's
    rollout is its own, so the pieces give the same numbers. Returns the pieces (a halved job's
    halves in its place, in row order) and the job each came from."""
    out = [(s, rows, h, k) for k, ((s, rows), h) in enumerate(zip(jobs, horizon, strict=True))]
    while len(out) < pieces:
        sizes = [h * len(rows) for _, rows, h, _ in out]
        i = int(np.argmax(sizes)) if sizes else 0
        if not sizes or len(out[i][1]) < 2 or sizes[i] * pieces <= sum(sizes):
            break
        s, rows, h, k = out[i]
        half = (len(rows) + 1) // 2
        out[i : i + 1] = [(s, rows[:half], h, k), (s, rows[half:], h, k)]
    return [(s, rows) for s, rows, _, _ in out], [k for *_, k in out]


def merge_jobs(results: list[Rows], origin: list[int]) -> list[Rows]:
    """The pieces' ``(costs, violations, exact)`` joined back into one per job (:func:`split_jobs`)."""
    count = max(origin) + 1 if origin else 0
    parts: list[list[Rows]] = [[] for _ in range(count)]
    for piece, k in zip(results, origin, strict=True):
        parts[k].append(piece)
    return [(np.concatenate([p[0] for p in pieces]), np.concatenate([p[1] for p in pieces]),
             np.concatenate([p[2] for p in pieces])) for pieces in parts]  # fmt: skip
