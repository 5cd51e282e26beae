"""How close a batched rollout gets to Pinocchio's own cost, measured in one run.

For each case (model, batch B), on the same model and the same number of steps:
  (a) floor:  pin.abaInParallel on a batch of B, nothing else;
  (b) pidga:  pidga.simulate of B gain sets (record off, ISE accumulated), as the tuner calls it;
  (c) naive:  one individual at a time, pin.aba per step in Python with a numpy PID.
Ratios: floor_ratio = b / a (1.0 is the floor), naive_speedup = c / b; both at pidga's
default thread count for the batch (``--threads N`` to force one). With the native batch
dynamics (pidga.native) also native_floor_ratio = b / (the native ABA alone, from one compiled
loop) and native_floor_vs_pin_floor = that floor / a. Also the speedup of two
local Dask workers over serial evaluation of a UR5 population of 200, the wall time of a GA
tuning run on the paper's arm against generations x population x the floor's rollout cost,
and the contention and core-scaling figures of ``benchmarks/contention.py``.

Usage: python benchmarks/bench_rollout.py [--json] [--repeats N] [--steps N] [--threads N] [--quick]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

import numpy as np
import pinocchio as pin
from contention import median_time  # noqa: E402  (one timer for both benchmarks: warm-up, then the median)
from numba import njit

import pidga
from pidga.sim import native
from pidga.sim.dynamics import BatchDynamics, default_threads
from pidga.tuning.presets import PAPER_PID1


def floor_fn(robot: pidga.Robot, B: int, steps: int, threads: int | None = None):
    dyn = BatchDynamics(robot.model, B, threads=threads)
    rng = np.random.default_rng(0)
    q = robot.to_pin_q(rng.uniform(-1, 1, (B, robot.n)))
    v, tau, a = rng.normal(size=(B, robot.n)), rng.normal(size=(B, robot.n)), np.empty((B, robot.n))

    def run() -> None:
        for _ in range(steps):
            pin.abaInParallel(dyn.threads, dyn._pool, q.T, v.T, tau.T, a.T)

    return run


@njit(nogil=True)
def _native_loop(aba, handle, steps, q, v, tau, a):  # pragma: no cover - compiled
    B = q.shape[0]
    for _ in range(steps):
        aba(handle, B, q.ctypes.data, v.ctypes.data, tau.ctypes.data, a.ctypes.data)


def native_floor_fn(robot: pidga.Robot, B: int, steps: int):
    """The native library's ABA alone, ``steps`` calls from one compiled loop: what a rollout
    on the native batch dynamics cannot go below."""
    batch, (aba, _) = native.batch(robot.model), native.functions()
    rng = np.random.default_rng(0)
    q = np.ascontiguousarray(robot.to_pin_q(rng.uniform(-1, 1, (B, robot.n))))
    v, tau, a = rng.normal(size=(B, robot.n)), rng.normal(size=(B, robot.n)), np.empty((B, robot.n))
    return lambda: _native_loop(aba, batch.handle, steps, q, v, tau, a)


def floor(robot: pidga.Robot, B: int, steps: int, repeats: int) -> float:
    return median_time(floor_fn(robot, B, steps), repeats)


def paired(fa, fb, repeats: int) -> tuple[float, float, float]:
    """Median times of a and b and the median of their per-round ratio b/a, timed in turns
    so that machine noise hits both alike."""
    fa(), fb()
    ta, tb, ratios = [], [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fa()
        t1 = time.perf_counter()
        fb()
        t2 = time.perf_counter()
        ta.append(t1 - t0)
        tb.append(t2 - t1)
        ratios.append((t2 - t1) / (t1 - t0))
    return statistics.median(ta), statistics.median(tb), statistics.median(ratios)


def population(robot: pidga.Robot, B: int) -> pidga.Gains:
    base = (
        np.array(PAPER_PID1)
        if robot.n == 2 and robot.name == "two_link_arm"
        else pidga.default_gains(robot).to_vector()[0]
    )
    return pidga.Gains.from_vector(base * np.random.default_rng(1).uniform(0.5, 1.5, (B, base.size)), robot.n)


def task_for(robot: pidga.Robot, steps: int, dt: float) -> pidga.Task:
    preset = pidga.paper_preset() if robot.name == "two_link_arm" else pidga.robot_preset(robot)
    return pidga.Task.step(preset.task.q0, preset.task.reference.target, steps * dt)


#: Every sensor and actuator model on: noise, a 4096-count encoder, velocity by differencing,
#: a one-period delay, a 5 ms torque lag and a rate limit.
HARDWARE = pidga.PIDConfig(
    sensors=pidga.SensorConfig(
        position_noise=1e-4, velocity_noise=1e-3, encoder_counts=4096, velocity="difference", delay=1
    ),
    actuator=pidga.ActuatorConfig(lag=0.005, torque_rate=1e4),
)


def pidga_fn(
    robot: pidga.Robot, B: int, steps: int, dt: float = 1e-3, controller: pidga.PIDConfig | None = None, **sim: object
):
    gains, task = population(robot, B), task_for(robot, steps, dt)
    cfg = pidga.SimConfig(dt=dt, record=False, integrals=("ise",), **sim)  # type: ignore[arg-type]
    return lambda: pidga.simulate(robot, gains, task, controller, config=cfg)


def naive(robot: pidga.Robot, B: int, steps: int, repeats: int, dt: float = 1e-3) -> float:
    """What a user would write first: a Python loop per individual and per step."""
    gains, task = population(robot, B), task_for(robot, steps, dt)
    model, data = robot.model, robot.model.createData()
    target = task.reference.target

    def run() -> None:
        for b in range(B):
            kp, ki, kd = gains.kp[b], gains.ki[b], gains.kd[b]
            q, v, z, ise = task.q0.copy(), np.zeros(robot.n), np.zeros(robot.n), 0.0
            for _ in range(steps):
                e = target - q
                tau = np.clip(kp * e + ki * z - kd * v, -robot.effort_limit, robot.effort_limit)
                z += e * dt
                ise += float(e @ e) * dt
                v = v + pin.aba(model, data, q, v, tau) * dt
                q = q + v * dt

    return median_time(run, max(1, repeats // 2))


def dask_speedup(B: int, steps: int, repeats: int) -> dict[str, float]:
    """Two local Dask workers against serial evaluation of one UR5 generation."""
    from distributed import Client, LocalCluster

    from pidga.tuning.config import TuneConfig
    from pidga.tuning.objective import Objective
    from pidga.tuning.tune import make_cost

    robot = pidga.load_robot("ur5")
    preset = pidga.robot_preset(robot)
    task = task_for(robot, steps, 1e-3)
    x = population(robot, B).to_vector()
    serial_1 = make_cost(robot, task, TuneConfig(preset.lower, preset.upper, sim=pidga.SimConfig(threads=1)))
    serial_2 = make_cost(robot, task, TuneConfig(preset.lower, preset.upper, sim=pidga.SimConfig(threads=2)))
    t_serial_1 = median_time(lambda: serial_1(x), repeats)
    t_serial_2 = median_time(lambda: serial_2(x), repeats)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            dist = make_cost(
                robot, task, TuneConfig(preset.lower, preset.upper), client.get_executor(pure=False), chunks=2
            )
            t_dask = median_time(lambda: dist(x), repeats)
            same = bool(np.array_equal(dist(x), serial_1(x)))
    del Objective
    return {
        "serial_1thread_s": t_serial_1,
        "serial_2threads_s": t_serial_2,
        "dask_2workers_s": t_dask,
        "dask_speedup_ur5_b200": t_serial_1 / t_dask,
        "dask_vs_threaded_serial": t_serial_2 / t_dask,
        "dask_same_costs": same,
    }


def scenario_case(steps: int, repeats: int, variants: int = 16, B: int = 20) -> dict[str, float]:
    """A scenario batch against the bare ABA cost of its rows: ``variants`` UR5 models (payload
    0-3 kg, masses 0.9-1.1) x B individuals, pidga's robust cost (each variant's rows with its
    own model pool) against ``abaInParallel`` on each variant's B rows, per step."""
    from pidga.tuning.objective import Objective
    from pidga.tuning.robust import RobustConfig, RobustCost
    from pidga.tuning.scenarios import ScenarioSpace, draw, variant_robot

    ur5 = pidga.load_robot("ur5")
    task = task_for(ur5, steps, 1e-3)
    space = ScenarioSpace(payload=(0.0, 3.0), mass_scale=(0.9, 1.1), samples=variants - 1)
    scenarios = draw(ur5, task, space)
    sim = pidga.SimConfig(record=False, integrals=("ise",))
    cost = RobustCost(ur5, scenarios, RobustConfig(space), pidga.PIDConfig(), sim, Objective())
    x = population(ur5, B).to_vector()
    floors = [floor_fn(variant_robot(ur5, s.variant), B, steps) for s in scenarios]

    def bare() -> None:
        for run in floors:
            run()

    a, b, ratio = paired(bare, lambda: cost.rows(x), repeats)
    return {f"floor_ratio_ur5_s{variants}_b{B}": ratio, f"scenario_batch_s_ur5_s{variants}_b{B}": b}


