"""How pidga is found once installed: a folder named pidga beside the user, the shipped arm."""

from __future__ import annotations

import subprocess
import sys
from importlib import resources
from pathlib import Path

import pidga
from pidga.cli import main, shadow

ROOT = Path(__file__).resolve().parents[1]


def _clone_parent(tmp_path: Path) -> Path:
    """A folder holding a clone of pidga named pidga: no __init__.py at its top."""
    clone = tmp_path / "pidga"
    (clone / "pidga").mkdir(parents=True)
    (clone / "README.md").write_text("# pidga\n")
    return tmp_path


def test_a_folder_named_pidga_in_the_working_directory_does_not_shadow_the_install(tmp_path):
    """Issue 27 item 7: from a clone's parent, ``python -c 'import pidga'`` imported the clone
    as an empty namespace package (setuptools' editable import hook is asked after every
    sys.path folder). The install is now a plain path (or a regular package in a wheel)."""
    where = _clone_parent(tmp_path)
    code = "import pidga; print(pidga.__file__); print(pidga.tune.__module__)"
    done = subprocess.run([sys.executable, "-c", code], cwd=where, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    first, module = done.stdout.split()
    assert Path(first).resolve() == Path(pidga.__file__).resolve()
    assert module == "pidga.tuning.tune"


def test_a_shadowing_folder_is_said_by_the_command(tmp_path, monkeypatch, capsys):
    """An install that the folder does shadow (here: this Python's path without the project
    folder, as an older editable install's import hook was) is said in one warning line."""
    where = _clone_parent(tmp_path)
    others = [p for p in sys.path[1:] if Path(p or ".").resolve() != ROOT]
    assert shadow.shadowing_folder(where, others) == where / "pidga"
    assert shadow.shadowing_folder(where) is None  # this install: the package wins
    assert shadow.shadowing_folder(ROOT, others) is None  # inside a clone: the source package itself
    (tmp_path / "pidga" / "__init__.py").write_text("")
    assert shadow.shadowing_folder(where, others) is None  # a regular package is the user's own

    (tmp_path / "pidga" / "__init__.py").unlink()
    monkeypatch.chdir(where)
    monkeypatch.setattr(sys, "path", [sys.path[0], *others])
    assert main(["report", str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("pidga: warning: Python started in ") and "empty 'pidga' package" in err[0], err
    assert err[1].startswith("pidga: error: "), err


def test_the_paper_arm_ships_as_package_data():
    """``pidga/robots`` is a link to ``urdf/``: the wheel's package data is the repository's arm."""
    assert (ROOT / "pidga" / "robots").resolve() == (ROOT / "urdf").resolve()
    shipped = resources.files("pidga.robots").joinpath("two_link_arm.urdf")
    assert shipped.is_file()
    assert shipped.read_text() == (ROOT / "urdf" / "two_link_arm.urdf").read_text()
