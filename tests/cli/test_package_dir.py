"""A URDF of the user's whose ``package://`` meshes live elsewhere: ``--package-dir`` tells
pidga where, for the viewer and the replay; without it the note names the option."""

from __future__ import annotations

from pathlib import Path

from pidga.cli import main
from pidga.model.sources import example_robot


def _copy(tmp_path: Path) -> tuple[Path, str]:
    path, _, dirs, _ = example_robot("ur5")
    mine = tmp_path / "my_arm.urdf"
    mine.write_text(Path(path).read_text())
    share = next(d for d in dirs if Path(d, "example-robot-data").is_dir())
    return mine, share


def test_the_viewer_finds_the_meshes_in_the_package_dir(tmp_path, capsys):
    mine, share = _copy(tmp_path)
    html = tmp_path / "view.html"
    code = main(["view", "--robot", str(mine), "--html", str(html), "--duration", "0.3"])
    err = capsys.readouterr().err
    assert code == 2 and "--package-dir DIR" in err, err
    code = main(["view", "--robot", str(mine), "--package-dir", share, "--html", str(html), "--duration", "0.3"])
    assert code == 0, capsys.readouterr().err
    assert html.stat().st_size > 10_000


def test_a_package_dir_that_is_not_there_is_one_line(tmp_path, capsys):
    mine, _ = _copy(tmp_path)
    code = main(["simulate", "--robot", str(mine), "--package-dir", str(tmp_path / "nowhere"), "--duration", "0.1"])
    err = capsys.readouterr().err
    assert code == 2 and "nowhere: no such folder" in err and err.count("\n") == 1, err
