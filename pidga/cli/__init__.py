"""The ``pidga`` command line: a thin layer over the library, one module per command.

Every user mistake becomes one line on stderr, ``pidga: error: ...``, and exit code 2;
``--debug`` shows the traceback instead. Exit code 1 is ``pidga verify``'s FAIL; 3
(:data:`pidga.cli.codes.NOTHING_STABLE`) a run in which no gain set stayed stable (the tuned gains diverged,
or the simulated ones did); 130/143 an interrupted run. Shared option parsing lives in
:mod:`pidga.cli.options`; each command (``simulate``, ``tune``, ``reproduce``, ``view``) has
its module with an ``add_parser`` and a ``run``.

Layer 7, the top: may import every other part of pidga; nothing imports it.
"""

from __future__ import annotations

import argparse
import logging
import re
import sys
from collections.abc import Sequence
from typing import NoReturn

from pidga.cli import analyze, compare, excite, export, identify, report, reproduce, simulate, tune, verify, view
from pidga.exceptions import PidgaError

__all__ = ["build_parser", "main"]


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage mistake is one line (``pidga: error: ...``, exit 2); the usage
    block is for ``--help``."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"pidga: error: {message}{self._suggestion(message)} (see 'pidga {self._command()}--help')\n")

    def _suggestion(self, message: str) -> str:
        """``; did you mean --robot?`` for a mistyped option (difflib over this command's own)."""
        import difflib

        if not message.startswith("unrecognized arguments:"):
            return ""
        subs = {
            name: sub for action in self._actions if isinstance(action, argparse._SubParsersAction)
            for name, sub in action.choices.items()
        }  # fmt: skip  # the top-level parser reports a subcommand's unknown options
        command = next((w for w in getattr(self, "words", []) if w in subs), None)
        parsers = [subs[command]] if command else [self, *subs.values()]

        def options(ps: list[argparse.ArgumentParser]) -> list[str]:
            return sorted({o for p in ps for action in p._actions for o in action.option_strings if o[:2] == "--"})

        known = options(parsers)
        hints, elsewhere = [], []
        for word in message.split(":", 1)[1].split():
            if word.startswith("--"):
                given = word.split("=", 1)[0]
                others = [name for name, sub in subs.items() if name != command and given in options([sub])]
                close = difflib.get_close_matches(given, known, n=1, cutoff=0.6)
                if command and others and given not in known:
                    elsewhere.append(f"{given} is an option of pidga {', '.join(others)}, not of {command}")
                elif close and close[0] != given:
                    hints.append(f"{given} -> {close[0]}")
        text = f"; did you mean {', '.join(hints)}?" if hints else ""
        return text + "".join(f"; {e}" for e in elsewhere)

    def _command(self) -> str:
        words = self.prog.split()[1:]
        if not words:  # the top-level parser: the command the user typed, when there is one
            subs = [a for a in self._actions if isinstance(a, argparse._SubParsersAction)]
            words = [next((w for w in getattr(self, "words", []) if subs and w in subs[0].choices), "")]
        return " ".join(words) + " " if any(words) else ""


#: Fields of the library's configurations whose command-line option is not their name with
#: hyphens (``crossover_prob`` is ``--crossover-prob``; these are the others).
OPTION_OF_FIELD = {
    "max_generations": "--generations",
    "generations": "--generations",
    "blend.alpha": "--blend-alpha",
    "sbx.eta": "--sbx-eta",
    "polynomial.eta": "--mutation-eta",
    "gaussian.scale": "--mutation-scale",
    "tournament.size": "--tournament-size",
    "sigma0": "--sigma0",
    "f": "--de-f",
    "cr": "--de-cr",
    "lag": "--actuator-lag",
    "objective": "--objective",
}


def _in_cli_words(exc: PidgaError, parser: argparse.ArgumentParser) -> str:
    """The error as the user typed it: a configuration field named by its option."""
    from pidga.exceptions import ConfigError

    text = str(exc)
    if isinstance(exc, ConfigError) and not exc.field.startswith(("-", "/")):
        options = {opt for action in parser._actions for opt in action.option_strings}
        for sub in parser._actions:
            for choice in getattr(sub, "choices", None) or {}:
                if isinstance(sub.choices, dict):
                    options |= {o for a in sub.choices[choice]._actions for o in a.option_strings}
        option = OPTION_OF_FIELD.get(exc.field, "--" + exc.field.replace("_", "-"))
        if option in options:
            text = f"{option}: {exc.problem}"
    return text


class _Version(argparse.Action):
    """``--version``: pidga's version and whether the native batch dynamics is in use (built on
    first use, so only asked for here)."""

    def __call__(self, parser: argparse.ArgumentParser, *args: object, **kwargs: object) -> None:
        from pidga.outputs.results import package_versions
        from pidga.sim import native

        print(f"pidga {package_versions()['pidga']}\nnative batch dynamics: {native.status()}")
        parser.exit()


#: Option groups ``--help`` leaves to ``--help-all`` (the common ones come first, alone).
ADVANCED = (
    "controller",
    "sensors and actuator",
    "genetic algorithm operators",
    "other search methods",
    "distributed evaluation",
    "objective and bounds",
    "stability",
    "scenarios and constraints",
    "export",
)


