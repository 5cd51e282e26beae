"""The stability margins a command asks for (``--min-phase-margin`` ...), shared by ``analyze``,
``simulate``, ``tune`` and ``verify``."""

from __future__ import annotations

import argparse
from typing import Any

from pidga.cli.options import parse_number
from pidga.exceptions import ConfigError


def add_margin_options(p: argparse.ArgumentParser) -> None:
    """The stability requirements, shared by ``analyze`` and ``tune``."""
    g = p.add_argument_group("stability margins (every joint's loop, at every analysed pose)")
    g.add_argument("--min-phase-margin", help="phase margin at least this [deg] (default 45)")
    g.add_argument("--min-gain-margin", help="upper gain margin at least this [dB] (default 6)")
    g.add_argument("--min-damping", help="damping ratio of every closed-loop pole at least this (default 0)")


def add_stability_option(p: argparse.ArgumentParser) -> None:
    """How the search treats stability (``tune``)."""
    p.add_argument(
        "--stability",
        choices=("margins", "poles", "off"),
        help="margins: the margins above are constraints of the search, individuals short of them "
        "or unstable are not simulated (the default, the paper's arm too); poles: only "
        "unstable individuals are skipped; off: every individual is simulated (the paper's study, as in "
        "pidga reproduce)",
    )


def requirements_from(args: argparse.Namespace) -> Any:
    """The margins asked for (the defaults of :class:`pidga.analysis.stability.Requirements`)."""
    from pidga.analysis.stability import Requirements

    given = {k: getattr(args, k, None) for k in ("min_phase_margin", "min_gain_margin", "min_damping")}
    values: dict[str, Any] = {
        k: parse_number(str(v), "--" + k.replace("_", "-")) for k, v in given.items() if v is not None
    }
    try:
        return Requirements(**values)
    except ConfigError as exc:
        raise ConfigError("--" + exc.field.replace("_", "-"), exc.problem) from None
