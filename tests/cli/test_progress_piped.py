"""A piped or logged run is not silent: plain progress lines on stderr within seconds."""

from __future__ import annotations

import subprocess
import sys
import threading
import time


def test_a_piped_tune_prints_progress_lines_within_5_s(tmp_path):
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "pidga.cli",
            "tune",
            "--robot",
            "ur5",
            "--generations",
            "4",
            "--out",
            str(tmp_path / "o"),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    seen: list[tuple[float, str]] = []
    start = time.monotonic()

    def read() -> None:
        assert proc.stderr is not None
        for line in proc.stderr:
            seen.append((time.monotonic() - start, line.rstrip("\n")))

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        proc.wait(timeout=240)
    finally:
        proc.kill()
    reader.join(timeout=5)
    lines = [text for _, text in seen]
    # The first line within 5 s: a status ("loading ur5 ...", once loading takes 2 s) or a generation.
    assert (
        seen
        and seen[0][0] < 5.0
        and seen[0][1].startswith(
            ("pidga: loading ur5", "pidga: ur5", "pidga: generation", "pidga: a generation costs")
        )
    )
    generations = [line for line in lines if line.startswith("pidga: generation ")]
    assert generations and "generation 4/4" in generations[-1] and "best" in generations[-1]
    assert not any("\r" in line or "\033" in line for line in lines)  # plain lines, no terminal codes


def test_tune_says_what_a_generation_costs_before_it_starts(capsys):
    from pidga.cli import main

    code = main(["tune", "--robot", "ur5", "--payload", "0:3", "--samples", "2", "--moves", "1",
                 "--generations", "1", "--population", "6", "--workers", "0"])  # fmt: skip
    err = capsys.readouterr().err
    # 2 tasks (nominal, 1 move) on 3 models (nominal + 2 drawn): 6 scenarios x 6 individuals
    assert code == 0 and "a generation costs at most 36 rollouts (6 individuals x 6 scenarios; racing" in err
    assert "s of simulation on one core" in err
    # Racing off: every individual on every scenario, said as such.
    code = main(["tune", "--robot", "ur5", "--payload", "0:3", "--samples", "2", "--moves", "1",
                 "--generations", "1", "--population", "6", "--workers", "2", "--every-scenario"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 0 and "at most 36 rollouts (6 individuals x 6 scenarios), about" in err
    assert "spread over 2 runners" in err
