from __future__ import annotations

import numpy as np
import pytest

import pidga
from pidga.sim.task import step_task
from pidga.tuning.presets import PAPER_GA, PAPER_PID1, PAPER_Q0, PAPER_TARGET
from tests.paper_model import reference_ise


@pytest.fixture(scope="module")
def references():
    q0, qd = np.array(PAPER_Q0), np.array(PAPER_TARGET)
    return {name: reference_ise(np.array(g), q0, qd, 5.0) for name, g in (("pid1", PAPER_PID1), ("ga", PAPER_GA))}


@pytest.mark.parametrize("name,gains", [("pid1", PAPER_PID1), ("ga", PAPER_GA)])
def test_ise_matches_independent_ode_solution(arm, references, name, gains):
    task = pidga.paper_task()
    g = pidga.Gains.from_vector(gains)
    euler = pidga.simulate(arm, g, task).ise[0]
    assert euler == pytest.approx(references[name], rel=5e-3)
    rk4 = pidga.simulate(arm, g, task, config=pidga.SimConfig(integrator="rk4")).ise[0]
    assert rk4 == pytest.approx(references[name], rel=5e-4)


def test_paper_ga_gains_beat_pid1(arm):
    task = pidga.paper_task()
    both = pidga.Gains.from_vector(np.array([PAPER_PID1, PAPER_GA]))
    ise = pidga.simulate(arm, both, task).ise
    assert ise[1] < ise[0]
    assert ise[0] == pytest.approx(1.59, abs=0.01) and ise[1] == pytest.approx(0.42, abs=0.01)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_batch_rows_equal_single_runs(arm, rng, integrator):
    task = pidga.paper_task()
    vectors = rng.uniform(0, 100, (5, 6))
    cfg = pidga.SimConfig(integrator=integrator)
    controller = pidga.PIDConfig(derivative_filter=0.01)
    short = pidga.Task.step(task.q0, task.reference.target, 1.0)
    batch = pidga.simulate(arm, pidga.Gains.from_vector(vectors), short, controller, cfg)
    for i, vec in enumerate(vectors):
        single = pidga.simulate(arm, pidga.Gains.from_vector(vec), short, controller, cfg)
        np.testing.assert_allclose(batch.q[i], single.q[0], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(batch.ise[i], single.ise[0], rtol=1e-12)


def test_parallel_and_loop_backends_agree(ur5, rng):
    from pidga.sim.dynamics import BatchDynamics

    B = 7
    q, v, tau = rng.normal(size=(B, 6)), rng.normal(size=(B, 6)), rng.normal(size=(B, 6))
    a1, a2 = np.empty((B, 6)), np.empty((B, 6))
    BatchDynamics(ur5.model, B, threads=2).aba(q, v, tau, a1)
    BatchDynamics(ur5.model, B, parallel=False).aba(q, v, tau, a2)
    np.testing.assert_allclose(a1, a2, atol=1e-10)


def test_recorded_trajectories_agree_with_running_integrals(arm):
    res = pidga.simulate(arm, pidga.Gains.from_vector(PAPER_PID1), pidga.paper_task())
    from pidga.sim import metrics

    np.testing.assert_allclose(res.integrals["ise"], metrics.ise(res.t, res.e), rtol=1e-10)
    np.testing.assert_allclose(res.integrals["itae"], metrics.itae(res.t, res.e), rtol=1e-10)
    np.testing.assert_allclose(res.integrals["effort"], metrics.control_effort(res.t, res.tau), rtol=1e-10)
    quiet = pidga.simulate(
        arm, pidga.Gains.from_vector(PAPER_PID1), pidga.paper_task(), config=pidga.SimConfig(record=False)
    )
    assert quiet.q is None
    np.testing.assert_allclose(quiet.integrals["ise"], res.integrals["ise"], rtol=1e-12)


def _hold_pose(robot: pidga.Robot) -> None:
    """PD + gravity feed-forward holds the home pose: the arm must not sag."""
    q = robot.home
    gains = pidga.default_gains(robot, q)
    pd = pidga.Gains(kp=gains.kp, ki=np.zeros_like(gains.ki), kd=gains.kd)
    task = pidga.Task.step(q, q, 1.0)
    res = pidga.simulate(robot, pd, task, pidga.PIDConfig(gravity_feedforward=True))
    assert not res.diverged[0]
    assert np.abs(res.e).max() < 1e-6
    # Without the feed-forward, the same PD visibly sags.
    sag = pidga.simulate(robot, pd, task)
    assert np.abs(sag.e).max() > 100 * max(np.abs(res.e).max(), 1e-9)


def test_pd_gravity_holds_ur5(ur5):
    _hold_pose(ur5)


def test_pd_gravity_holds_panda(panda):
    _hold_pose(panda)


def test_pd_gravity_holds_kinova_continuous(kinova):
    _hold_pose(kinova)


def test_continuous_error_is_angle_aware(kinova):
    # Target pi - 0.1 from -pi + 0.1 on a continuous joint is 0.2 rad away where the controller wraps.
    q0 = kinova.home.copy()
    j = int(np.flatnonzero(kinova.continuous)[0])
    q0[j] = -np.pi + 0.1
    target = q0.copy()
    target[j] = np.pi - 0.1
    step = pidga.Task.step(q0, target, 0.01)
    # ros2_control wraps the error (angle_wraparound); Drake's PidController (the paper law) does not.
    res = pidga.simulate(kinova, pidga.default_gains(kinova), step, pidga.PIDConfig(law="ros2-jtc"))
    assert res.e[0, 0, j] == pytest.approx(-0.2, abs=1e-9)
    res = pidga.simulate(kinova, pidga.default_gains(kinova), step)
    assert res.e[0, 0, j] == pytest.approx(2 * np.pi - 0.2, abs=1e-9)


def test_unstable_gains_diverge_with_finite_results(arm):
    wild = pidga.Gains.from_vector(np.array([[1e6, 0, 1e6, 1e6, 0, 1e6], PAPER_PID1]))
    res = pidga.simulate(arm, wild, pidga.paper_task(), pidga.PIDConfig(saturate=False))
    assert res.diverged.tolist() == [True, False]
    assert res.diverged_time[0] < 0.1
    for arr in (res.q, res.v, res.tau, res.e, res.ise, res.peak_tau):
        assert np.all(np.isfinite(arr))
    m = pidga.compute_metrics(res)
    row = m.row(0)
    # A diverged individual's ISE is reported apart (it stops at divergence), never as a cost.
    assert row["diverged"] is True and row["ise"] is None and np.isfinite(row["ise_until_divergence"])
    # The healthy individual is unaffected by its diverging neighbour.
    alone = pidga.simulate(
        arm, pidga.Gains.from_vector(PAPER_PID1), pidga.paper_task(), pidga.PIDConfig(saturate=False)
    )
    np.testing.assert_allclose(res.ise[1], alone.ise[0], rtol=1e-12)


def test_saturation_clips_at_effort_limit(ur5):
    task = step_task(ur5)  # a step saturates; the default smooth move need not
    big = pidga.Gains(kp=np.full((1, 6), 5000.0), ki=np.zeros((1, 6)), kd=np.full((1, 6), 50.0))
    res = pidga.simulate(ur5, big, task)
    assert np.all(np.abs(res.tau) <= ur5.effort_limit + 1e-9)
    assert np.any(np.isclose(np.abs(res.tau[0, 0]), ur5.effort_limit))


def test_anti_windup_reduces_overshoot_when_saturated(ur5):
    task = step_task(ur5)
    g = pidga.default_gains(ur5)
    g = pidga.Gains(kp=g.kp, ki=g.ki * 5, kd=g.kd)
    with_aw = pidga.compute_metrics(pidga.simulate(ur5, g, task))
    without = pidga.compute_metrics(pidga.simulate(ur5, g, task, pidga.PIDConfig(anti_windup=False)))
    assert with_aw.overshoot[0, 0] < without.overshoot[0, 0]


def test_control_period_holds_torque(arm):
    task = pidga.Task.step(pidga.paper_task().q0, pidga.paper_task().reference.target, 0.1)
    res = pidga.simulate(arm, pidga.Gains.from_vector(PAPER_PID1), task, pidga.PIDConfig(control_period=0.005))
    tau = res.tau[0, :, 0]
    assert np.all(tau[1:5] == tau[0]) and tau[5] != tau[0]
    with pytest.raises(pidga.ConfigError, match="control_period"):
        pidga.simulate(arm, pidga.Gains.from_vector(PAPER_PID1), task, pidga.PIDConfig(control_period=0.0015))


def test_tracking_references_run(ur5):
    q0 = ur5.home
    move = pidga.QuinticMove(q0, q0 + 0.3, move_time=1.0)
    sine = pidga.Sinusoid(q0, 0.1, 0.5)
    for ref in (move, sine):
        task = pidga.Task(q0=q0, reference=ref, duration=2.0)
        res = pidga.simulate(ur5, pidga.default_gains(ur5), task, pidga.PIDConfig(derivative="measurement"))
        assert not res.diverged[0]
        assert np.abs(res.e[0, -1]).max() < 0.05


def test_friction_slows_a_free_joint():
    xml = pidga.paper_robot().urdf_xml.replace(
        '<axis xyz="0 1 0"/>', '<axis xyz="0 1 0"/><dynamics damping="0.5" friction="0.3"/>'
    )
    damped = pidga.load_robot(xml)
    assert damped.damping.tolist() == [0.5, 0.5]
    zero = pidga.Gains.from_vector(np.zeros(6))
    task = pidga.Task.step([0.5, 0.0], [0.5, 0.0], 2.0)
    free = pidga.simulate(pidga.paper_robot(), zero, task)
    slowed = pidga.simulate(damped, zero, task)
    assert np.abs(slowed.v).max() < np.abs(free.v).max()
