"""Logs a user may give that are not what they should be: each is one line naming the file and
what is wrong (exit 2), never a traceback, a memory blow-up or a silently wrong fit."""

from __future__ import annotations

from pathlib import Path

import pytest

from pidga.cli import main

HEADER = "t,joint1.position,joint2.position,joint1.effort,joint2.effort\n"


def _rows(n: int = 50, effort: str = "1.0") -> str:
    return "".join(f"{k * 1e-3},{k * 1e-4},{-k * 1e-4},{effort},0.5\n" for k in range(n))


def _identify(path: Path, capsys) -> tuple[int, str]:
    code = main(["identify", "--log", str(path), "--out", str(path.parent / "out")])
    return code, capsys.readouterr().err


@pytest.mark.parametrize(
    ("text", "words"),
    [
        (HEADER + _rows(5) + "0.006,1,2,3\n" + _rows(5), "number of columns changed from 5 to 4 at data row 6"),
        (HEADER + _rows(5) + "0.006,1,2,3,4,5\n" + _rows(5), "number of columns changed from 5 to 6 at data row 6"),
        (HEADER + _rows(5) + "0.006,1,x,3,4\n", "could not convert string 'x' to float64 at data row 6"),
        (HEADER + _rows(60, "1e300"), "joint1's effort reaches 1e+300"),
        (HEADER.replace("t,", "time,") + _rows(20), "the first column must be 't'"),
    ],
)
def test_a_broken_csv_is_one_line(tmp_path, capsys, text, words):
    path = tmp_path / "log.csv"
    path.write_text(text)
    code, err = _identify(path, capsys)
    assert code == 2 and words in err and err.count("pidga: error:") == 1 and "Traceback" not in err, err
    assert not (tmp_path / "out").exists()


def test_a_bom_is_no_part_of_the_header(tmp_path, capsys):
    path = tmp_path / "log.csv"
    path.write_bytes(("\ufeff" + HEADER + _rows(20)).encode("utf-8"))
    code, err = _identify(path, capsys)
    assert "got '\\ufefft'" not in err and "first column" not in err


def test_a_device_is_not_read(capsys):
    code = main(["identify", "--log", "/dev/zero", "--out", "/tmp/pidga-never-written"])
    err = capsys.readouterr().err
    assert code == 2 and "/dev/zero is not a regular file" in err
    assert not Path("/tmp/pidga-never-written").exists()


def test_a_huge_armature_is_one_line(capsys):
    code = main(["simulate", "--armature", "1e300", "--duration", "0.1"])
    err = capsys.readouterr().err
    assert code == 2 and "armature must be a finite number >= 0 and at most 1e+06" in err and err.count("\n") == 1, err
