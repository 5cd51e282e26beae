"""A tuning run that owns its folder: checkpoints, exact resume, interrupts, results and figures.

:func:`pidga.tuning.tune.tune` drives the optimizer; a :class:`Run` gives it everything around the
search that a long job needs, the same from Python and from ``pidga tune``:

- after every generation the optimizer's state is written to ``OUT/checkpoint.json``
  (atomically), and progress callbacks are called;
- ``resume=True`` continues from that checkpoint to exactly the result of an uninterrupted
  run, and refuses a checkpoint whose configuration, task or URDF differ;
- the first SIGINT or SIGTERM stops the run after the current generation, with the best result
  so far and a checkpoint written (a second one stops at once);
- at the end ``OUT/results.json`` and the figures are written.
"""

from __future__ import annotations

import logging
import math
import signal
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pidga.exceptions import ConfigError, ResumeError
from pidga.model.urdf import couplers, root_link
from pidga.outputs.results import atomic_write_json, jsonable, package_versions, task_dict, urdf_hash
from pidga.tuning.checkpoint import FILENAME, check_identity, check_urdf, describe, load_checkpoint, save_checkpoint
from pidga.tuning.folder import check_out_dir, lock_folder
from pidga.tuning.record import tune_result_dict

_log = logging.getLogger(__name__)

#: Seconds between two checkpoint files during a run (a checkpoint of a long run is a large JSON
#: file; writing one after every generation of a few milliseconds would cost more than the
#: generation). A kill that gives the run no chance to write loses at most this much.
CHECKPOINT_EVERY_S = 1.0

if TYPE_CHECKING:
    from pidga.control.controller import Gains, PIDConfig
    from pidga.model.robot import Robot
    from pidga.optim.optimizer import Optimizer, OptimizerResult
    from pidga.sim.config import SimConfig
    from pidga.sim.task import Task
    from pidga.tuning.config import TuneConfig
    from pidga.tuning.record import TuneResult

Progress = Callable[["Optimizer"], object]


class Interrupts:
    """Turns the first SIGINT/SIGTERM into a request to stop after the current generation.

    Signal handlers can only be set from the main thread; elsewhere this does nothing.
    """

    def __init__(self, enabled: bool = True) -> None:
        self.enabled = enabled and threading.current_thread() is threading.main_thread()
        self.signal: int | None = None
        self._old: dict[int, Any] = {}

    def __enter__(self) -> Interrupts:
        if self.enabled:
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, _frame: Any) -> None:
        if self.signal is not None:
            raise KeyboardInterrupt  # a second signal: stop now
        self.signal = signum

    def __exit__(self, *exc: object) -> None:
        for sig, handler in self._old.items():
            signal.signal(sig, handler)
        self._old.clear()

    @property
    def requested(self) -> bool:
        return self.signal is not None

    @property
    def exit_code(self) -> int:
        """The shell's convention for a run stopped by a signal: 128 + its number."""
        return 128 + int(self.signal or 0)


