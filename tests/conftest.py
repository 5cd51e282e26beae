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
