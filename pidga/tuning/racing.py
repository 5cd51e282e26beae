"""Racing over scenarios with an active set: a robust generation for a fraction of its rollouts.

A robust cost (:class:`~pidga.tuning.robust.RobustCost`) simulates every individual on every
scenario. Most of those rollouts decide nothing: the GA keeps only its ``elitism`` best
individuals unchanged, and every other individual only needs to be known to be worse than
them. :class:`RacedCost` gives the GA the same kept individuals with the same costs for far
fewer rollouts:

- **Lower bounds.** Costs and constraint violations are never negative, so an individual
  simulated on some of the scenarios has a lower bound of its aggregate (``worst``: the worst
  cost so far; ``cvar``: the sum of its ``k`` worst costs so far over ``k``; ``mean``: the sum
  over ``S``) and of its feasibility key (Deb's order: any violation so far makes it
  infeasible, and the key only grows with more violation).
- **An active set** (as MATLAB's ``systune`` tunes on a few scenarios and adds the worst one
  the uncertainty search finds): every individual is first simulated on the active scenarios
  only. It starts with the nominal scenario; when an individual becomes one the GA keeps, the
  scenarios that make its aggregate (its ``k`` worst) and those it violates a constraint on
  join the set. Bounds on the active set are then close to the full costs.
- **Racing.** While an individual not yet simulated everywhere has a bound at or below the
  ``elitism``-th best full cost known (this batch's and the best kept so far), it may still be
  kept: the ``elitism`` most promising such individuals are simulated on the next block of their
  remaining scenarios (the ones hardest for the best individual first), and the bounds and the
  threshold are looked at again. Whatever ranks below is never simulated further.

The individuals the GA keeps are thus always simulated on every scenario, and their costs are
exactly the full evaluation's (the same rows, combined by the same function): the GA's elites
and best cost are those of the full evaluation, generation by generation (tested). The other
individuals are told their bounds, which are below their full costs: the GA's tournament
among them may pair them differently than it would with full costs. The run's best gains are
checked on every scenario, and on the held-out draw, by the run's report as before.

- **Racing inside a rollout** (:mod:`pidga.sim.early_stop`; ``early=True``, off by default: it
  measured slower on the robust UR5 benchmark, docs/robust.md). A row run on a scenario is given the
  limit past which that scenario's cost alone lifts its bound above the threshold (``worst``:
  the threshold; ``cvar`` and ``mean``: ``k`` times it less the ``k - 1`` largest costs the row
  has elsewhere), and stops once its cost so far passes it: its cost there is a lower bound,
  as good as the whole rollout for ranking it out. Only a known threshold stops rows (the kept
  costs, or ``keep`` rows of this batch simulated everywhere): it only falls as a batch goes on,
  so a stopped row is never simulated again. (A guess from the last batch, tried for CMA-ES's
  first round, cost more rollouts than it saved: the rows it stopped too early had to be run
  again; docs/robust.md.)

**CMA-ES** races the same way with ``keep`` its μ (the candidates its update weighs; μ doubles at
each IPOP restart) and ``carry=False``: CMA-ES ranks every generation on its own, so the
threshold is this batch's μ-th best full cost. The μ selected candidates are simulated
everywhere and ranked by their full costs, every other candidate is told a bound above them. An
update that reads only the μ best ranks (``CMAESConfig(active=False)``, what
``active=None`` means under racing) then takes exactly the steps of the full evaluation
(tested); the active update (negative weights on the worst ranks) would weigh the others by
their bounds' order, which is not their costs'.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pidga.tuning.constraints import FEASIBILITY_OFFSET, feasibility_key
from pidga.tuning.objective import Objective
from pidga.tuning.robust import RobustCost, combine

#: A row stops once its cost passes its limit by this share: its bound then clears the threshold
#: whatever the rounding of the sums that compare them.
STOP_MARGIN = 1e-9


class RacedCost:
    """:class:`RobustCost` evaluated by racing on an active scenario set (module docstring).

    Args:
        robust: The full robust cost (its scenarios, aggregate, constraints and executor).
        keep: How many best individuals the optimizer keeps with their costs (the GA's
            ``elitism``, at least 1); these are always simulated on every scenario.
        block: Scenarios added per racing round to an individual that may still be kept
            (default: a quarter of the scenarios, at least 4).
        early: Stop a row's rollout once its cost so far rules it out (racing inside a rollout).
        carry: Whether kept individuals survive into the next batch (the GA's elitism: the
            threshold is the ``keep``-th best cost seen so far). ``False`` for a comma selection
            (CMA-ES ranks each batch on its own: the threshold is this batch's ``keep``-th best).
            ``keep`` may be changed between batches (CMA-ES's μ doubles at an IPOP restart).

    Attributes:
        rollouts: Rows simulated so far (individual x scenario), those stopped early included.
        stopped: Of those, the rows stopped before the horizon.
        full_rollouts: What the full evaluation of the same batches would have simulated.
        active: The active scenarios (indices into ``robust.scenarios``), in the order they joined.
    """

    def __init__(
        self, robust: RobustCost, keep: int, block: int | None = None, carry: bool = True, early: bool = False
    ) -> None:
        self.robust = robust
        self.keep = max(1, int(keep))
        # Only a cost pidga knows grows with time bounds a row from its motion so far.
        self.carry, self.early = bool(carry), bool(early) and isinstance(robust.objective, Objective)
        S = len(robust.scenarios)
        self.block = int(block) if block else max(4, math.ceil(S / 4))
        cfg = robust.config
        self.k = {"mean": S, "worst": 1}.get(cfg.aggregate, max(1, math.ceil(cfg.alpha * S)))
        self.active: list[int] = [0]
        self.kept = np.empty(0)  # the best `keep` full keys seen so far, sorted
        self.hardness = np.zeros(S)  # the best individual's per-scenario costs: the racing order
        self._best = math.inf
        self.rollouts = 0
        self.stopped = 0
        self.full_rollouts = 0

    @property
    def models(self) -> list[Any]:
        return self.robust.models

    def bound(self, costs: np.ndarray, violations: np.ndarray) -> np.ndarray:
        """Lower bounds ``(B,)`` of the feasibility keys from what is known so far: ``costs`` and
        ``violations`` hold each scenario's values where simulated, bounds where stopped early,
        and 0 where not simulated."""
        how = self.robust.config.aggregate
        if how == "mean":
            agg = costs.sum(axis=1) / costs.shape[1]
        elif how == "worst":
            agg = costs.max(axis=1)
        else:
            agg = np.sort(costs, axis=1)[:, -self.k :].sum(axis=1) / self.k
        v = violations.sum(axis=1)
        return np.where(v > 0, FEASIBILITY_OFFSET * (1.0 + v), np.minimum(agg, FEASIBILITY_OFFSET))

    def full(self, costs: np.ndarray, violations: np.ndarray) -> np.ndarray:
        """The full evaluation's keys (:meth:`RobustCost.__call__`'s arithmetic)."""
        cfg = self.robust.config
        return feasibility_key(combine(costs, cfg.aggregate, cfg.alpha), violations.sum(axis=1))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        m, S = len(x), len(self.robust.scenarios)
        if not self.carry:
            self.kept = np.empty(0)  # a comma selection: this batch is ranked on its own
        costs, violations = np.zeros((m, S)), np.zeros((m, S))
        done = np.zeros((m, S), dtype=bool)
        self.full_rollouts += m * S
        self._simulate(x, costs, violations, done, [(s, np.arange(m)) for s in self.active])
        while True:
            need = self._undecided(costs, violations, done)
            if not need.size:
                break
            self._simulate(x, costs, violations, done, self._next_block(need, done))
        exact = np.asarray(done.all(axis=1))
        keys = self.bound(costs, violations)
        keys[exact] = self.full(costs[exact], violations[exact])
        self._learn(keys, exact, costs, violations)
        return keys

    def _threshold(self, costs: np.ndarray, violations: np.ndarray, done: np.ndarray) -> float:
        """The ``keep``-th best key known (this batch's exact rows and the kept ones); ``inf``
        while fewer are known."""
        exact = done.all(axis=1)
        known = np.sort(np.concatenate([self.kept, self.full(costs[exact], violations[exact])]))
        return float(known[self.keep - 1]) if len(known) >= self.keep else math.inf

    def _limits(self, costs: np.ndarray, violations: np.ndarray, done: np.ndarray) -> np.ndarray | None:
        """Per row and scenario ``(B, S, 2)``, the cost and the violation past which that scenario
        alone lifts the row's key above the threshold (``inf``: run to the end); ``None`` when
        nothing may stop."""
        if not self.early:
            return None
        threshold = self._threshold(costs, violations, done)
        if not math.isfinite(threshold):
            return None
        m, S = costs.shape
        limit = np.full((m, S, 2), np.inf)
        elsewhere = violations.sum(axis=1)  # violations known (lower bounds) on every scenario
        if threshold < FEASIBILITY_OFFSET:  # feasible: any violation, or too high a cost
            k = min(self.k, S)
            for s in range(S):  # the k - 1 largest costs each row has on the other scenarios
                others = np.sort(np.delete(costs, s, axis=1), axis=1)
                top = others[:, S - k :].sum(axis=1) if k > 1 else 0.0
                limit[:, s, 0] = k * threshold * (1.0 + STOP_MARGIN) - top
            limit[:, :, 1] = 0.0
            limit[elsewhere > 0] = -np.inf
        else:  # infeasible: more violation than the threshold's, whatever the cost
            allowed = (threshold / FEASIBILITY_OFFSET) * (1.0 + STOP_MARGIN) - 1.0
            limit[:, :, 1] = allowed - (elsewhere[:, None] - violations)
        return limit

    def _undecided(self, costs: np.ndarray, violations: np.ndarray, done: np.ndarray) -> np.ndarray:
        """Rows not simulated everywhere that may still be among the ``keep`` best."""
        exact = done.all(axis=1)
        low = self.bound(costs, violations)
        threshold = self._threshold(costs, violations, done)
        open_ = np.flatnonzero(~exact)
        if math.isfinite(threshold):
            open_ = open_[low[open_] <= threshold * (1 + 1e-12)]
        # The most promising first, no more than could be kept: their full costs may lower the
        # threshold below the others' bounds.
        return open_[np.argsort(low[open_], kind="stable")[: self.keep]]

    def _next_block(self, rows: np.ndarray, done: np.ndarray) -> list[tuple[int, np.ndarray]]:
        """The next ``block`` scenarios (hardest for the best individual first) that ``rows``
        still lack, as jobs: each scenario with the rows that lack it."""
        order = np.argsort(-self.hardness, kind="stable")
        missing = ~done[rows][:, order]
        wanted = [order[j] for j in np.flatnonzero(missing.any(axis=0))[: self.block]]
        return [(int(s), rows[~done[rows, s]]) for s in wanted]

    def _simulate(
        self, x: np.ndarray, costs: np.ndarray, violations: np.ndarray, done: np.ndarray,
        jobs: list[tuple[int, np.ndarray]],
    ) -> None:  # fmt: skip
        jobs = [(s, rows) for s, rows in jobs if len(rows)]
        limit = self._limits(costs, violations, done)
        for (s, rows), (c, v, exact) in zip(jobs, self.robust.run(x, jobs, limit), strict=True):
            costs[rows, s], violations[rows, s], done[rows, s] = c, v, exact
            self.rollouts += len(rows)
            self.stopped += int((~exact).sum())

    def _learn(self, keys: np.ndarray, exact: np.ndarray, costs: np.ndarray, violations: np.ndarray) -> None:
        """The kept keys, the active set and the racing order after a batch."""
        self.kept = np.sort(np.concatenate([self.kept, keys[exact]]))[: self.keep]
        if not exact.any():
            return
        for i in np.flatnonzero(exact):
            if keys[i] > self.kept[-1]:
                continue  # not kept: it does not shape the active set
            worst = np.argsort(-costs[i], kind="stable")[: self.k]
            for s in [*worst.tolist(), *np.flatnonzero(violations[i] > 0).tolist()]:
                if s not in self.active:
                    self.active.append(int(s))
        best = int(np.flatnonzero(exact)[np.argmin(keys[exact])])
        if keys[best] < self._best:
            self._best, self.hardness = float(keys[best]), costs[best].copy()

    # --- checkpoints ------------------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        """What an exact resume needs (plain data)."""
        return {
            "active": list(self.active),
            "kept": [float(k) for k in self.kept],
            "hardness": [float(h) for h in self.hardness],
            "best": self._best if math.isfinite(self._best) else None,
            "rollouts": self.rollouts,
            "stopped": self.stopped,
            "full_rollouts": self.full_rollouts,
        }

    def restore(self, state: dict[str, Any]) -> None:
        from pidga.optim.optimizer import fail

        S = len(self.robust.scenarios)
        try:
            active = [int(s) for s in state["active"]]
            kept = np.array(state["kept"], dtype=float)
            hardness = np.array(state["hardness"], dtype=float)
            best = math.inf if state["best"] is None else float(state["best"])
            rollouts, full = int(state["rollouts"]), int(state["full_rollouts"])
            stopped = int(state.get("stopped", 0))  # 0 in checkpoints from before racing inside rollouts
        except (KeyError, TypeError, ValueError):
            raise fail("racing", "must hold the active scenarios, kept costs and racing order") from None
        too_many = self.carry and len(kept) > self.keep
        if not active or any(not 0 <= s < S for s in active) or hardness.shape != (S,) or too_many:
            raise fail("racing", f"does not match this run's {S} scenarios")
        self.active, self.kept, self.hardness, self._best = active, np.sort(kept), hardness, best
        self.rollouts, self.full_rollouts, self.stopped = rollouts, full, stopped
