"""The plateau rule stops a search that has gathered at its best, not one that found a lucky
point amid a population that still misses (a CMA-ES run with restarts left starts a new run)."""

from __future__ import annotations

import numpy as np

from pidga.optim.cmaes import CMAES, CMAESConfig
from pidga.optim.stopping import GATHERED

PENALTY = 1e12


def _flat_searcher(generation_best: float, restarts: int = 0) -> CMAES:
    """A CMA-ES whose first generation found a cost of 1.0 and whose next 60 generations each
    had ``generation_best`` as their lowest (the rest penalised)."""
    config = CMAESConfig(plateau_generations=50, plateau_tolerance=0.005, restarts=restarts, stall_generations=0)
    opt = CMAES(np.zeros(4), np.ones(4), config, np.random.default_rng(0))
    opt._record(np.array([1.0, PENALTY]), 1.0, np.full(4, 0.5))
    for _ in range(60):
        opt._record(np.array([generation_best, PENALTY]), 1.0, np.full(4, 0.5))
    return opt


def test_a_flat_best_no_generation_comes_near_is_not_a_plateau():
    assert _flat_searcher(1.0 + 0.5 * GATHERED).stop_reason() == "plateau"
    far = _flat_searcher(3.0)
    assert not far.gathered() and far.stuck() and far.stop_reason() is None
    assert _flat_searcher(PENALTY).stop_reason() is None
    # A run still converging (its lows falling towards a best it keeps improving) is not flat.
    config = CMAESConfig(plateau_generations=50, plateau_tolerance=0.005, stall_generations=0)
    falling = CMAES(np.zeros(4), np.ones(4), config, np.random.default_rng(0))
    for k in range(60):
        falling._record(np.array([2.0 * 0.98**k, PENALTY]), 2.0 * 0.98**k, np.full(4, 0.5))
    assert falling.gathered() and not falling.stuck() and falling.stop_reason() is None


def test_a_stuck_cmaes_run_restarts_and_its_windows_start_again():
    opt = _flat_searcher(3.0, restarts=2)
    x = opt.ask()
    opt.tell(x, np.full(len(x), 3.0))  # still flat, still far from the best: stuck
    assert len(opt.runs) == 2 and opt._since == opt.generation == opt._last_improvement
    assert opt.stop_reason() is None  # the new run gets its own plateau window
    state = opt.state()
    again = CMAES(np.zeros(4), np.ones(4), opt.config, np.random.default_rng(0))
    again.restore(state)
    assert again._since == opt._since and again._lows == opt._lows


def test_a_checkpoints_lows_are_checked_and_an_older_one_without_them_resumes():
    import pytest

    from pidga.exceptions import ResumeError

    opt = _flat_searcher(3.0, restarts=2)
    state = opt.state()
    for bad in ("x", [1.0], [True] * 61 + [1.0], [float("nan")] * 62):
        fresh = CMAES(np.zeros(4), np.ones(4), opt.config, np.random.default_rng(0))
        with pytest.raises(ResumeError, match="'lows'"):
            fresh.restore({**state, "lows": bad})
    older = {k: v for k, v in state.items() if k != "lows"}
    fresh = CMAES(np.zeros(4), np.ones(4), opt.config, np.random.default_rng(0))
    fresh.restore(older)
    assert fresh._lows == list(fresh._history["best"])
