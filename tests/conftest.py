"""Shared fixtures: robots are loaded once per test session (Pinocchio models are immutable here)."""

from __future__ import annotations

import numpy as np
import pytest

import pidga


@pytest.fixture(scope="session")
def arm() -> pidga.Robot:
    return pidga.paper_robot()


@pytest.fixture(scope="session")
def ur5() -> pidga.Robot:
    return pidga.load_robot("ur5")


@pytest.fixture(scope="session")
def panda() -> pidga.Robot:
    return pidga.load_robot("panda")


@pytest.fixture(scope="session")
def kinova() -> pidga.Robot:
    # Three of its six arm joints are continuous (nq = 9, nv = 6).
    return pidga.load_robot("kinova")


@pytest.fixture(scope="session")
def z1() -> pidga.Robot:
    # Every joint has URDF friction and damping.
    return pidga.load_robot("z1")


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "slow(seconds): a module of several seconds (its rough time on a 2-core machine); run early"
    )


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The modules marked ``slow`` first, the longest first, then the rest in their order.
    pytest-xdist (``--dist loadscope``, pyproject.toml) hands each worker whole modules, so a
    module's fixtures are made once, and in this order the workers end on short modules
    together instead of one waiting while the other runs a long module collected last (the
    longest-processing-time-first rule)."""

    def seconds(item: pytest.Item) -> float:
        mark = item.get_closest_marker("slow")
        return float(mark.args[0]) if mark is not None and mark.args else 0.0

    items.sort(key=lambda item: -seconds(item))  # stable: the order within equal times is kept
