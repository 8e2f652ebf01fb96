# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Cutkosky & Wright Secs. 3 and 4.3: the soft pad.

Pad stiffnesses, shearing friction, roll and torsion limits.
"""
import math

import pytest
from softfinger_ros.core.stability.soft_pad import (circular_roll_moment_limit,
                                                    round_pad_torsion_torque, SoftPad,
                                                    torsion_full_slip_torque,
                                                    torsion_slip_start_torque)


E, T, LOAD = 2.5e6, 5.0e-3, 4.0          # Sec. 4.3.5: modulus [Pa], thickness [m], load [N]
SMALL = SoftPad(0.010, 0.010, T, E)      # 100 mm^2
LARGE = SoftPad(0.020, 0.020, T, E)      # 400 mm^2


def test_rubber_shear_modulus_is_a_third_of_e():
    assert SMALL.shear_modulus == pytest.approx(E / 3.0, rel=1e-15)


def test_stiffnesses_by_hand_for_the_small_pad():
    a = 1e-4
    assert SMALL.compressive_stiffness == pytest.approx(E * a / T)              # 5.0e4 N/m
    assert SMALL.shear_stiffness == pytest.approx(E / 3 * a / T)
    assert SMALL.bending_stiffness() == pytest.approx(E * 0.01 ** 4 / 12 / T)
    # Sec. 5.3: bending B k_p and torsion (2/3) B k_p with B = A / 12
    assert SMALL.bending_stiffness() == pytest.approx(a / 12 * SMALL.compressive_stiffness)
    assert SMALL.torsional_stiffness == pytest.approx(2 / 3 * a / 12 * SMALL.compressive_stiffness)
    # 4.0 N compresses the small pad by 0.08 mm
    assert LOAD / SMALL.compressive_stiffness == pytest.approx(8.0e-5)


def test_rotational_stiffness_grows_as_area_squared_translational_as_area():
    """Sec. 4.3.5: doubling the side quadruples k_p, k_s and multiplies bending/torsion by 16."""
    assert LARGE.compressive_stiffness / SMALL.compressive_stiffness == pytest.approx(4.0)
    assert LARGE.shear_stiffness / SMALL.shear_stiffness == pytest.approx(4.0)
    assert LARGE.bending_stiffness() / SMALL.bending_stiffness() == pytest.approx(16.0)
    assert LARGE.torsional_stiffness / SMALL.torsional_stiffness == pytest.approx(16.0)


def test_bending_limits_of_section_435():
    """Eq. 8: f_n w / 6 = 0.0067 and 0.0133 N m, printed as 0.007 and 0.013 N m."""
    assert SMALL.roll_moment_limit(LOAD) == pytest.approx(LOAD * 0.010 / 6, rel=1e-12)
    assert LARGE.roll_moment_limit(LOAD) == pytest.approx(LOAD * 0.020 / 6, rel=1e-12)
    assert round(SMALL.roll_moment_limit(LOAD), 3) == 0.007
    assert round(LARGE.roll_moment_limit(LOAD), 3) == 0.013


def test_friction_coefficients_of_section_435():
    """tau_slip = 4.0e4 Pa on 100 mm^2 is mu = 1.0; 1.5e4 Pa on 400 mm^2 is mu = 1.5 (at 4.0 N)."""
    assert SMALL.friction_coefficient(4.0e4, LOAD) == pytest.approx(1.0)
    assert LARGE.friction_coefficient(1.5e4, LOAD) == pytest.approx(1.5)
    assert SMALL.shear_capacity(4.0e4) == pytest.approx(4.0)
    # the shearing model: capacity independent of the normal load
    assert SMALL.friction_coefficient(4.0e4, 2 * LOAD) == pytest.approx(0.5)


def test_maximum_torques_of_section_435():
    """
    Eqs. 13-15 with the equal-area round pad: 0.015 and 0.045 N m.

    Printed as 0.02 and 0.05 N m.
    """
    small = SMALL.torsion_full_slip_torque(4.0e4)
    large = LARGE.torsion_full_slip_torque(1.5e4)
    assert small == pytest.approx(2 * math.pi / 3 * (1e-4 / math.pi) ** 1.5 * 4.0e4, rel=1e-12)
    assert large == pytest.approx(2 * math.pi / 3 * (4e-4 / math.pi) ** 1.5 * 1.5e4, rel=1e-12)
    assert float(f'{small:.1g}') == 0.02 and float(f'{large:.1g}') == 0.05
    # "the contact will probably slip for the 100 mm^2 area but might not for the 400 mm^2 area"
    assert large > 2.5 * small


def square_full_slip_torque(side, tau):
    """
    Return tau_slip times the polar first moment of a square, int int r dA.

    By quadrature in polar coordinates over its eight triangles:
    8 int_0^(pi/4) (h / cos t)^3 / 3 dt, h = side / 2.
    """
    from scipy import integrate
    half = side / 2
    value, _ = integrate.quad(lambda t: (half / math.cos(t)) ** 3 / 3, 0.0, math.pi / 4,
                              epsabs=0, epsrel=1e-13)
    return 8 * tau * value


def test_full_slip_torque_square_pad_versus_the_round_pad_of_equal_area():
    """
    A reading: the paper's square pads (Sec. 4.3.5) are given the round pad's eq. 15.

    It is applied through r_o = sqrt(A / pi) (chosen). The square itself:
    tau s^3 (sqrt 2 + ln(1 + sqrt 2)) / 6 (hand, checked by quadrature), 1.7 % more:
    0.015304 vs 0.015045 N m (100 mm^2, 4.0e4 Pa) and 0.045912 vs 0.045135 N m (400 mm^2,
    1.5e4 Pa); both readings print as the paper's 0.02 and 0.05 N m.
    """
    closed = (math.sqrt(2) + math.log(1 + math.sqrt(2))) / 6
    for pad, tau, printed, square_value, round_value in ((SMALL, 4.0e4, 0.02, 0.015304, 0.015045),
                                                         (LARGE, 1.5e4, 0.05, 0.045912, 0.045135)):
        side = pad.width
        square = square_full_slip_torque(side, tau)
        assert square == pytest.approx(tau * side ** 3 * closed, rel=1e-9)
        chosen = pad.torsion_full_slip_torque(tau)
        assert chosen == pytest.approx(round_value, abs=5e-7)
        assert square == pytest.approx(square_value, abs=5e-7)
        assert square / chosen == pytest.approx(1.0172, abs=1e-4)
        assert float(f'{square:.1g}') == float(f'{chosen:.1g}') == printed


def test_full_slip_needs_four_thirds_of_the_torque_that_starts_it():
    for radius, tau in ((0.005, 4e4), (0.011, 1.5e4)):
        assert (torsion_full_slip_torque(radius, tau) / torsion_slip_start_torque(radius, tau)
                == pytest.approx(4.0 / 3.0, rel=1e-14))


def test_torsion_torque_is_elastic_then_spreads_slip_towards_four_thirds():
    r, g, tau = SMALL.equivalent_radius, SMALL.shear_modulus, 4.0e4
    start_twist = tau * T / (g * r)                       # rim stress G r twist / t = tau_slip
    start = torsion_slip_start_torque(r, tau)
    assert SMALL.torsion_torque(start_twist, tau) == pytest.approx(start, rel=1e-12)
    assert SMALL.torsion_torque(0.5 * start_twist, tau) == pytest.approx(0.5 * start, rel=1e-12)
    twists = [start_twist * s for s in (1.0, 1.5, 3.0, 10.0, 100.0, 1e4)]
    torques = [SMALL.torsion_torque(tw, tau) for tw in twists]
    assert all(b > a for a, b in zip(torques, torques[1:]))
    assert torques[-1] == pytest.approx(4.0 / 3.0 * start, rel=1e-9)
    assert torques[-1] < torsion_full_slip_torque(r, tau)
    assert round_pad_torsion_torque(-start_twist, r, T, g, tau) == pytest.approx(start)


def test_round_patch_roll_limit_is_its_kern():
    """
    Uniform load f on a disc of radius a.

    Tension at the rim once M a / I > f / A, M = f a / 4.
    """
    a, f = 0.004, 10.0
    inertia, area = math.pi * a ** 4 / 4, math.pi * a ** 2
    assert circular_roll_moment_limit(f, a) == pytest.approx(f / area * inertia / a)


def test_pad_rejects_nonsense():
    with pytest.raises(ValueError):
        SoftPad(0.01, 0.01, 0.0, E)
    with pytest.raises(ValueError):
        SoftPad(0.01, 0.01, T, E, poisson_ratio=0.7)
