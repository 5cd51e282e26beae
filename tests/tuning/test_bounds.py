"""Default gain bounds from physics: the stability limit at the loop's rate, the effort limit,
the friction to hold; and the bounds warning's table."""

from __future__ import annotations

import math

import numpy as np

import pidga
from pidga.analysis.stability import Requirements
from pidga.tuning.bounds import E_FULL, SS_ERROR, inertia_range, limits, physical_bounds, stability_limits
from pidga.tuning.diagnostics import bound_warnings


def test_stability_limits_are_the_closed_forms_of_a_sampled_inertia(ur5):
    """Semi-implicit Euler on a pure inertia m (no damping): the PD loop's poles solve
    ``z^2 - (2 - b - a) z + (1 - b)`` with ``a = Kp h^2/m``, ``b = Kd h/m``: stable for
    ``b < 2`` and ``a < 4 - 2b``. With the command held over a 4 ms period the Kd limit is
    ``2 m / T``."""
    m = np.full(ur5.n, 0.5)
    h = 1e-3
    limits = stability_limits(ur5, m, sim=pidga.SimConfig(dt=h))
    # 16 bisection steps in log scale: within 3e-4, from below (the last stable value).
    np.testing.assert_allclose(limits[:, 2], 2 * m / h, rtol=5e-4)
    assert np.all(limits[:, 2] <= 2 * m / h)
    np.testing.assert_allclose(limits[:, 0], 4 * m / h**2, rtol=2e-3)  # the best Kd is ~0
    held = stability_limits(ur5, m, pidga.PIDConfig(control_period=4e-3), pidga.SimConfig(dt=h))
    np.testing.assert_allclose(held[:, 2], 2 * m / 4e-3, rtol=5e-4)
    assert np.all(held[:, 0] < limits[:, 0]) and np.all(held[:, 1] < limits[:, 1])


def test_the_default_box_is_what_each_joint_can_bear(ur5, z1):
    b = physical_bounds(ur5)
    inertia = inertia_range(ur5)
    assert np.all(inertia[:, 0] > 0) and np.all(inertia[:, 0] <= inertia[:, 1])
    # The lightest is the joint with the others free: at most M_jj anywhere.
    home = np.diag(ur5.mass_matrix(ur5.home))
    assert np.all(inertia[:, 0] <= home + 1e-12) and np.all(inertia[:, 1] >= home - 1e-12)
    effort = ur5.effort_limit
    caps = np.stack([effort / E_FULL, effort / E_FULL, effort / (0.1 * ur5.velocity_limit)], 1)
    design = limits(ur5, [inertia[:, 0]], requirements=Requirements())
    np.testing.assert_allclose(b.upper, np.minimum(caps, design))
    assert np.all(design <= stability_limits(ur5, inertia[:, 0]))  # margins are inside stability
    for j in range(ur5.n):
        for t in range(3):
            expected = "misses 45 deg, 6 dB" if design[j, t] <= caps[j, t] else "effort limit"
            assert expected in b.why[j][t]
    assert np.all(b.lower == 0)  # no friction in the UR5's URDF
    # The joint alone at a bound meets the margins, a little beyond it does not.
    from pidga.analysis.linear import decoupled
    from pidga.analysis.population import population_margins

    fam = decoupled(ur5, inertia[:, 0])
    j = int(np.argmax(design[:, 2] < caps[:, 2]))  # a joint whose Kd bound is its margins'
    zero = np.zeros((2, ur5.n))
    kd = np.tile(design[:, 2], (2, 1))
    kd[1] *= 1.05
    _, gm = population_margins(fam, zero + 1e-6, zero, kd)
    pm, _ = population_margins(fam, zero + 1e-6, zero, kd)
    assert gm[0, j] >= 6.0 - 1e-3 and pm[0, j] >= 45 - 1e-3
    assert gm[1, j] < 6.0 or pm[1, j] < 45
    # The Z1's joints have friction: the lower Kp holds it within SS_ERROR.
    z = physical_bounds(z1)
    held = z1.friction / SS_ERROR < z.upper[:, 0]
    np.testing.assert_allclose(z.lower[held, 0], z1.friction[held] / SS_ERROR)
    assert held.sum() >= 4
    # The joint whose URDF Kp bound could not beat its friction (issue: 1.14 vs 1.0 N*m) now can.
    assert z.lower[5, 0] * SS_ERROR >= z1.friction[5]


def test_the_preset_uses_them_and_the_paper_keeps_its_box(ur5):
    preset = pidga.robot_preset(ur5)
    b = physical_bounds(ur5, sim=pidga.SimConfig(dt=preset.dt))
    np.testing.assert_allclose(preset.upper, b.upper)
    assert preset.why == b.why
    paper = pidga.paper_preset()
    assert np.all(paper.lower == 0) and np.all(paper.upper == 100)
    # Another control period moves the stability bounds.
    slow = pidga.tuning.presets.rebound(preset, pidga.PIDConfig(control_period=5e-3), pidga.SimConfig(dt=preset.dt))
    assert np.all(slow.upper[:, 2] <= preset.upper[:, 2]) and np.any(slow.upper[:, 2] < preset.upper[:, 2])


def test_the_bounds_warning_is_a_table_of_why(ur5):
    preset = pidga.robot_preset(ur5)
    x = 0.5 * (preset.lower + preset.upper)
    x[0, 0] = preset.upper[0, 0]
    x[5, 2] = preset.upper[5, 2]
    (note,) = bound_warnings(ur5.joint_names, x.ravel(), preset.lower, preset.upper, preset.why, ur5.friction)
    lines = note.splitlines()
    assert lines[0].startswith("2 tuned gains on their search bounds")
    assert "shoulder_pan_joint" in lines[1] and "kp" in lines[1] and preset.why[0][0] in lines[1]
    assert "wrist_3_joint" in lines[2] and "kd" in lines[2] and preset.why[5][2] in lines[2]
    assert f"{preset.upper[0, 0]:.4g}" in lines[1]
    (given,) = bound_warnings(ur5.joint_names, x.ravel(), preset.lower, preset.upper)
    assert "the bound given" in given
    inside = (0.5 * (preset.lower + preset.upper)).ravel()
    assert not bound_warnings(ur5.joint_names, inside, preset.lower, preset.upper)
    assert math.isclose(E_FULL, math.radians(1))


def test_the_box_is_kept_per_robot_and_recomputed_when_the_physics_changes():
    """physical_bounds keeps its answers: the same robot loaded twice gets the same (read-only)
    box without a second search; an armature set in place, a payload or another controller
    is another robot, and gets the box a fresh computation gives."""
    from dataclasses import replace

    from pidga.tuning import bounds as module

    a, b = pidga.load_robot("ur5"), pidga.load_robot("ur5")
    first = physical_bounds(a)
    assert physical_bounds(b) is first
    assert not first.upper.flags.writeable and not first.lower.flags.writeable
    b.model.armature = np.full(b.n, 0.2)
    heavy = physical_bounds(b)
    assert heavy is not first and not np.array_equal(heavy.upper, first.upper)
    fresh = module._physical_bounds(b, pidga.PIDConfig(), pidga.SimConfig(), None, Requirements())
    np.testing.assert_array_equal(heavy.upper, fresh.upper)
    slow = physical_bounds(a, pidga.PIDConfig(control_period=4e-3))
    assert slow is not first and np.all(slow.upper[:, 2] < first.upper[:, 2])
    assert physical_bounds(a, requirements=replace(Requirements(), min_phase_margin=60.0)) is not first
