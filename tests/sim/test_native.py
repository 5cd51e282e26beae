"""The native batch dynamics: Pinocchio's numbers bit for bit, whole rollouts, threads, fallback."""

from __future__ import annotations

import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pinocchio as pin
import pytest

import pidga
from pidga.sim import native
from pidga.sim.dynamics import BatchDynamics
from pidga.sim.threads import is_thread_pool, run_on_threads, thread_pool
from pidga.tuning.config import TuneConfig
from pidga.tuning.distributed import DistributedCost, local_pool, uses_threads
from pidga.tuning.objective import Objective
from pidga.tuning.tune import make_cost

needs_native = pytest.mark.skipif(
    not native.enabled() and os.environ.get("PIDGA_REQUIRE_NATIVE") != "1", reason=f"native: {native.status()}"
)

LINK = (
    '<link name="{n}"><inertial><origin xyz="0.02 -0.01 0.15"/><mass value="{m}"/>'
    '<inertia ixx="0.02" iyy="0.025" izz="0.015" ixy="0.001" ixz="-0.002" iyz="0.0005"/></inertial></link>'
)
#: A chain whose axes pinocchio cannot align with x, y or z: revolute, prismatic, continuous.
SKEW = (
    '<robot name="skew">'
    + "".join(LINK.format(n=f"l{i}", m=1.0 + i) for i in range(4))
    + '<joint name="a" type="revolute"><parent link="l0"/><child link="l1"/><axis xyz="0 0.6 0.8"/>'
    '<origin xyz="0 0 0.3" rpy="0.1 0.2 0.3"/><limit lower="-2" upper="2" effort="50" velocity="3"/></joint>'
    '<joint name="b" type="prismatic"><parent link="l1"/><child link="l2"/><axis xyz="0.48 0.6 0.64"/>'
    '<origin xyz="0.1 0 0.3"/><limit lower="-0.2" upper="0.2" effort="80" velocity="1"/></joint>'
    '<joint name="c" type="continuous"><parent link="l2"/><child link="l3"/><axis xyz="0.8 0 0.6"/>'
    '<origin xyz="0 0.1 0.2"/><limit effort="30" velocity="3"/></joint>'
    "</robot>"
)


def test_native_is_required_where_ci_asks_for_it():
    if os.environ.get("PIDGA_REQUIRE_NATIVE") == "1":
        assert native.enabled(), native.status()
    assert native.status().split()[0] in ("on", "off", "unavailable")


