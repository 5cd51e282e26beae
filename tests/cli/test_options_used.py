"""Every command takes only the options it uses (each one is read when the command runs), and
``--help`` shows the common options first, the rest behind ``--help-all`` (issue 27 item 8)."""

from __future__ import annotations

import argparse
import contextlib
import io
import warnings

import pytest

from pidga.cli import build_parser, main

#: Options read only in another mode of the command (said in their help), and GA operator
#: parameters read only with their operator.
MODE_ONLY = {
    "help_all",
    "host",  # the live viewer (--view / no --html)
    "port",
    "overlay",  # tune: only with --view/--html
    "mutation_scale",  # --mutation gaussian
    "sbx_eta",  # --crossover sbx
}


class Recording(argparse.Namespace):
    """A namespace that remembers which options the command read."""

    def __init__(self, **kw: object) -> None:
        object.__setattr__(self, "_read", set())
        super().__init__(**kw)

    def __getattribute__(self, name: str) -> object:
        if not name.startswith("_"):
            object.__getattribute__(self, "_read").add(name)
        return object.__getattribute__(self, name)


def _unread(argv: list[str]) -> set[str]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices[argv[0]]
    dests = {a.dest for a in sub._actions if a.option_strings and a.dest != "help"}
    args = parser.parse_args(argv, namespace=Recording())
    object.__getattribute__(args, "_read").clear()
    args.command_line = "pidga " + " ".join(argv)
    with (
        warnings.catch_warnings(),
        contextlib.redirect_stdout(io.StringIO()),
        contextlib.redirect_stderr(io.StringIO()),
    ):
        warnings.simplefilter("ignore")
        assert args.func(args) in (0, 1)
    return dests - object.__getattribute__(args, "_read") - MODE_ONLY


def test_no_command_takes_an_option_it_never_reads(tmp_path):
    run = tmp_path / "run"
    commands = [
        ["tune", "--generations", "1", "--population", "6", "--out", str(run)],
        ["simulate", "--duration", "0.3"],
        ["view", "--html", str(tmp_path / "v.html"), "--duration", "0.3"],
        ["analyze"],
        ["export", "--results", str(run), "--format", "ros2-jtc", "--out", str(tmp_path / "c.yaml")],
        ["verify", "--duration", "0.3"],
        ["compare", "--budget", "20", "--seeds", "1", "--duration", "0.3", "--optimizers", "ga,cmaes,de,random"],
    ]
    unread = {argv[0]: _unread(argv) for argv in commands}
    assert all(not names for names in unread.values()), unread


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["simulate", "--holdout", "3"], "--holdout"),  # tune-only: it printed the whole table, then exit 2
        (["view", "--compare-nominal"], "--compare-nominal"),
        (["export", "--position-noise", "0.1"], "--position-noise"),
        (["export", "--threads", "2"], "--threads"),
        (["export", "--duration", "2"], "--duration"),
        (["verify", "--encoder-counts", "4096"], "--encoder-counts"),
        (["compare", "--baseline-from", "x.yaml"], "--baseline-from"),
    ],
)
def test_options_a_command_does_not_use_are_refused(capsys, argv, option):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "unrecognized arguments" in err and option in err


def test_help_shows_the_common_options_and_help_all_the_rest(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["tune", "--help"])
    short = capsys.readouterr().out
    assert len(short.splitlines()) < 110 and "--help-all" in short and "--crossover-prob" not in short
    assert short.index("robot and task") < short.index("search and stopping") < short.index("output")
    assert "viewer (pidga[viz])" not in short
    assert main(["tune", "--help-all"]) == 0
    full = capsys.readouterr().out
    assert "--crossover-prob" in full and "--position-noise" in full and len(full.splitlines()) > 250
    # --seed and --max-time are search options, not the GA's operators
    search = full[full.index("search and stopping") : full.index("genetic algorithm operators")]
    assert "--seed" in search and "--max-time" in search