def _short_help(sub: argparse.ArgumentParser) -> None:
    """Hide the advanced groups of ``sub`` from ``--help``, saying how many and where they are."""
    hidden = 0
    command = sub.prog.split()[-1]
    own = {"analyze": ("stability",), "export": ("export",)}.get(command, ())  # what the command is about
    for group in sub._action_groups:
        if group.title and group.title.startswith(ADVANCED) and not group.title.startswith(own):
            for action in group._group_actions:
                action.help = argparse.SUPPRESS
                hidden += 1
    if hidden:
        groups = ", ".join(g for g in ADVANCED if _has(sub, g) and not g.startswith(own))
        more = f"{hidden} more options ({groups}): pidga {command} --help-all"
        sub.epilog = ((sub.epilog + "\n") if sub.epilog else "") + more


def _has(sub: argparse.ArgumentParser, title: str) -> bool:
    return any(g.title and g.title.startswith(title) and g._group_actions for g in sub._action_groups)


def build_parser(full_help: bool = False) -> argparse.ArgumentParser:
    """The ``pidga`` argument parser with every command (``full_help``: every option in
    ``--help``, as ``--help-all`` asks)."""
    parser = _Parser(prog="pidga", description="Tune robot joint PID gains with a genetic algorithm.")
    parser.add_argument("--version", action=_Version, nargs=0, help="show the version and the native dynamics' status")
    parser.add_argument("--debug", action="store_true", help="show tracebacks instead of one-line errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for command in (simulate, tune, view, reproduce, compare, export, verify, analyze, report, identify, excite):
        command.add_parser(sub)
    for command_parser in sub.choices.values():
        command_parser.add_argument("--help-all", action="help", help="show every option, the advanced groups too")
        if not full_help:
            _short_help(command_parser)
    return parser


#: A value that starts with a minus and is a number or a comma list of them (``-1,0,2e-3``):
#: argparse reads it as an unknown option unless glued to its option with ``=``.
_NEGATIVE_VALUE = re.compile(r"^-\.?\d[\d.eE+-]*(,\s*-?\.?\d[\d.eE+-]*)*$")


def glue_negative_values(words: list[str]) -> list[str]:
    """``--gains -1,2,3`` as ``--gains=-1,2,3`` (every option that takes a value: a negative
    number after it is its value, not an option)."""
    out: list[str] = []
    for word in words:
        if out and out[-1].startswith("--") and "=" not in out[-1] and _NEGATIVE_VALUE.match(word):
            out[-1] = f"{out[-1]}={word}"
        else:
            out.append(word)
    return out


class _Notes(logging.Handler):
    """The library's log records (``logging.getLogger("pidga")``) as ``pidga: note: ...`` lines
    on whatever ``sys.stderr`` is when they are emitted."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            print(f"pidga: note: {record.getMessage()}", file=sys.stderr)
        except Exception:  # a closed or broken stderr never turns a note into an error
            self.handleError(record)


def _show_notes() -> None:
    """The command shows the library's notes (INFO and up): once per process."""
    logger = logging.getLogger("pidga")
    if not any(isinstance(h, _Notes) for h in logger.handlers):
        logger.addHandler(_Notes())
    logger.setLevel(min(logger.getEffectiveLevel(), logging.INFO))


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 2 user error)."""
    import warnings

    _show_notes()

    from pidga import startup
    from pidga.exceptions import PidgaWarning

    early = startup.pending()
    if early is not None:
        startup.release_quietly()
        print("pidga: interrupted while starting; nothing was run", file=sys.stderr)
        return 128 + early

    warnings.simplefilter("ignore", PidgaWarning)  # printed as one 'pidga: warning:' line each
    words = glue_negative_values(list(sys.argv[1:] if argv is None else argv))
    argv = words
    parser = build_parser(full_help="--help-all" in words)
    parser.words = words  # type: ignore[attr-defined]  # which command a mistyped option belongs to
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a usage mistake (already one line on stderr)
        return int(exc.code or 0) if not isinstance(exc.code, str) else 2
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    from pidga.cli import shadow

    shadowed = shadow.warning()
    if shadowed:
        print(f"pidga: warning: {shadowed}", file=sys.stderr)
    import shlex

    args.command_line = shlex.join(["pidga", *(sys.argv[1:] if argv is None else [str(a) for a in argv])])
    try:
        return int(args.func(args))
    except PidgaError as exc:
        if args.debug:
            raise
        print(f"pidga: error: {_in_cli_words(exc, parser)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        early = startup.pending()
        startup.release_quietly()
        print("pidga: interrupted" + (" while starting; nothing was run" if early else ""), file=sys.stderr)
        return 128 + (early or 2)
    except OSError as exc:
        import errno

        if isinstance(exc, BrokenPipeError):
            # The reader of our output went away (e.g. `| head`): not an error of ours.
            import os

            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return 0
        if args.debug:
            raise
        user = (errno.EACCES, errno.EPERM, errno.EISDIR, errno.ENOTDIR, errno.EEXIST, errno.ENOENT, errno.ENAMETOOLONG)
        if exc.errno in user:
            # A path the user gave that cannot be read or written as asked: their mistake, one line.
            where = f": {exc.filename}" if exc.filename else ""
            print(f"pidga: error: {exc.strerror or exc}{where}", file=sys.stderr)
            return 2
        if exc.errno not in (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EIO):
            raise
        where = f" writing {exc.filename}" if exc.filename else ""
        print(f"pidga: error: {exc.strerror or exc}{where}; every file pidga wrote before is whole (written "
              "atomically): free space and run again (a tune: pidga tune --resume DIR)", file=sys.stderr)  # fmt: skip
        return 1