class Run:
    """The folder, checkpoints, signals and progress of one tuning run.

    Args:
        out: Folder for ``checkpoint.json``, ``results.json`` and the figures; ``None`` keeps
            everything in memory (unless interrupted with ``interrupt_out`` set).
        options: The command-line options the run was started with, stored in the checkpoint
            and ``results.json`` so that ``pidga tune --resume`` can rebuild the run.
        interrupt_out: Where an interrupted run without ``out`` writes its checkpoint and
            results (the CLI uses ``pidga-tune-interrupted``).
        handle_signals: Catch SIGINT/SIGTERM (main thread only). Default: when there is a
            folder to write the checkpoint to.
        figures: Write the PNG figures beside ``results.json`` (needs matplotlib).
        replay: Write the Meshcat replay ``replay.html`` beside it (the robot needs geometry).
        command: The command line that started the run (stored in ``results.json``).
        progress: Callables run after every generation with the optimizer; one returning
            ``True`` stops the run.
        on_start: Callables run once, when every check has passed and the search begins.
    """

    def __init__(
        self,
        out: str | Path | None = None,
        *,
        options: dict[str, Any] | None = None,
        interrupt_out: str | Path | None = None,
        handle_signals: bool | None = None,
        figures: bool = True,
        progress: Sequence[Progress] = (),
        on_start: Sequence[Callable[[], object]] = (),
        replay: bool = True,
        command: str | None = None,
    ) -> None:
        self.out = None if out is None else check_out_dir(out)
        self.interrupt_out = None if interrupt_out is None else Path(interrupt_out)
        self.options = options
        self.figures = figures
        self.replay = replay
        self.command = command
        self.progress = list(progress)
        self.on_start = list(on_start)
        enabled = (self.out is not None or self.interrupt_out is not None) if handle_signals is None else handle_signals
        self.interrupts = Interrupts(enabled)
        self.identity: Any = None
        self.urdf_sha256 = ""
        self.limits: dict[str, Any] = {}
        self.robot_name = ""
        self.written: list[Path] = []
        self._last: dict[str, Any] | None = None
        #: Besides the optimizer, what else a resume must restore (a racing cost's active set).
        self.racing: Any = None
        self._racing_last: dict[str, Any] | None = None
        self._written_at = -math.inf  # when the run's folder last got a checkpoint (monotonic s)
        self._pending = False  # a recorded state is newer than the file
        self._finished = 0

    # --- the run's lifetime -------------------------------------------------------------------
    def __enter__(self) -> Run:
        if self.out is not None:
            self._lock = lock_folder(self.out)
        self.interrupts.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self.interrupts.__exit__(*exc)
        lock, self._lock = getattr(self, "_lock", None), None
        if lock is not None:
            lock.unlink(missing_ok=True)

    def begin(
        self, optimizer: Optimizer, robot: Robot, config: TuneConfig, task: Task, resume: bool, racing: Any = None
    ) -> None:
        """Record what the run computes; with ``resume``, restore ``optimizer`` (and ``racing``, a
        :class:`~pidga.tuning.racing.RacedCost`) from the checkpoint."""
        self.racing = racing
        self.identity = describe({"config": config, "task": task})
        armature = f"\n<!-- armature {robot.armature.tolist()!r} -->" if robot.armature.any() else ""
        self.urdf_sha256 = urdf_hash(robot.urdf_xml + armature)  # the model: URDF text and armature
        self.limits = jsonable(
            {
                "effort": robot.effort_limit,
                "velocity": robot.velocity_limit,
                "joint_types": list(robot.joint_types),
                "armature": robot.armature,
                "locked": dict(robot.locked),
                "couplers": couplers(robot.urdf_xml),
                "base": root_link(robot.urdf_xml),
            }  # fmt: skip
        )
        self.robot_name = robot.name
        if not resume:
            return
        if self.out is None:
            raise ConfigError("resume", "needs the run's folder (out=...)")
        data = load_checkpoint(self.out)
        check_urdf(data["urdf_sha256"], self.urdf_sha256, robot.source, self.out)
        check_identity(data["identity"], self.identity, self.out)
        stored = data["optimizer"]["name"]
        if stored != optimizer.name:
            raise ResumeError(f"{self.out / FILENAME}: the run used optimizer '{stored}', not '{optimizer.name}'")
        optimizer.restore(data["optimizer"]["state"])
        if racing is not None:
            if not isinstance(data.get("racing"), dict):
                raise ResumeError(f"{self.out / FILENAME}: the checkpoint lacks the racing state of its scenarios")
            racing.restore(data["racing"])

    def checkpoint(self, optimizer: Optimizer, directory: Path | None = None, force: bool = False) -> Path | None:
        """Record the state of ``optimizer`` (between generations) and write it into
        ``directory`` (given: always; default: the run's folder, at most every
        :data:`CHECKPOINT_EVERY_S` unless ``force``). The run's end, an interruption and a
        worker fault write the last recorded state whatever the time."""
        self._finished = optimizer.generation
        if (directory or self.out or self.interrupt_out) is None:
            return None  # nowhere to write it: skip the conversion
        self._last = {"name": optimizer.name, "state": optimizer.state()}
        self._racing_last = None if self.racing is None else self.racing.state()
        now = time.monotonic()
        if directory is None and not force and now - self._written_at < CHECKPOINT_EVERY_S:
            self._pending = True
            return None
        self._written_at, self._pending = now, False
        return self._write_checkpoint(directory or self.out)

    def _write_checkpoint(self, directory: Path | None) -> Path | None:
        if directory is None or self._last is None:
            return None
        data = {
            "options": self.options,
            "identity": self.identity,
            "urdf_sha256": self.urdf_sha256,
            "optimizer": self._last,
        }
        if self._racing_last is not None:
            data["racing"] = self._racing_last
        return save_checkpoint(directory, data)

    @property
    def finished(self) -> int:
        """Generations finished (and recorded for the checkpoint) so far."""
        return self._finished

    def fault(self, optimizer: Optimizer) -> str:
        """After a failed generation: make sure a checkpoint of the last good one exists and
        say where (for the one-line error)."""
        # The optimizer may have drawn the failed generation already: the checkpoint is the state
        # recorded after the last finished one, never the optimizer as it is now.
        directory = self.out or self.interrupt_out
        if self._finished == 0:
            return "no generation had finished, nothing to resume"
        if directory is None or self._last is None:
            return "no checkpoint was kept (give an output folder to make a run resumable)"
        if directory != self.out or self._pending:
            self._write_checkpoint(check_out_dir(directory))
            self._pending = False
        return (
            f"the checkpoint after generation {self._last['state'].get('generation', '?')} is in {directory}; "
            f"continue with: pidga tune --resume {directory}"
        )

    def after_generation(self, optimizer: Optimizer) -> bool:
        """Checkpoint, tell the progress callbacks; ``True`` when the run should stop now."""
        self.checkpoint(optimizer)
        stop = False
        for callback in self.progress:
            stop = (callback(optimizer) is True) or stop
        return stop or self.interrupts.requested

    def payload(self, result: TuneResult, config: TuneConfig, task: Task) -> dict[str, Any]:
        """``results.json``'s content: the result, the task, the configuration, versions."""
        payload = tune_result_dict(result)
        payload["task"] = task_dict(task, config.sim)
        payload["config"] = self.options if self.options is not None else self.identity["config"]
        # What `pidga export` and `pidga verify` need: the controller the gains were tuned for
        # and the URDF limits of the controlled joints (null: none).
        payload["controller"] = self.identity["config"]["controller"]
        payload["command"] = self.command
        payload["robot_name"] = self.robot_name
        payload["limits"] = self.limits
        payload["urdf_sha256"] = self.urdf_sha256
        payload["versions"] = package_versions()
        return payload

    def finish(
        self, result: TuneResult, optimizer: Optimizer, robot: Robot, config: TuneConfig, task: Task
    ) -> list[Path]:
        """Write ``results.json`` and the figures; an interrupted run without a folder goes to
        ``interrupt_out`` with its checkpoint."""
        out = self.out
        if out is None and result.interrupted and self.interrupt_out is not None:
            out = check_out_dir(self.interrupt_out)
            self._write_checkpoint(out)
        elif out is not None and self._pending:
            self._write_checkpoint(out)  # the last generation's state, whatever the time
            self._pending = False
        if out is None:
            return []
        payload = self.payload(result, config, task)
        labelled = [("tuned", result.best.gains)] + [(b.label, b.gains) for b in result.baselines]
        self.written = write_results(
            out,
            payload,
            robot,
            task,
            config.controller,
            config.sim,
            labelled,
            result.ga,
            self.figures,
            self.replay,
            config.robust,
        )
        return self.written


