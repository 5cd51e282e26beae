"""A damaged cached native library is rebuilt, not loaded (a truncated one killed the process
with SIGBUS; a foreign one gave a traceback)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from pidga.sim import native

PROBE = "from pidga.sim import native; print(native.status())"


@pytest.mark.parametrize("damage", ["truncate", "foreign"])
def test_a_damaged_cache_is_rebuilt(tmp_path, damage, monkeypatch, caplog):
    # The rebuild path runs as a user's would, up to the compiler: a stand-in writes the library
    # pidga built at the start of this session (a real build is ~8 s and is what every other
    # native test loads), so what is checked is the cache's side: the damage found before any
    # load (a truncated library loaded is a SIGBUS), the compiler asked for a fresh build into
    # the cache, the checksum written, and a new process loading the result.
    if not native.enabled():
        pytest.skip("no native batch dynamics here: " + native.status())
    built = native._build()
    cache = tmp_path / "cache"
    cache.mkdir()
    copy = cache / built.name
    shutil.copy(built, copy)
    shutil.copy(built.with_suffix(".sha256"), cache / built.with_suffix(".sha256").name)
    if damage == "truncate":
        copy.write_bytes(copy.read_bytes()[: copy.stat().st_size // 3])
    else:  # another valid shared library where pidga's should be
        copy.write_bytes(open(ctypes_library(), "rb").read())
    calls = []

    def compiler(command):
        out = Path(command[command.index("-o") + 1])
        calls.append(out)
        shutil.copy(built, out)
        return subprocess.CompletedProcess(command, 0, "", "")

    monkeypatch.setenv("PIDGA_CACHE_DIR", str(cache))
    monkeypatch.setattr(native, "_compile", compiler)
    with caplog.at_level("WARNING", logger=native.__name__):
        assert native._build() == copy
    assert "damaged (its checksum does not match); rebuilding it" in caplog.text
    assert len(calls) == 1 and calls[0].parent.parent == cache and calls[0].name == copy.name
    assert native._intact(copy, copy.with_suffix(".sha256"))
    assert not list(cache.glob("tmp*"))
    env = {**os.environ, "PIDGA_CACHE_DIR": str(cache), "PIDGA_NATIVE": "1"}
    done = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.startswith("on") and "rebuilding" not in done.stderr


def ctypes_library() -> str:
    import _ctypes

    return _ctypes.__file__


def test_sigterm_during_the_build_stops_the_compiler_and_leaves_no_folder(tmp_path):
    import signal
    import time

    if not native.enabled():
        pytest.skip("no native batch dynamics here: " + native.status())
    cache = tmp_path / "cache"
    env = {**os.environ, "PIDGA_CACHE_DIR": str(cache), "PIDGA_NATIVE": "1"}
    proc = subprocess.Popen([sys.executable, "-c", PROBE], env=env, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # fmt: skip
    deadline = time.monotonic() + 60
    while not any(cache.glob("tmp*")) and time.monotonic() < deadline:  # the compiler is running
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGTERM
    time.sleep(0.5)
    left = []  # any process still compiling into this cache (the driver, cc1plus, as, ld)?
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/cmdline", "rb") as f:
                    if str(cache).encode() in f.read():
                        left.append(entry)
            except OSError:
                pass
    assert not left, f"the compiler outlived pidga: {left}"
    assert not list(cache.glob("tmp*")), "a temporary build folder was left in the cache"
