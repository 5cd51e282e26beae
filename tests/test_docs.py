"""The README's runnable blocks (a ``<!-- runnable -->`` line before the fence) run as written,
each in its own scratch folder (one test each, so they run side by side), with a short search
budget counted in generations (the same work on a fast or a loaded machine): added to each
``pidga tune`` line that sets none, and in place of a Python block's ``max_time=``; each exits
0, as the README says of them, and writes the files it names."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"<!-- runnable -->\n```(bash|python)\n(.*?)\n```", re.S)
#: Added to each `pidga tune` line that sets no budget of its own: generations of search.
BUDGET = "--generations 15"
#: In place of the seconds a Python block's ``max_time=`` gives.
PY_BUDGET = "max_generations=15"
#: Files a block that names them must leave, and a text each must hold.
WRITES = {"my-arm/report.html": "<html", "controllers.yaml": "gains:", "ur5_jtc.yaml": "gains:"}


def runnable_blocks() -> list[tuple[str, str, str]]:
    return [(page.name, kind, body) for page in PAGES for kind, body in BLOCK.findall(page.read_text())]


def _budgeted(body: str) -> str:
    lines = []
    for line in body.splitlines():
        code, _, comment = line.partition("  #")
        if re.match(r"\s*pidga tune\b", code) and "--max-time" not in code and "--generations" not in code:
            code = f"{code.rstrip()} {BUDGET}"
        lines.append(code.rstrip() + (f"  #{comment}" if comment else ""))
    return "\n".join(lines)


def test_the_readme_has_runnable_blocks():
    kinds = [kind for page, kind, _ in runnable_blocks() if page == "README.md"]
    assert "bash" in kinds and "python" in kinds


def test_every_file_the_checks_expect_is_named_by_a_block():
    bodies = "\n".join(body for _, _, body in runnable_blocks())
    assert all(path in bodies for path in WRITES)


@pytest.mark.parametrize(("page", "kind", "body"), runnable_blocks(), ids=lambda v: str(v)[:12].strip())
def test_every_runnable_block_runs_as_documented(page, kind, body, tmp_path):
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    if kind == "bash":
        argv = ["bash", "-euo", "pipefail", "-c", _budgeted(body)]
    else:
        argv = [sys.executable, "-c", re.sub(r"max_time=[0-9.]+", PY_BUDGET, body)]
    done = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, (
        f"{page} {kind} block exits {done.returncode}:\n{done.stdout[-2000:]}\n{done.stderr[-3000:]}"
    )
    for path, text in WRITES.items():
        if path in body:
            assert text in (tmp_path / path).read_text(), path