def write_results(
    out: str | Path,
    payload: dict[str, Any],
    robot: Robot,
    task: Task,
    controller: PIDConfig,
    sim: SimConfig,
    labelled: Sequence[tuple[str, Gains]],
    history: OptimizerResult | None,
    figures: bool = True,
    replay: bool = True,
    robust: Any = None,
) -> list[Path]:
    """``OUT/results.json``; with ``figures`` the response and convergence figures; with
    ``replay`` the Meshcat replay ``replay.html`` (when the robot has geometry); and always
    ``report.html`` (:mod:`pidga.outputs.report`), which shows them all."""
    from dataclasses import replace

    from pidga.control.controller import Gains
    from pidga.outputs.report import write_report
    from pidga.sim.simulate import simulate

    out = check_out_dir(out)
    written = [atomic_write_json(out / "results.json", payload)]
    res = None
    if figures or replay:
        gains = Gains.stack([g for _, g in labelled])
        res = simulate(robot, gains, task, controller, replace(sim, record=True))
    if figures:
        written += _figures(out, res, labelled, history, str(payload.get("optimizer") or "ga"))
        if robust is not None and getattr(robust, "active", False):
            written += _scenario_figure(out, robot, task, controller, sim, labelled[0][1], robust)
    if replay:
        written += _replay(out, robot, res, labelled, task)
    written.append(write_report(out))
    return written


def _figures(
    out: Path, res: Any, labelled: Sequence[tuple[str, Gains]], history: OptimizerResult | None, method: str
) -> list[Path]:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        _log.warning("matplotlib not installed, no figures (pip install matplotlib)")
        return []
    from pidga.outputs.plots import Run as PlotRun
    from pidga.outputs.plots import save_report_figures

    runs = [PlotRun(label, res, i) for i, (label, _) in enumerate(labelled)]
    return save_report_figures(out, runs, history, method)


def _scenario_figure(
    out: Path, robot: Robot, task: Task, controller: Any, sim: Any, gains: Any, robust: Any
) -> list[Path]:
    """``scenarios.png``: the tuned gains on every model variant of the nominal task, as a band."""
    from dataclasses import replace

    from pidga.outputs.plots import plot_scenario_band, save_figure
    from pidga.sim.simulate import simulate
    from pidga.tuning.scenarios import draw, variant_robot

    nominal = [s for s in draw(robot, task, robust.space) if s.name.startswith(("nominal task", "task 1,"))]
    results = [
        simulate(variant_robot(robot, s.variant), gains, s.task, controller, replace(sim, record=True)) for s in nominal
    ]
    worst = max(range(len(results)), key=lambda i: float(results[i].ise[0]))
    names = [s.name.split(", ", 1)[-1] for s in nominal]
    return [save_figure(plot_scenario_band(results, names, worst), out / "scenarios.png")]


def _replay(out: Path, robot: Robot, res: Any, labelled: Sequence[tuple[str, Gains]], task: Task) -> list[Path]:
    """``replay.html``, or a note saying why there is none (no meshcat, no geometry)."""
    from pidga.exceptions import PidgaError

    try:
        from pidga.outputs.viewer import Rollout, export_html

        rollouts = [Rollout(label, res, i) for i, (label, _) in enumerate(labelled)]
        return [export_html(out / "replay.html", robot, rollouts, getattr(task.reference, "target", None))]
    except (PidgaError, ImportError) as exc:
        _log.warning("no replay.html (%s)", exc)
        return []
