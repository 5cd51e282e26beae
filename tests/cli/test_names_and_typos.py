"""A robot name that is also a folder here, and a mistyped option: each one line that says what
to do."""

from __future__ import annotations

from pidga.cli import main


def test_a_name_that_is_also_a_folder_is_an_error_naming_both(tmp_path, monkeypatch, capsys):
    (tmp_path / "ur5").mkdir()
    monkeypatch.chdir(tmp_path)
    code = main(["simulate", "--robot", "ur5", "--duration", "0.1"])
    err = capsys.readouterr().err
    assert code == 2 and "is both an example-robot-data robot and a folder here" in err and "./ur5" in err


def test_a_mistyped_option_gets_a_suggestion(capsys):
    code = main(["simulate", "--robt", "ur5"])
    err = capsys.readouterr().err
    assert code == 2 and "did you mean --robt -> --robot?" in err and err.count("\n") == 1


def test_the_package_says_it_is_typed():
    from pathlib import Path

    import pidga

    assert (Path(pidga.__file__).parent / "py.typed").is_file()


def test_an_option_of_another_command_says_whose_it_is(capsys):
    """`--force` belongs to export, identify and excite: `pidga tune --force` says so, and never
    "did you mean --force -> --force"."""
    code = main(["tune", "--force"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "--force is an option of pidga export" in err and "not of tune" in err and "-> --force" not in err
    assert "(see 'pidga tune --help')" in err
