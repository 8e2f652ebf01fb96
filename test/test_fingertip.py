# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The fingertip model against an independent quadrature of eq. 6 and the facts of Fig. 5."""
import math

import numpy as np
import pytest
from softfinger_ros.core.fingertip import HemisphericalFingertip, quadrature_energy
from softfinger_ros.core.paper_parameters import PAPER_FINGERTIP_RADIUS, PAPER_YOUNG_MODULUS


PAPER_TIP = HemisphericalFingertip(PAPER_FINGERTIP_RADIUS, PAPER_YOUNG_MODULUS)


@pytest.mark.parametrize('radius', [0.005, 0.02, 0.045])
@pytest.mark.parametrize('young', [0.304e6, 2.5e6])
def test_closed_form_energy_matches_quadrature(radius, young):
    tip = HemisphericalFingertip(radius, young)
    for d in radius * np.array([0.02, 0.2, 0.5, 0.9]):
        limit = float(tip.max_tilt(d))
        for theta in limit * np.array([-0.97, -0.4, 0.0, 0.6, 0.97]):
            reference = quadrature_energy(tip, d, theta)
            assert tip.energy(d, theta) == pytest.approx(reference, rel=1e-6), (d, theta)


def test_energy_is_pi_e_d3_over_3_at_zero_tilt_independently_of_radius():
    # Hand derivation at theta = 0: in polar coordinates r dr = -l0 dl0, so
    # U = 1/2 E 2 pi int_{a-d}^{a} (l0 - (a - d))^2 dl0 = pi E d^3 / 3.
    for radius in (0.01, 0.02, 0.04):
        tip = HemisphericalFingertip(radius, 1.0e6)
        assert quadrature_energy(tip, 0.004, 0.0) == pytest.approx(math.pi * 1e6 * 0.004 ** 3 / 3,
                                                                   rel=1e-9)


def test_fig5_minimum_at_zero_tilt_and_deeper_for_larger_d():
    thetas = np.radians(np.linspace(-25.0, 25.0, 101))
    wells = []
    for d_mm in (2.0, 4.0, 6.0, 8.0):
        d = d_mm * 1e-3
        energies = PAPER_TIP.energy(d, thetas)
        assert thetas[np.argmin(energies)] == 0.0
        # the quadrature agrees that theta = 0 is the minimum of each curve
        sampled = [quadrature_energy(PAPER_TIP, d, t) for t in np.radians([-10.0, 0.0, 10.0])]
        assert sampled[1] < sampled[0] and sampled[1] < sampled[2]
        wells.append(energies.max() - energies.min())
    assert all(np.diff(wells) > 0)
    # Fig. 5's scale: the d = 8 mm curve reaches about 200e-3 N m at +-25 deg.
    assert PAPER_TIP.energy(8e-3, math.radians(25.0)) == pytest.approx(0.1985, abs=1e-3)


@pytest.mark.parametrize('d, theta', [(0.003, 0.1), (0.007, -0.3), (0.012, 0.2)])
def test_force_and_moment_are_derivatives_of_the_quadrature(d, theta):
    h_d, h_t = 1e-7, 1e-5
    force = (quadrature_energy(PAPER_TIP, d + h_d, theta)
             - quadrature_energy(PAPER_TIP, d - h_d, theta)) / (2 * h_d)
    moment = -(quadrature_energy(PAPER_TIP, d, theta + h_t)
               - quadrature_energy(PAPER_TIP, d, theta - h_t)) / (2 * h_t)
    assert PAPER_TIP.normal_force(d, theta) == pytest.approx(force, rel=1e-5)
    assert PAPER_TIP.elastic_moment(d, theta) == pytest.approx(moment, rel=1e-5)
    assert np.sign(PAPER_TIP.elastic_moment(d, theta)) == -np.sign(theta)


@pytest.mark.parametrize('d, theta', [(0.003, 0.1), (0.007, -0.3), (0.012, 0.2)])
def test_second_derivatives_are_those_of_force_and_moment(d, theta):
    h_d, h_t = 1e-8, 1e-6
    u_dd, u_dt, u_tt = PAPER_TIP.energy_second_derivatives(d, theta)
    force, moment = PAPER_TIP.normal_force, PAPER_TIP.elastic_moment
    assert u_dd == pytest.approx((force(d + h_d, theta) - force(d - h_d, theta)) / (2 * h_d),
                                 rel=1e-6)
    assert u_dt == pytest.approx((force(d, theta + h_t) - force(d, theta - h_t)) / (2 * h_t),
                                 rel=1e-6)
    assert u_tt == pytest.approx(-(moment(d, theta + h_t) - moment(d, theta - h_t)) / (2 * h_t),
                                 rel=1e-6)
    assert PAPER_TIP.energy_second_derivatives(-0.001, theta) == (0.0, 0.0, 0.0)


def test_validity_domain_is_where_the_cap_stays_above_the_base():
    a = PAPER_TIP.radius
    assert PAPER_TIP.max_tilt(0.0) == pytest.approx(math.pi / 2)
    assert PAPER_TIP.max_tilt(a) == pytest.approx(0.0)
    for d in (0.001, 0.006, 0.015):
        limit = float(PAPER_TIP.max_tilt(d))
        # lowest point of the contact circle: centre (a-d)(sin, cos), radius sqrt(a^2-(a-d)^2)
        rho = math.sqrt(a * a - (a - d) ** 2)
        assert (a - d) * math.cos(limit) - rho * math.sin(limit) == pytest.approx(0.0, abs=1e-15)
        assert PAPER_TIP.is_valid(d, 0.999 * limit)
        assert not PAPER_TIP.is_valid(d, 1.001 * limit)
    assert not PAPER_TIP.is_valid(a, 0.0)
    assert not PAPER_TIP.is_valid(-1e-4, 0.0)
    depth, tilt = PAPER_TIP.validity_margin(0.005, 0.2)
    assert depth == pytest.approx(0.015) and tilt == pytest.approx(PAPER_TIP.max_tilt(0.005) - 0.2)


def test_no_energy_without_contact():
    assert PAPER_TIP.energy(-0.001, 0.3) == 0.0
    assert PAPER_TIP.normal_force(0.0, 0.3) == 0.0
    assert quadrature_energy(PAPER_TIP, 0.0, 0.3) == 0.0


@pytest.mark.parametrize('radius, young', [(0.0, 1e6), (-0.02, 1e6), (0.02, float('nan')),
                                           (float('inf'), 1e6), ('0.02', 1e6)])
def test_bad_parameters_are_rejected(radius, young):
    with pytest.raises(ValueError):
        HemisphericalFingertip(radius, young)


def test_quadrature_refuses_outside_the_domain():
    with pytest.raises(ValueError, match='validity domain'):
        quadrature_energy(PAPER_TIP, 0.005, 1.2)
    with pytest.raises(ValueError, match='validity domain'):
        quadrature_energy(PAPER_TIP, 0.025, 0.0)
