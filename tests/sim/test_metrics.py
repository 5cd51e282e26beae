from __future__ import annotations

import numpy as np
import pytest

from pidga.sim import metrics


@pytest.fixture()
def first_order():
    """y = 1 - exp(-t/T): a unit step through a first-order lag, T = 0.5 s."""
    t = np.linspace(0, 10, 100_001)
    tc = 0.5
    y = (1 - np.exp(-t / tc))[None, :, None]
    return t, y, tc


def test_integrals_of_first_order_step(first_order):
    t, y, tc = first_order
    e = 1 - y  # exp(-t/T)
    assert metrics.ise(t, e)[0, 0] == pytest.approx(tc / 2, rel=1e-6)
    assert metrics.iae(t, e)[0, 0] == pytest.approx(tc, rel=1e-6)
    assert metrics.itae(t, e)[0, 0] == pytest.approx(tc**2, rel=1e-5)
    assert metrics.itse(t, e)[0, 0] == pytest.approx(tc**2 / 4, rel=1e-5)


def test_times_of_first_order_step(first_order):
    t, y, tc = first_order
    y0, r = np.zeros((1, 1)), np.ones((1, 1))
    assert metrics.rise_time(t, y, y0, r)[0, 0] == pytest.approx(tc * np.log(9), abs=1e-3)
    assert metrics.settling_time(t, y, y0, r)[0, 0] == pytest.approx(tc * np.log(50), abs=1e-3)
    assert metrics.overshoot(y, y0, r)[0, 0] == 0.0


def test_damped_oscillation_overshoot_and_settling():
    zeta, wn = 0.2, 4.0
    wd = wn * np.sqrt(1 - zeta**2)
    t = np.linspace(0, 20, 200_001)
    phi = np.arccos(zeta)
    y = 1 - np.exp(-zeta * wn * t) / np.sqrt(1 - zeta**2) * np.sin(wd * t + phi)
    y = y[None, :, None]
    y0, r = np.zeros((1, 1)), np.ones((1, 1))
    expected = 100 * np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2))
    assert metrics.overshoot(y, y0, r)[0, 0] == pytest.approx(expected, rel=1e-4)
    # The envelope bound 4 / (zeta wn) is an upper bound of the true 2 % settling time.
    ts = metrics.settling_time(t, y, y0, r)[0, 0]
    assert 0.7 * 4 / (zeta * wn) < ts <= np.log(50 / np.sqrt(1 - zeta**2)) / (zeta * wn)
    # A negative step of the same shape gives the same numbers.
    assert metrics.overshoot(-y, y0, -r)[0, 0] == pytest.approx(expected, rel=1e-4)


def test_never_reaching_is_inf_and_no_step_is_zero():
    t = np.linspace(0, 1, 101)
    y = (0.5 * t)[None, :, None]
    y0, r = np.zeros((1, 1)), np.ones((1, 1))
    assert np.isinf(metrics.rise_time(t, y, y0, r)[0, 0])
    assert np.isinf(metrics.settling_time(t, y, y0, r)[0, 0])
    flat = np.zeros((1, 101, 1))
    assert metrics.overshoot(flat, y0, y0)[0, 0] == 0.0
    assert metrics.rise_time(t, flat, y0, y0)[0, 0] == 0.0


def test_effort_and_peak_torque():
    t = np.linspace(0, 2, 2001)
    tau = np.stack([np.full_like(t, 3.0), -2 * t], axis=1)[None]
    np.testing.assert_allclose(metrics.control_effort(t, tau)[0], [18.0, 4 * 8 / 3], rtol=1e-6)
    np.testing.assert_allclose(metrics.peak_torque(tau)[0], [3.0, 4.0])
