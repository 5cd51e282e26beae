"""``pidga report DIR``: rebuild a run's ``report.html`` from its ``results.json`` and figures."""

from __future__ import annotations

import argparse
from typing import Any


def run(args: argparse.Namespace) -> int:
    from pidga.outputs.report import write_report

    print(f"wrote {write_report(args.folder)}")
    return 0


def add_parser(sub: Any) -> None:
    p = sub.add_parser("report", help="rebuild report.html of a run from its results.json and figures")
    p.add_argument("folder", help="the run's folder (where results.json is)")
    p.set_defaults(func=run)
