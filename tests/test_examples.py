"""The example scripts run (with few generations)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.mark.parametrize(
    "name,args",
    [("tune_paper_arm.py", ["3"]), ("tune_ur5_point_to_point.py", ["2"]), ("tune_ur5_with_payload.py", ["2"])],
)
def test_example_runs(name, args):
    out = subprocess.run([sys.executable, str(EXAMPLES / name), *args], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "ISE" in out.stdout or "cost" in out.stdout or "held-out" in out.stdout


def test_tune_and_view_writes_html(tmp_path):
    pytest.importorskip("meshcat")
    html = tmp_path / "replay.html"
    script = (EXAMPLES / "tune_and_view.py").read_text().replace("max_generations=60", "max_generations=2")
    path = tmp_path / "example.py"
    path.write_text(script)
    out = subprocess.run([sys.executable, str(path), str(html)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert html.stat().st_size > 100_000
