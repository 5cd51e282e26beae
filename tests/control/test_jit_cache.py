"""Compiled kernels are cached per version of all their sources, not per file."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numba

import pidga
from pidga.control import jit_cache


def test_a_change_to_any_compiled_module_moves_the_cache(tmp_path):
    package = Path(pidga.__file__).parent
    copy = tmp_path / "pidga"
    for sub in jit_cache.COMPILED:
        shutil.copytree(package / sub, copy / sub, ignore=shutil.ignore_patterns("__pycache__"))
    before = jit_cache.source_key(copy)
    assert before == jit_cache.source_key(package)
    # An inlined function's file changes (not the file of the kernel that inlines it).
    stage_law = copy / "control" / "controller.py"
    stage_law.write_text(stage_law.read_text() + "\n# changed\n")
    assert jit_cache.source_key(copy) != before
    assert numba.config.CACHE_DIR.endswith(f"numba-{before}")


def test_a_users_numba_cache_dir_is_left_alone(tmp_path):
    code = "import numba, pidga.control; print(numba.config.CACHE_DIR)"
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "mine"), "PATH": "/usr/bin:/bin"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == str(tmp_path / "mine")


def test_an_unwritable_cache_falls_back_to_the_temporary_folder(tmp_path, monkeypatch):
    """A service account whose home cannot be written: numba's cache goes under the system's
    temporary folder instead of failing every kernel ('no locator available')."""
    from pidga.control import jit_cache

    blocker = tmp_path / "not-a-folder"
    blocker.write_text("a file where the cache folder would be")
    monkeypatch.setattr(jit_cache, "cache_dir", lambda: blocker / "pidga")
    monkeypatch.setattr("tempfile.gettempdir", lambda: str(tmp_path / "tmp"))
    folder = jit_cache.writable_cache("numba-test")
    assert folder.is_dir() and str(folder).startswith(str(tmp_path / "tmp"))
