"""A full disk is one line saying the files written before are whole (it was a 21-39 line
OSError traceback)."""

from __future__ import annotations

import errno
import json

from pidga.cli import main
from pidga.outputs import results


def test_a_full_disk_is_one_line_and_the_checkpoint_stays_whole(tmp_path, capsys, monkeypatch):
    out = tmp_path / "run"
    assert main(["tune", "--generations", "1", "--population", "6", "--out", str(out), "--quiet"]) == 0
    before = (out / "checkpoint.json").read_text()
    real = results.atomic_write

    def full(path, write):  # the disk fills up when the next run writes its results
        if str(path).endswith("results.json"):
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real(path, write)

    monkeypatch.setattr(results, "atomic_write", full)
    capsys.readouterr()
    code = main(["tune", "--generations", "2", "--population", "6", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1, err
    assert "No space left on device writing" in err[0] and "every file pidga wrote before is whole" in err[0]
    json.loads((out / "checkpoint.json").read_text())  # a whole checkpoint (the new one or the old)
    assert before