def reproduce_time(generations: int) -> dict[str, float]:
    """Wall time of a paper tuning run against generations x population x floor rollout cost."""
    from pidga.optim.ga import GAConfig
    from pidga.tuning.config import TuneConfig
    from pidga.tuning.tune import tune

    preset = pidga.paper_preset()
    cfg = TuneConfig(preset.lower, preset.upper, ga=GAConfig(max_generations=generations, stall_generations=0))
    t0 = time.perf_counter()
    result = tune(preset, cfg)
    wall = time.perf_counter() - t0
    per_rollout = floor(preset.robot, 20, 5000, 3) / 20
    ideal = result.ga.evaluations * per_rollout
    return {
        "tune_paper_wall_s": wall,
        "tune_paper_floor_s": ideal,
        "tune_paper_ratio": wall / ideal,
        "tune_generations": generations,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--threads", type=int, default=None, help="per-step ABA threads (default: pidga's rule)")
    ap.add_argument("--quick", action="store_true", help="fewer repeats, no Dask, no tuning run, no contention")
    args = ap.parse_args(argv)
    repeats = 3 if args.quick else args.repeats
    arm, ur5 = pidga.paper_robot(), pidga.load_robot("ur5")
    out: dict[str, object] = {"steps": args.steps, "repeats": repeats, "threads": {}}
    rows = []
    for label, robot, B in (("2link", arm, 20), ("2link", arm, 200), ("ur5", ur5, 200)):
        a, b, ratio = paired(
            floor_fn(robot, B, args.steps, args.threads), pidga_fn(robot, B, args.steps, threads=args.threads), repeats
        )
        c = naive(robot, B, args.steps, repeats) if B == 200 else float("nan")
        key = f"{label}_b{B}"
        out["threads"][key] = args.threads or default_threads(B, robot.model.nv)  # type: ignore[index]
        out[f"floor_ratio_{key}"] = ratio
        out[f"floor_us_per_step_{key}"] = a / args.steps * 1e6
        if native.enabled() and not args.threads:
            n_floor, _, n_ratio = paired(native_floor_fn(robot, B, args.steps), pidga_fn(robot, B, args.steps), repeats)
            out[f"native_floor_ratio_{key}"] = n_ratio
            out[f"native_floor_vs_pin_floor_{key}"] = n_floor / a
        out[f"pidga_us_per_individual_step_{key}"] = b / args.steps / B * 1e6
        if B == 200:
            out[f"naive_speedup_{key}"] = c / b
        rows.append((key, a / args.steps * 1e6, b / args.steps * 1e6, ratio, c / b if B == 200 else None))
        if B == 200:
            _, _, hw_ratio = paired(
                floor_fn(robot, B, args.steps, args.threads),
                pidga_fn(robot, B, args.steps, controller=HARDWARE, threads=args.threads),
                repeats,
            )
            out[f"floor_ratio_{key}_hw"] = hw_ratio
    out.update(scenario_case(args.steps, repeats))
    if not args.quick:
        out.update(dask_speedup(200, args.steps, repeats))
        out.update(reproduce_time(50))
        from contention import measure

        out.update(measure(max(3, repeats // 2), args.steps, 120.0))
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"{'case':<12} {'floor us/step':>14} {'pidga us/step':>14} {'b/a':>7} {'c/b':>8}")
    for key, a_us, b_us, ratio, speed in rows:
        print(f"{key:<12} {a_us:>14.1f} {b_us:>14.1f} {ratio:>7.3f} {speed if speed is None else round(speed, 1)!s:>8}")
    for k, v in out.items():
        if k.startswith(("dask", "serial", "tune")):
            print(f"{k}: {v:.4g}" if isinstance(v, float) else f"{k}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
