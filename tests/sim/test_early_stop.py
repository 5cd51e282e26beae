"""Racing inside a rollout: rows stopped once their cost passes their limit; the others untouched."""

from __future__ import annotations

import numpy as np
import pytest

import pidga
from pidga.sim import native
from pidga.sim.early_stop import Race
from pidga.sim.simulate import advance, finish, prepare
from pidga.tuning.objective import Objective

pytestmark = pytest.mark.skipif(not native.enabled(), reason="needs the native batch dynamics")

FIELDS = ("peak_tau", "peak_velocity", "final_error", "diverged", "diverged_time", "peak_excursion")


def _gains(n: int, batch: int) -> pidga.Gains:
    rng = np.random.default_rng(4)
    # Some of them diverge (a large Kd at this step size), most track, a few barely move.
    kp, ki, kd = rng.uniform(5, 3000, (batch, n)), rng.uniform(0, 300, (batch, n)), rng.uniform(0, 150, (batch, n))
    return pidga.Gains(kp, ki, kd)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("feedforward", [False, True])
def test_rows_run_to_the_end_are_bit_identical_and_stopped_ones_are_bounded(integrator, feedforward):
    preset = pidga.paper_preset()
    robot, task = preset.robot, preset.task
    gains = _gains(robot.n, 24)
    sim = pidga.SimConfig(record=False, integrals=("ise",), integrator=integrator)
    pid = pidga.PIDConfig(gravity_feedforward=feedforward)
    objective = Objective(overshoot_weight=0.5)
    whole = finish(advance(prepare(robot, gains, task, pid, sim)))
    full = objective(whole)
    limit = np.full(24, np.quantile(full, 0.4))
    limit[:3] = np.inf  # never stopped, whatever they cost
    r = prepare(robot, gains, task, pid, sim)
    advance(r, Race(limit, lambda r, rows: objective(finish(r)), pieces=10))
    raced = finish(r)
    stopped = r.stopped
    assert 0 < stopped.sum() < 21 and not stopped[:3].any()
    cost = objective(raced)
    np.testing.assert_array_equal(cost[~stopped], full[~stopped])
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(raced, name)[~stopped], getattr(whole, name)[~stopped])
    for name, value in raced.integrals.items():
        np.testing.assert_array_equal(value[~stopped], whole.integrals[name][~stopped])
    # A stopped row's cost is a lower bound of its full cost, past its limit.
    assert np.all(cost[stopped] <= full[stopped]) and np.all(cost[stopped] > limit[stopped])
    # Every row the full run would keep below the limit ran to the end.
    assert not stopped[full <= limit].any()
    # The rollout is whole again: the next batch reuses it.
    assert r.B == 24 and r.state.shape[0] == 24
    r.reset(gains)
    np.testing.assert_array_equal(objective(finish(advance(r))), full)


def test_a_race_nobody_loses_is_the_plain_run_and_everyone_losing_stops_at_the_first_look():
    preset = pidga.paper_preset()
    robot, task = preset.robot, preset.task
    gains = _gains(robot.n, 8)
    sim = pidga.SimConfig(record=False, integrals=("ise",))
    objective = Objective()
    full = objective(finish(advance(prepare(robot, gains, task, None, sim))))
    r = prepare(robot, gains, task, None, sim)
    nobody = Race(np.full(8, np.inf), lambda r, rows: objective(finish(r)))
    np.testing.assert_array_equal(objective(finish(advance(r, nobody))), full)
    assert not r.stopped.any()
    looks = []

    def bound(r, rows):
        looks.append(len(rows))
        return objective(finish(r))

    r = prepare(robot, gains, task, None, sim)
    advance(r, Race(np.full(8, -np.inf), bound, pieces=4))
    assert r.stopped.all() and looks == [8]
    with pytest.raises(ValueError, match="8 limits"):
        advance(prepare(robot, gains, task, None, sim), Race(np.zeros(3), bound))
