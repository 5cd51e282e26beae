"""Ctrl-C within one very long generation is honoured within a slice, not after the generation."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import pidga
from pidga.tuning.tune import SERIAL_ROWS, make_cost


def test_sliced_generation_gives_the_same_costs():
    preset = pidga.paper_preset()
    config = pidga.TuneConfig(lower=preset.lower, upper=preset.upper, sim=pidga.SimConfig(dt=0.01))
    task = pidga.Task.step(preset.task.q0, preset.task.reference.target, 0.5)
    cost = make_cost(preset.robot, task, config)
    x = np.random.default_rng(0).uniform(0, 100, (SERIAL_ROWS + 7, 6))
    whole = np.concatenate([cost(x[:SERIAL_ROWS]), cost(x[SERIAL_ROWS:])])
    assert np.array_equal(cost(x), whole)


# Serial with Ctrl-C; on two threads (--workers auto's choice here) with SIGTERM (exit 128 + 15).
@pytest.mark.parametrize(("workers", "sig"), [("0", signal.SIGINT), ("2", signal.SIGTERM)])
def test_ctrl_c_in_a_long_generation_is_honoured_quickly(tmp_path, workers, sig):
    """A population of 200000 (or 10 million) was one compiled call per thread, deaf to signals."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "pidga.cli", "tune", "--population", "200000", "--generations", "2",
         "--duration", "1", "--workers", workers, "--out", str(tmp_path / "o")],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    # Into the first generation (200000 rollouts of 1 s: minutes): the simulator is prepared
    # right before it, whatever the machine's load made of the start-up.
    assert proc.stderr is not None
    seen = []
    while not any("preparing the simulator" in line for line in seen):
        line = proc.stderr.readline()
        assert line, f"the run ended before its search: {''.join(seen)}"
        seen.append(line)
    time.sleep(1.0)
    sent = time.monotonic()
    proc.send_signal(sig)
    _, rest = proc.communicate(timeout=120)
    err = "".join(seen) + rest
    waited = time.monotonic() - sent
    assert proc.returncode == 128 + sig, err
    assert waited < 30, f"the interrupt took {waited:.0f} s"
    assert "interrupted" in err
