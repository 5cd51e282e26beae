"""Boxes kept on disk between runs (pidga.tuning.stored): read back equal, recomputed when the
file is bad or any source it is computed from changes, off with PIDGA_CACHE=0."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import pidga
from pidga.control import jit_cache
from pidga.tuning import bounds as module
from pidga.tuning import stored


@pytest.fixture
def store(tmp_path, monkeypatch):
    """An empty cache, and no box kept in this process's memory."""
    monkeypatch.setenv("PIDGA_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("PIDGA_CACHE", raising=False)
    monkeypatch.setattr(module, "_CACHE", type(module._CACHE)())
    return tmp_path / "cache" / module.STORE


def _files(store: Path) -> list[Path]:
    return sorted(store.glob("*.json")) if store.is_dir() else []


def _not_computed(*args, **kwargs):
    raise AssertionError("computed although a whole box was stored")


def test_a_box_is_read_back_from_disk_equal_to_the_one_computed(store, monkeypatch):
    robot = pidga.load_robot("ur5")
    computed = module.physical_bounds(robot)
    (path,) = _files(store)
    module._CACHE.clear()  # a new process: nothing in memory
    with monkeypatch.context() as m:
        m.setattr(module, "_physical_bounds", _not_computed)
        again = module.physical_bounds(pidga.load_robot("ur5"))
    for name in ("lower", "upper", "inertia"):
        np.testing.assert_array_equal(getattr(again, name), getattr(computed, name))
        assert not getattr(again, name).flags.writeable
    assert again.why == computed.why and again.period == computed.period
    # Other physics is another file, not the stored box.
    heavy = pidga.load_robot("ur5")
    heavy.model.armature = np.full(heavy.n, 0.2)
    assert not np.array_equal(module.physical_bounds(heavy).upper, computed.upper)
    assert len(_files(store)) == 2 and path in _files(store)


@pytest.mark.parametrize(
    "damage",
    ["truncated", "not json", "a list", "another key", "wrong shape", "nan", "binary"],
)
def test_a_bad_file_is_a_miss_and_is_stored_again_whole(store, damage):
    robot = pidga.load_robot("ur5")
    fresh = module.physical_bounds(robot)
    (path,) = _files(store)
    data = json.loads(path.read_text())
    bad = {
        "truncated": path.read_text()[: path.stat().st_size // 2],
        "not json": "{lower: [",
        "a list": "[1, 2]",
        "another key": json.dumps({**data, "key": "0" * 40}),
        "wrong shape": json.dumps({**data, "upper": data["upper"][:-1]}),
        "nan": json.dumps({**data, "lower": [[float("nan")] * 3] * robot.n}),
    }
    if damage == "binary":
        path.write_bytes(b"\x00\xff" * 64)
    else:
        path.write_text(bad[damage])
    module._CACHE.clear()
    again = module.physical_bounds(robot)
    np.testing.assert_array_equal(again.upper, fresh.upper)
    np.testing.assert_array_equal(again.lower, fresh.lower)
    assert json.loads(path.read_text())["upper"] == data["upper"]  # stored again, whole
    assert not list(store.glob(".tmp-*"))


def test_off_computes_every_time_and_writes_nothing(store, monkeypatch):
    monkeypatch.setenv("PIDGA_CACHE", "0")
    module.physical_bounds(pidga.load_robot("ur5"))
    assert _files(store) == []
    assert stored.read(module.STORE, "anything") is None


def test_an_unwritable_store_is_no_error(store, tmp_path, monkeypatch):
    monkeypatch.setattr(stored, "_path", lambda folder, key: tmp_path / "no" / "such" / f"{key}.json")
    robot = pidga.load_robot("ur5")
    box = module.physical_bounds(robot)
    assert box.upper.shape == (robot.n, 3)
    assert not (tmp_path / "no").exists()


def test_a_change_to_any_source_of_the_box_moves_its_key(tmp_path):
    package = Path(pidga.__file__).parent
    copy = tmp_path / "pidga"
    for sub in ("analysis", "control", "sim"):
        shutil.copytree(package / sub, copy / sub, ignore=shutil.ignore_patterns("__pycache__"))
    (copy / "tuning").mkdir()
    shutil.copy(package / "tuning" / "bounds.py", copy / "tuning" / "bounds.py")
    key = {"packages": ("analysis", "control", "sim"), "files": ("tuning/bounds.py",)}
    before = jit_cache.source_key(copy, **key)
    assert before == jit_cache.source_key(package, **key)
    for changed in ("analysis/population.py", "tuning/bounds.py", "sim/config.py"):
        path = copy / changed
        text = path.read_text()
        path.write_text(text + "\n# changed\n")
        assert jit_cache.source_key(copy, **key) != before, changed
        path.write_text(text)


def test_another_pinocchio_or_numpy_is_another_key(monkeypatch):
    import pinocchio

    now = module._sources.__wrapped__()
    assert now == module._sources()
    monkeypatch.setattr(pinocchio, "__version__", pinocchio.__version__ + "+other")
    assert module._sources.__wrapped__() != now
    monkeypatch.undo()
    monkeypatch.setattr(np, "__version__", np.__version__ + "+other")
    assert module._sources.__wrapped__() != now
