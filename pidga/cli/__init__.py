"""The ``pidga`` command line: a thin layer over the library, one module per command.

Every user mistake becomes one line on stderr, ``pidga: error: ...``, and exit code 2;
``--debug`` shows the traceback instead. Shared option parsing lives in
:mod:`pidga.cli.options`; each command (``simulate``, ``tune``, ``reproduce``, ``view``) has
its module with an ``add_parser`` and a ``run``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .. import __version__
from ..exceptions import PidgaError
from . import compare, reproduce, simulate, tune, view

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The ``pidga`` argument parser with every command."""
    parser = argparse.ArgumentParser(prog="pidga", description="Tune robot joint PID gains with a genetic algorithm.")
    parser.add_argument("--version", action="version", version=f"pidga {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks instead of one-line errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for command in (simulate, tune, view, reproduce, compare):
        command.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 2 user error)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args))
    except PidgaError as exc:
        if args.debug:
            raise
        print(f"pidga: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pidga: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of our output went away (e.g. `| head`): not an error of ours.
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
