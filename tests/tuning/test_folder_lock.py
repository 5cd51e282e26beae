"""Two runs into one folder: the second is refused in one line; a lock whose writer is gone is taken over."""

from __future__ import annotations

import os
import subprocess
import sys
import time

from pidga.cli import main
from pidga.tuning.folder import LOCK


def test_a_second_run_into_the_same_folder_is_refused(tmp_path, capsys):
    out = tmp_path / "run"
    first = subprocess.Popen(
        [sys.executable, "-m", "pidga.cli", "tune", "--generations", "400", "--out", str(out), "--quiet"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60
        while not (out / LOCK).exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert (out / LOCK).exists(), "the first run never took its folder"
        code = main(["tune", "--generations", "2", "--out", str(out)])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1
        assert f"is being written by another pidga run (process {first.pid})" in err[0]
    finally:
        first.terminate()
        first.wait(timeout=60)
    assert not (out / LOCK).exists()  # released on the way out, even when stopped by a signal
    assert (out / "results.json").exists()


def test_a_stale_lock_is_taken_over(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (out / LOCK).write_text(f"{dead.pid}\n")  # a run killed with -9 left it
    (out / ".results.json.abc.tmp").write_text("half")
    assert main(["tune", "--generations", "2", "--out", str(out)]) == 0
    assert not (out / LOCK).exists() and not (out / ".results.json.abc.tmp").exists()
    assert os.path.exists(out / "results.json")


def test_sigterm_while_the_outputs_are_written_leaves_them_whole(tmp_path):
    import signal

    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "pidga.cli", "tune", "--generations", "3", "--out", str(out), "--export", "ros2-jtc"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while not (out / "results.json").exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)  # results.json is there: the figures and the report are being written
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err  # killed outright it was -15, the report missing
    assert (out / "report.html").is_file() and (out / "results.json").is_file()
    assert "every output in" in err or "interrupted after generation" in err
    if "every output in" in err:  # what it says is complete is there, the export included
        assert (out / "joint_trajectory_controller.yaml").is_file(), sorted(p.name for p in out.iterdir())
