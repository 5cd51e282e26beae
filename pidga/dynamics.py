"""Batched forward dynamics and gravity on Pinocchio, allocated once per simulation.

``pin.ModelPool`` + ``pin.abaInParallel`` advance a whole population in one C++ call where the
Pinocchio build has them (the PyPI wheel does); otherwise a plain loop over ``pin.aba`` gives
the same numbers. Arrays are batch-first and C-ordered ``(B, nv)``, whose transpose is the
Fortran-ordered ``(nv, B)`` view Pinocchio's parallel functions take without a copy.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from functools import partial

import numpy as np
import pinocchio as pin

HAS_PARALLEL = hasattr(pin, "ModelPool") and hasattr(pin, "abaInParallel")


def default_threads(batch: int) -> int:
    """Threads for a batch: all cores (at most 2 here) once a batch is big enough to share."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, min(cores, batch // 8 or 1))


class BatchDynamics:
    """ABA and gravity for B configurations of one model.

    Args:
        model: Pinocchio model.
        batch: Number of individuals B.
        threads: Threads for ``abaInParallel``; default from :func:`default_threads`.
        parallel: Use ``abaInParallel`` (default: where available). ``False`` forces the loop.
    """

    def __init__(self, model: pin.Model, batch: int, threads: int | None = None, parallel: bool | None = None) -> None:
        self.model = model
        self.batch = batch
        self.threads = default_threads(batch) if threads is None else max(1, int(threads))
        self.parallel = HAS_PARALLEL if parallel is None else (parallel and HAS_PARALLEL)
        if self.parallel:
            self._pool = pin.ModelPool(model, self.threads)
        else:
            self._data = model.createData()
        self._zeros = np.zeros((batch, model.nv))

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Joint accelerations ``(B, nv)`` into ``out`` for ``q (B, nq)``, ``v``, ``tau (B, nv)``."""
        if self.parallel:
            pin.abaInParallel(self.threads, self._pool, q.T, v.T, tau.T, out.T)
        else:
            for i in range(self.batch):
                out[i] = pin.aba(self.model, self._data, q[i], v[i], tau[i])
        return out

    def aba_views(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, out: np.ndarray) -> Callable[[], object]:
        """A no-argument callable computing ``aba(q, v, tau) -> out`` on these fixed arrays.

        For the hot loop: the transposed views and the bound function are made once.
        """
        if not self.parallel:
            return lambda: self.aba(q, v, tau, out)
        qT, vT, tT, oT = q.T, v.T, tau.T, out.T
        return partial(pin.abaInParallel, self.threads, self._pool, qT, vT, tT, oT)

    def gravity(self, q: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Gravity torques G(q) ``(B, nv)`` into ``out`` (RNEA with zero velocity and acceleration)."""
        if self.parallel:
            pin.rneaInParallel(self.threads, self._pool, q.T, self._zeros.T, self._zeros.T, out.T)
        else:
            for i in range(self.batch):
                out[i] = pin.computeGeneralizedGravity(self.model, self._data, q[i])
        return out
