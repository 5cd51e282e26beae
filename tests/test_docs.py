"""The README's runnable blocks (a ``<!-- runnable -->`` line before the fence) run as written,
in order, in one scratch folder, with a short search budget added to each ``pidga tune``; each
exits 0, as the README says of them."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"<!-- runnable -->\n```(bash|python)\n(.*?)\n```", re.S)
#: Added to each `pidga tune` line that sets no budget of its own: seconds of search.
BUDGET = "--max-time 8"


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


def test_every_runnable_block_runs_as_documented(tmp_path):
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    for page, kind, body in runnable_blocks():
        if kind == "bash":
            argv = ["bash", "-euo", "pipefail", "-c", _budgeted(body)]
        else:
            argv = [sys.executable, "-c", body]
        done = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, (
            f"{page} {kind} block exits {done.returncode}:\n{done.stdout[-2000:]}\n{done.stderr[-3000:]}"
        )
    assert (tmp_path / "my-arm" / "report.html").is_file()
    assert "gains:" in (tmp_path / "controllers.yaml").read_text()
    assert (tmp_path / "ur5_jtc.yaml").is_file()