@needs_native
@pytest.mark.parametrize("name", ["paper", "ur5", "panda", "kinova", "skew"])
def test_native_aba_and_gravity_equal_pinocchio_bit_for_bit(name, rng):
    robot = pidga.paper_robot() if name == "paper" else pidga.load_robot(SKEW if name == "skew" else name)
    model = robot.model
    if name == "skew":
        kinds = {model.joints[i].shortname() for i in range(1, model.njoints)}
        assert {"JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"} <= kinds
    batch = native.batch(model)
    assert batch is not None
    B = 7
    q = robot.to_pin_q(rng.uniform(-1, 1, (B, robot.n)))
    v, tau = np.ascontiguousarray(rng.normal(size=(B, model.nv))), np.ascontiguousarray(rng.normal(size=(B, model.nv)))
    aba, gravity = native.functions()
    got, got_g = np.zeros((B, model.nv)), np.zeros((B, model.nv))
    aba(batch.handle, B, q.ctypes.data, v.ctypes.data, tau.ctypes.data, got.ctypes.data)
    gravity(batch.handle, B, q.ctypes.data, got_g.ctypes.data)
    data = model.createData()
    for i in range(B):  # pin.aba's own convention differs in the last bits; the values agree
        np.testing.assert_allclose(got[i], pin.aba(model, data, q[i], v[i], tau[i]), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(got_g[i], pin.computeGeneralizedGravity(model, data, q[i]), rtol=1e-12, atol=1e-12)
    pool, expected = pin.ModelPool(model, 1), np.zeros((B, model.nv))
    pin.abaInParallel(1, pool, q.T, v.T, tau.T, expected.T)
    np.testing.assert_array_equal(got, expected)  # what the Python loop calls: identical


def test_a_joint_the_native_model_does_not_hold_falls_back():
    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    assert native.model_arrays(model) is None
    assert native.batch(model) is None
    assert BatchDynamics(model, 3).native is None


ROLLOUTS = [
    ("euler", {}),
    ("euler", {"gravity_feedforward": True}),
    ("euler", {"control_period": 0.003}),
    ("rk4", {}),
    ("rk4", {"gravity_feedforward": True}),
    ("rk4", {"control_period": 0.002}),
]


@needs_native
@pytest.mark.parametrize(("integrator", "pid"), ROLLOUTS)
@pytest.mark.parametrize("name", ["paper", "kinova"])
def test_native_rollouts_equal_the_python_loop_bit_for_bit(name, integrator, pid, arm, kinova, rng):
    robot = arm if name == "paper" else kinova
    step = pidga.Task.step([3.1, 1.6], [1.6, 3.1], 0.25)
    task = step if name == "paper" else pidga.default_task(robot, duration=0.25)
    base = pidga.default_gains(robot).to_vector()[0]
    gains = pidga.Gains.from_vector(base * rng.uniform(0.3, 3.0, (6, base.size)), robot.n)
    controller = pidga.PIDConfig(**pid)
    config = pidga.SimConfig(integrator=integrator, record=True)
    assert BatchDynamics(robot.model, 6).native is not None
    fast = pidga.simulate(robot, gains, task, controller, config)
    previous = native.use(False)
    try:
        assert BatchDynamics(robot.model, 6).native is None
        slow = pidga.simulate(robot, gains, task, controller, config)
    finally:
        native.use(previous)
    for key in ("q", "v", "tau", "e", "command", "ise", "diverged", "diverged_time"):
        np.testing.assert_array_equal(getattr(fast, key), getattr(slow, key), err_msg=key)
    for key in fast.integrals:
        np.testing.assert_array_equal(fast.integrals[key], slow.integrals[key])


@needs_native
def test_sensor_and_actuator_models_natively_equal_the_python_loop(ur5, rng):
    task = pidga.default_task(ur5, duration=0.2)
    gains = pidga.Gains.from_vector(pidga.default_gains(ur5).to_vector() * rng.uniform(0.5, 2, (4, 18)), 6)
    hardware = pidga.PIDConfig(
        sensors=pidga.SensorConfig(
            encoder_counts=4096, velocity="difference", delay=2, position_noise=1e-4, noise_seed=3
        ),
        control_period=0.002,
    )
    fast = pidga.simulate(ur5, gains, task, hardware)
    previous = native.use(False)
    try:
        slow = pidga.simulate(ur5, gains, task, hardware)
    finally:
        native.use(previous)
    np.testing.assert_array_equal(fast.q, slow.q)
    np.testing.assert_array_equal(fast.ise, slow.ise)


@needs_native
@pytest.mark.parametrize("chunks", [None, 1, 2, 3, 7, 23])
def test_thread_chunks_give_the_serial_costs(arm, rng, chunks):
    preset = pidga.paper_preset()
    task = pidga.Task.step(preset.task.q0, preset.task.reference.target, 0.5)
    config = TuneConfig(preset.lower, preset.upper)
    x = rng.uniform(0, 100, (23, 6))
    serial = make_cost(arm, task, config)(x)
    pool = thread_pool(2)
    try:
        assert is_thread_pool(pool) and not is_thread_pool(ThreadPoolExecutor(1))
        cost = make_cost(arm, task, config, pool, chunks)
        spread = cost.cost  # behind the slicing of huge generations
        assert isinstance(spread, DistributedCost) and spread.local and spread.workers == 2
        np.testing.assert_array_equal(cost(x), serial)
    finally:
        pool.shutdown()


def test_run_on_threads_keeps_the_order_and_raises_what_a_job_raises():
    pool = thread_pool(3)
    try:
        assert run_on_threads(pool, [lambda i=i: i * i for i in range(10)]) == [i * i for i in range(10)]
        seen: list[str] = []
        order = [3, 1, 0, 2]
        out = run_on_threads(pool, [lambda i=i: i for i in range(4)], order=order, then=lambda: seen.append("then"))
        assert out == [0, 1, 2, 3] and seen == ["then"]

        def bad() -> int:
            raise ValueError("job 3")

        with pytest.raises(ValueError, match="job 3"):
            run_on_threads(pool, [lambda: 1, lambda: 2, bad, lambda: 4])
    finally:
        pool.shutdown()


@needs_native
def test_local_pool_is_threads_with_the_native_dynamics(arm):
    sim = pidga.SimConfig()
    assert uses_threads(arm, sim)
    assert not uses_threads(arm, pidga.SimConfig(threads=2))  # per-step OpenMP: the Python loop
    pool = local_pool(arm, sim, 2)
    try:
        assert is_thread_pool(pool)
    finally:
        pool.shutdown()
    previous = native.use(False)
    try:
        assert not uses_threads(arm, sim)
    finally:
        native.use(previous)


@needs_native
def test_robust_cost_on_threads_equals_serial(ur5, rng):
    from pidga.tuning.robust import RobustConfig, RobustCost
    from pidga.tuning.scenarios import ScenarioSpace, draw

    space = ScenarioSpace(payload=(0.0, 2.0), samples=3, seed=4)
    task = pidga.default_task(ur5, duration=0.2)
    scenarios = draw(ur5, task, space)
    x = pidga.default_gains(ur5).to_vector() * rng.uniform(0.5, 2, (5, 18))
    args = (RobustConfig(space=space), pidga.PIDConfig(), pidga.SimConfig(record=False), Objective())
    serial = RobustCost(ur5, scenarios, *args)(x)
    pool = thread_pool(2)
    try:
        np.testing.assert_array_equal(RobustCost(ur5, scenarios, *args, executor=pool)(x), serial)
    finally:
        pool.shutdown()


def test_without_a_compiler_everything_still_runs(tmp_path):
    """A fresh cache and a compiler that fails: one status line, the Python loop, same numbers."""
    code = (
        "import numpy as np, pidga\n"
        "from pidga.sim import native\n"
        "arm = pidga.paper_robot()\n"
        "r = pidga.simulate(arm, pidga.Gains.from_vector(np.array([[30, 20, 12, 32, 30, 22.0]]), 2),"
        " pidga.Task.step([3.1, 1.6], [1.6, 3.1], 0.2))\n"
        "print(native.status()); print(repr(float(r.ise[0])))\n"
    )
    import numba

    # A fresh cache for the native build; the compiled kernels of this process's cache (a fresh
    # numba cache only compiles them again, seconds that test nothing here).
    env = {**os.environ, "PIDGA_CACHE_DIR": str(tmp_path / "cache"), "CXX": "false",
           "NUMBA_CACHE_DIR": str(numba.config.CACHE_DIR)}  # fmt: skip
    env.pop("PIDGA_NATIVE", None)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    status, ise = done.stdout.strip().splitlines()
    assert status.startswith("unavailable (the C++ build failed") and "pin.abaInParallel is used instead" in status
    assert list((tmp_path / "cache").glob("*.failed"))  # not retried by every later process
    arm = pidga.paper_robot()
    here = pidga.simulate(arm, pidga.Gains.from_vector(np.array([[30, 20, 12, 32, 30, 22.0]]), 2),
                          pidga.Task.step([3.1, 1.6], [1.6, 3.1], 0.2))  # fmt: skip
    assert float(ise) == float(here.ise[0])


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_reused_rollouts_equal_fresh_ones(ur5, rng, integrator):
    from pidga.sim.simulate import Rollouts, advance, finish

    task = pidga.default_task(ur5, duration=0.2)
    config = pidga.SimConfig(integrator=integrator, record=False)
    controller = pidga.PIDConfig(saturate=False, sensors=pidga.SensorConfig(delay=1))
    kept = Rollouts(ur5, task, controller, config)
    first = None
    for generation in range(3):  # the last one diverges on purpose: huge gains
        scale = 1e4 if generation == 2 else 1.0
        x = pidga.default_gains(ur5).to_vector() * rng.uniform(0.3, 3.0, (5, 18)) * scale
        gains = pidga.Gains.from_vector(x, 6)
        r = kept.prepare(gains)
        first = first or r
        assert r is first  # the same arrays, started over
        reused = finish(advance(r))
        fresh = pidga.simulate(ur5, gains, task, controller, config)
        np.testing.assert_array_equal(reused.ise, fresh.ise)
        np.testing.assert_array_equal(reused.diverged, fresh.diverged)
    assert reused.diverged.any()
    other = kept.prepare(pidga.Gains.from_vector(x[:3], 6))
    assert other is not first and other.B == 3  # another batch size: a new rollout
    recording = Rollouts(ur5, task, controller, pidga.SimConfig(record=True))
    assert recording.prepare(gains) is not recording.prepare(gains)  # a result keeps its trajectories


def test_thread_pool_is_an_executor_that_shuts_down():
    pool = thread_pool(3)
    assert pool.submit(pow, 2, 10).result(timeout=10) == 1024
    failing = pool.submit(int, "x")
    with pytest.raises(ValueError):
        failing.result(timeout=10)
    pool.shutdown()
    with pytest.raises(RuntimeError, match="shut down"):
        pool.submit(int, "1")
