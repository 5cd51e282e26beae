"""Edge inputs of the faults issue: each gives one clear line (or a documented behaviour)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest

import pidga
from pidga.cli import main

GOOD_LINK = '<link name="{n}"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'  # noqa: E501


def chain(depth: int) -> str:
    links = "".join(GOOD_LINK.format(n=f"l{i}") for i in range(depth + 1))
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/><axis xyz="0 0 1"/>'
        f'<origin xyz="0 0 0.1"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>'
        for i in range(depth)
    )
    return f'<robot name="r">{links}{joints}</robot>'


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    "xml,needle",
    [
        (chain(1).replace('name="l1"', 'name="l0"', 1), "two <link> elements named 'l0'"),
        (chain(2).replace('<child link="l2"/>', '<child link="l1"/>'), "child of two joints"),
        (chain(1).replace("</robot>", GOOD_LINK.format(n="stray") + "</robot>"), "2 root links"),
        (chain(1).replace('<limit lower="-1" upper="1" effort="10" velocity="1"/>', ""), "has no <limit>"),
        (chain(1005), "deeper than 1000 links"),
        (chain(1).replace('izz="0.01"', 'izz="0.05"', 1), "physically impossible inertia"),
    ],
)
def test_urdf_structure_is_checked_before_the_parsers(tmp_path, capsys, xml, needle):
    path = tmp_path / "r.urdf"
    path.write_text(xml)
    code, _, err = run(capsys, "simulate", "--robot", str(path))
    assert code == 2 and needle in err and err.count("\n") == 1, err


def test_urdf_c_messages_stay_off_the_terminal(tmp_path, capfd):
    path = tmp_path / "r.urdf"
    path.write_text(chain(2))
    assert main(["simulate", "--robot", str(path), "--json"]) == 0
    assert "Error" not in capfd.readouterr().err


def test_argparse_mistakes_are_one_line(capsys):
    code, _, err = run(capsys, "simulate", "--no-such-option")
    assert code == 2 and err.startswith("pidga: error:") and err.count("\n") == 1 and "usage" not in err
    assert main(["simulate", "--integrator", "leapfrog"]) == 2
    assert capsys.readouterr().err.count("\n") == 1


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["simulate", "--q0=" + "-" * 300 + "1,0"], "too long"),
        (["simulate", "--dt", "+".join(["1"] * 50_000)], "too long"),
        (["simulate", "--dt", "1e-300"], "needs about"),
        (["simulate", "--duration", "1e9"], "needs about"),
        (["tune", "--population", "1000000000", "--generations", "1"], "--population: a population of"),
        (["simulate", "--joints", ""], "names no joint"),
        (["tune", "--bounds", "kp=0:1,kp=0:2", "--generations", "1"], "given twice"),
        (["simulate", "--control-period", "6"], "longer than the horizon"),
        (["tune", "--mutation-prob", "7", "--generations", "1"], "--mutation-prob:"),
        (["view", "--port", "99999"], "1-65535"),
        (["tune", "--resume", ""], "must name the folder"),
    ],
)
def test_bad_values_are_one_line(capsys, argv, needle):
    code, _, err = run(capsys, *argv)
    assert code == 2 and needle in err and err.count("\n") == 1, err


def test_unusable_output_paths_are_refused_before_the_work(tmp_path, capsys):
    afile = tmp_path / "file"
    afile.write_text("x")
    for argv in (
        ["tune", "--out", str(afile)],
        ["tune", "--out", str(afile / "sub")],
        ["reproduce", "--out", str(afile)],
        ["tune", "--html", str(tmp_path)],
        ["tune", "--out", "/proc/pidga-test"],
    ):
        start = time.monotonic()
        code, _, err = run(capsys, *argv)
        assert code == 2 and err.count("\n") == 1, (argv, err)
        assert time.monotonic() - start < 5  # refused before any tuning


@pytest.mark.parametrize(
    "make",
    [
        lambda: pidga.Gains.from_vector(["a"] * 6),
        lambda: pidga.Gains.from_vector(None),
        lambda: pidga.Gains.from_vector([1j] * 6),
        lambda: pidga.Gains.from_vector(np.zeros((0, 6))),
        lambda: pidga.GAConfig(tolerance="1e-6"),
        lambda: pidga.GAConfig(target_cost="x"),
        lambda: pidga.TuneConfig(np.zeros((2, 3)), np.ones((2, 3)), seed=-1),
        lambda: pidga.GeneticAlgorithm(np.zeros(2), np.ones(2)).restore({"generation": 1}),
    ],
)
def test_library_values_raise_pidga_errors(make):
    with pytest.raises(pidga.PidgaError):
        make()


def test_numpy_scalars_are_accepted():
    assert pidga.Task.step([0, 0], [1, 1], np.float32(1.0)).duration == 1.0
    assert pidga.GAConfig(population=np.int64(20)).population == 20
    assert pidga.SimConfig(dt=np.float64(0.002)).dt == 0.002


def test_wild_gains_are_flagged_and_never_look_better(arm, capsys):
    code, out, err = run(capsys, "simulate", "--gains=-100,0,0,-100,0,0", "--json")
    data = json.loads(out)
    assert code == 3 and data["diverged"] is True and data["ise"] is None  # 3: nothing stayed stable
    notes = [line.strip() for line in err.split("pidga: warning: ")[1:]]
    assert "diverged" in err and data["warnings"] == notes
    assert "diverged" in notes[0] and "given gains are UNSTABLE" in notes[1]
    # Said once ("given gains", not "given gains gains"), with the key the JSON really has.
    assert "gains gains" not in err and "ise_until_divergence" in notes[0] and "ise_until_divergence" in data
    res = pidga.simulate(arm, pidga.Gains.from_vector([-100, 0, 0, -100, 0, 0]), pidga.paper_task())
    assert res.diverged[0] and np.abs(res.q).max() <= 3 * 2 * np.pi + 1.0  # stopped near its limits
    first = pidga.simulate(
        arm, pidga.Gains.from_vector([1e9, 0, 1e9] * 2), pidga.paper_task(), pidga.PIDConfig(saturate=False)
    )
    assert first.diverged[0] and pidga.compute_metrics(first).row(0)["ise"] is None


def test_floating_bases_and_mimic_joints_are_said():
    with pytest.warns(pidga.PidgaWarning, match="floating base"):
        robot = pidga.load_robot("solo12")
    assert any("welds its root link" in w for w in robot.warnings)
    mimic = chain(2).replace("</joint></robot>", '<mimic joint="j0"/></joint></robot>')
    with pytest.warns(pidga.PidgaWarning, match="mimics 'j0'"):
        pidga.load_robot(mimic)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pidga.load_robot("ur5")  # an ordinary arm: nothing to say


def test_meshcat_listens_on_loopback_only():
    psutil = pytest.importorskip("psutil")
    from pidga.outputs.meshcat_server import MeshcatServer

    with MeshcatServer() as server:
        proc = psutil.Process(server.process.pid)
        listening = [c.laddr.ip for c in proc.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
        log = server.log_path
    assert listening and set(listening) <= {"127.0.0.1"}, listening
    assert not log.exists()  # a clean stop leaves no log behind


@pytest.mark.parametrize("delay", [0.3, 0.8])
def test_ctrl_c_while_starting_is_never_lost(tmp_path, delay):
    cmd = [sys.executable, "-m", "pidga.cli", "tune", "--generations", "30", "--workers", "0", "--out", str(tmp_path)]
    # Ctrl-C as on a terminal, even when the suite runs as a background job (SIGINT ignored).
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "Traceback" not in err and "interrupted" in err


def test_resume_cleans_stale_temporaries_and_keeps_the_elapsed_time(tmp_path, capsys):
    out = tmp_path / "run"
    code, _, _ = run(capsys, "tune", "--generations", "3", "--workers", "0", "--quiet", "--out", str(out))
    assert code == 0
    first = json.loads((out / "results.json").read_text())
    (out / ".results.json.abc.tmp").write_text("half")
    time.sleep(0.2)
    code, _, _ = run(capsys, "tune", "--resume", str(out), "--quiet")
    again = json.loads((out / "results.json").read_text())
    assert code == 0 and not list(out.glob(".*.tmp"))
    assert again["elapsed"] >= first["elapsed"] - 0.5 and again["best"] == first["best"]


def test_resume_accepts_the_same_numbers_spelt_otherwise(tmp_path, capsys):
    out = tmp_path / "run"
    run(capsys, "tune", "--generations", "2", "--workers", "0", "--quiet", "--q0", "pi,pi/2", "--out", str(out))
    code, _, err = run(capsys, "tune", "--resume", str(out), "--q0", "3.141592653589793,1.5707963267948966")
    assert code == 0, err


def test_a_huge_comment_is_read_whole_and_quietly(capfd):
    xml = chain(2).replace('<robot name="r">', '<robot name="r"><!--' + "x" * 11_000_000 + "-->")
    robot = pidga.load_robot(xml)
    assert robot.n == 2
    captured = capfd.readouterr()
    assert "Comment too big" not in captured.out + captured.err


def test_a_cluster_that_lost_its_workers_is_one_error_not_a_hang_at_shutdown(tmp_path, monkeypatch, capsys):
    """Seen on a real Dask cluster (127.0.0.1, workers killed mid-run): the run raised its
    no-live-worker error, then waited forever in Dask's ``executor.shutdown(wait=True)`` for the
    futures no worker would run. After a fault the executor is shut down without waiting."""
    import threading
    from concurrent.futures import Future

    import pidga.cli.tune as cli_tune
    import pidga.tuning.waiting as waiting

    class Deserted:
        pidga_workers = 2

        def __init__(self) -> None:
            self.pidga_live_workers = lambda: 0
            self.released = threading.Event()

        def submit(self, fn, *args):
            return Future()

        def shutdown(self, wait: bool = True) -> None:
            if wait:  # Dask's: until every future is done, and none ever will be
                self.released.wait()

    monkeypatch.setattr(waiting, "WORKER_WAIT_S", 0.5)
    monkeypatch.setattr(waiting, "POLL_S", 0.05)
    executor = Deserted()
    monkeypatch.setattr(cli_tune, "make_executor", lambda *a, **k: (executor, None, 2))
    box: dict[str, int] = {}

    def run() -> None:
        box["code"] = main(["tune", "--duration", "0.3", "--generations", "3", "--out", str(tmp_path / "run")])

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(30.0)
    executor.released.set()
    assert not thread.is_alive(), "the command waited on the executor after the fault"
    err = capsys.readouterr().err
    assert box["code"] != 0 and "no live worker" in err
