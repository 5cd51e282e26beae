"""Margins of one joint, a pure inertia under PID in discrete time, with and without a one-period
delay: pidga's equal the closed-form loop's and python-control's."""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest
from scipy.optimize import brentq

import pidga
from pidga.analysis.linear import linearize
from pidga.analysis.margins import frequency_response, joint_margins, poles
from pidga.control.controller import PIDConfig
from pidga.control.sensors import SensorConfig
from pidga.sim.config import SimConfig

J, DT = 0.1, 1e-3  # [kg m^2], [s]
KP, KI, KD = 100.0, 50.0, 5.0
URDF = f"""<robot name="inertia"><link name="base"/>
<link name="rotor"><inertial><origin xyz="0 0 0"/><mass value="1"/>
<inertia ixx="1" iyy="1" izz="{J}" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="spin" type="revolute"><parent link="base"/><child link="rotor"/><axis xyz="0 0 1"/>
<limit lower="-10" upper="10" effort="1e6" velocity="1e3"/></joint></robot>"""


def closed_form(z: complex, delay: int) -> complex:
    """The loop broken at the actuator, by hand: semi-implicit Euler gives
    V = dt/(J (z-1)) U and Q = dt z/(z-1) V; the PID reads -Q, its integral T/(z-1) and -V."""
    plant_q = DT**2 * z / (J * (z - 1) ** 2)
    plant_v = DT / (J * (z - 1))
    return ((KP + KI * DT / (z - 1)) * plant_q + KD * plant_v) * z ** (-delay)


@pytest.fixture(scope="module")
def inertia():
    return pidga.load_robot(URDF)


def _loop(robot, delay):
    gains = pidga.Gains.from_vector(np.array([[KP, KI, KD]]), 1)
    pid = PIDConfig(sensors=SensorConfig(delay=delay)) if delay else PIDConfig()
    return linearize(robot, gains, np.zeros(1), pid, SimConfig(dt=DT))


@pytest.mark.parametrize("delay", [0, 1])
def test_the_loop_is_the_closed_form_transfer_function(inertia, delay):
    loop = _loop(inertia, delay)
    omega = np.array([0.3, 5.0, 53.7, 400.0, 2500.0])
    ours = frequency_response(loop, 0, omega)
    theirs = np.array([closed_form(cmath.exp(1j * w * DT), delay) for w in omega])
    np.testing.assert_allclose(ours, theirs, rtol=1e-8)


@pytest.mark.parametrize("delay", [0, 1])
def test_margins_equal_the_closed_forms_crossings(inertia, delay):
    m = joint_margins(_loop(inertia, delay), 0)
    # The gain crossover of the closed form, found by root finding on |L| = 1.
    wc = brentq(lambda w: abs(closed_form(cmath.exp(1j * w * DT), delay)) - 1.0, 20.0, 200.0, xtol=1e-12)
    pm = 180.0 + math.degrees(cmath.phase(closed_form(cmath.exp(1j * wc * DT), delay)))
    assert m.crossover_hz == pytest.approx(wc / (2 * math.pi), rel=1e-7)
    assert m.phase_margin_deg == pytest.approx(pm, abs=1e-6)
    assert m.delay_margin_s == pytest.approx(math.radians(pm) / wc, rel=1e-6)
    # The delay costs one period of phase at the crossover: omega T in degrees.
    if delay:
        assert m.phase_margin_deg == pytest.approx(joint_margins(_loop(inertia, 0), 0).phase_margin_deg
                                                   - math.degrees(wc * DT), abs=1e-6)  # fmt: skip
        # Phase crossover (angle -180) between the crossover and Nyquist: the gain margin.
        wp = brentq(lambda w: closed_form(cmath.exp(1j * w * DT), 1).imag, 500.0, 1500.0, xtol=1e-12)
        gm = -20 * math.log10(abs(closed_form(cmath.exp(1j * wp * DT), 1)))
        assert m.gain_margin_db == pytest.approx(gm, abs=1e-6)
        assert m.phase_crossover_hz == pytest.approx(wp / (2 * math.pi), rel=1e-7)
    else:
        # Without a delay the phase reaches -180 degrees only at the Nyquist frequency.
        assert m.phase_crossover_hz == pytest.approx(0.5 / DT, rel=1e-6)


@pytest.mark.parametrize("delay", [0, 1])
def test_margins_equal_python_controls(inertia, delay):
    control = pytest.importorskip("control")
    z = control.tf([1, 0], [1], DT)
    L = ((KP + KI * DT / (z - 1)) * DT**2 * z / (J * (z - 1) ** 2) + KD * DT / (J * (z - 1))) / z**delay
    # python-control's frequency-response method (its polynomial one meets the triple pole at
    # z = 1 of the double integrator with integral action, and finds crossings that are not there).
    # 4000 points: its crossings agree with those on 40000 to 1e-9 deg and 1e-9 Hz, at 1/25 the
    # cost (its FRD margins cost about the square of the points).
    omega = np.logspace(0.5, math.log10(math.pi / DT), 4000)
    gm, pm, _, wpc, wgc, _ = control.stability_margins(control.frd(L, omega))
    ours = joint_margins(_loop(inertia, delay), 0)
    assert ours.phase_margin_deg == pytest.approx(pm, abs=1e-4)
    assert ours.crossover_hz == pytest.approx(wgc / (2 * math.pi), rel=1e-5)
    if delay:
        assert ours.gain_margin_db == pytest.approx(20 * math.log10(gm), abs=1e-4)
        assert ours.phase_crossover_hz == pytest.approx(wpc / (2 * math.pi), rel=1e-5)


@pytest.mark.parametrize("delay", [0, 1])
def test_the_poles_are_the_closed_forms(inertia, delay):
    # 1 + L = 0 times J (z-1)^3 z^delay: J (z-1)^3 z^d + (KP (z-1) + KI T) dt^2 z + KD dt (z-1)^2.
    P = np.polynomial.Polynomial
    zm1 = P([-1.0, 1.0])
    char = J * zm1**3 * P([0.0, 1.0]) ** delay + (KP * zm1 + KI * DT) * DT**2 * P([0.0, 1.0]) + KD * DT * zm1**2
    expected = np.sort_complex(char.roots())
    got = np.sort_complex(poles(_loop(inertia, delay)).z)
    np.testing.assert_allclose(got, expected, atol=1e-9)
