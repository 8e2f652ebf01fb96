# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Stability of the live two-finger grasp.

Contacts from the solver's state and every index family.
"""
import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull
from softfinger_ros.core.gripper import GraspState, GraspStatus, QuasiStaticSolver
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.core.stability.contact_stiffness import FingerStiffness
from softfinger_ros.core.stability.grasp import (ALL_FAMILIES, CHEAP_FAMILIES, evaluate_grasp,
                                                 evaluate_slip_roll, evaluate_stiffness,
                                                 evaluate_wrench, Family, grasp_contacts,
                                                 StabilityParams, wrench_vertices)


CLOSE, SWING = math.radians(8.0), math.radians(20.0)


def swing_states(steps=(0.0, 0.25, 0.5, 0.75, 1.0)):
    """Phase-1 end (symmetric) then phase-2 states, tracked by one solver as in the node."""
    gripper = paper_gripper()
    solver = QuasiStaticSolver(gripper)
    states = [solver.solve(CLOSE * s, CLOSE * s) for s in np.linspace(0.05, 1.0, 20)][-1:]
    for s in np.linspace(0.0, 1.0, 41)[1:]:
        state = solver.solve(CLOSE + SWING * s, CLOSE - SWING * s)
        if any(abs(s - t) < 1e-9 for t in steps[1:]):
            states.append(state)
    return gripper, states


GRIPPER, STATES = swing_states()
SYMMETRIC, PHASE2 = STATES[0], STATES[2]


def test_states_are_the_swing_ones():
    assert SYMMETRIC.valid and SYMMETRIC.theta_obj == pytest.approx(0.0, abs=1e-12)
    # docs/model.md, "The swing sequence"
    assert PHASE2.valid and PHASE2.theta_obj < 0 and PHASE2.d_l > PHASE2.d_r


@pytest.mark.parametrize('state', STATES)
def test_contacts_follow_the_solver_geometry(state):
    c = grasp_contacts(GRIPPER, state)
    o_r, o_l = GRIPPER.fingertip_centres(state.theta_r, state.theta_l)
    a, E = GRIPPER.fingertip.radius, GRIPPER.fingertip.young_modulus
    np.testing.assert_allclose(c.left.fingertip_centre[:2], o_l, atol=1e-15)
    np.testing.assert_allclose(c.right.fingertip_centre[:2], o_r, atol=1e-15)
    n = np.array([math.cos(state.theta_obj), math.sin(state.theta_obj), 0.0])
    np.testing.assert_allclose(c.left.normal, n)
    np.testing.assert_allclose(c.right.normal, -n)
    assert (c.right.position - c.left.position) @ n == pytest.approx(GRIPPER.object_width)
    np.testing.assert_allclose(c.object_position[:2], [state.x, state.y], atol=1e-15)
    for contact, d, f in ((c.right, state.d_r, state.force_r), (c.left, state.d_l, state.force_l)):
        assert contact.radius == a and contact.deformation == d and contact.normal_force == f
        assert contact.stiffness * d ** contact.exponent == pytest.approx(f, rel=1e-12)  # eq. 1
    for contact, tilt in ((c.right, state.theta_obj - state.theta_r),
                          (c.left, state.theta_obj + state.theta_l)):        # eqs. 25-26
        assert contact.stiffness == pytest.approx(math.pi * E / math.cos(tilt) ** 2, rel=1e-12)


def test_full_evaluation_of_a_phase_2_state():
    result = evaluate_grasp(GRIPPER, PHASE2)
    assert result.valid and not result.reason
    assert result.stiffness.stiffness.stable
    assert result.slip_roll.slip_margin > 1.0 and result.slip_roll.roll_margin > 1.0
    assert result.manipulability.index > 0.0
    assert result.wrench.force_closure and result.wrench.index > 0.0
    for report in (result.stiffness, result.slip_roll, result.manipulability, result.wrench):
        assert 0.0 < report.elapsed < 5.0


def test_families_can_be_evaluated_separately():
    cheap = evaluate_grasp(GRIPPER, PHASE2, families=CHEAP_FAMILIES)
    assert (cheap.wrench is None and cheap.stiffness is not None
            and cheap.manipulability is not None)
    heavy = evaluate_grasp(GRIPPER, PHASE2, families={Family.WRENCH})
    plain = (-ConvexHull(wrench_vertices(GRIPPER, PHASE2)).equations[:, -1]).min()   # eq. 35
    assert heavy.stiffness is None and heavy.wrench.index == pytest.approx(plain, rel=1e-9)
    assert set(ALL_FAMILIES) == set(CHEAP_FAMILIES) | {Family.WRENCH}


@pytest.mark.parametrize('status', [GraspStatus.NO_CONTACT, GraspStatus.NO_MINIMUM])
def test_no_grasp_is_answered_for_every_family(status):
    result = evaluate_grasp(GRIPPER, GraspState(0.0, 0.0, status))
    assert not result.valid and status.value in result.reason
    assert result.wrench.index == 0.0 and not result.wrench.force_closure
    assert result.slip_roll.slip_margin == 0.0 and result.manipulability.index == 0.0
    assert result.stiffness.stiffness is None
    for report in (result.stiffness, result.slip_roll, result.manipulability, result.wrench):
        assert report.reason


@pytest.mark.parametrize('state', STATES[::2])
def test_live_wrench_index_equals_plain_convex_hull(state):
    fast = evaluate_wrench(GRIPPER, state)
    plain = (-ConvexHull(wrench_vertices(GRIPPER, state)).equations[:, -1]).min()
    assert fast.index == pytest.approx(plain, rel=1e-9)
    assert len(wrench_vertices(GRIPPER, state)) == 2 * (8 * (9 - 1) + 3)


def test_live_stiffness_of_the_symmetric_grasp_by_hand():
    """
    Rigid fingers, theta_obj = 0: the stiffness matrix of the symmetric grasp by hand.

    K_xx = 2 U_dd, K_yy = 2 k_t with k_t = ratio U_dd (the tangential model alone),
    K_gamma gamma = 2 (U_phiphi + F (a - d + W/2)) + 2 k_t W^2 / 4, K_x gamma = -2 U_dphi,
    K_xy = K_y gamma = 0 (the mirror x -> -x, gamma -> -gamma keeps x gamma).
    """
    ratio = 0.45
    k = evaluate_stiffness(GRIPPER, SYMMETRIC,
                           StabilityParams(tangential_stiffness_ratio=ratio)).stiffness.matrix
    E, a, w = GRIPPER.fingertip.young_modulus, GRIPPER.fingertip.radius, GRIPPER.object_width
    d, phi, f = SYMMETRIC.d_l, SYMMETRIC.theta_l, SYMMETRIC.force_l
    c2 = math.cos(phi) ** 2
    u_dd = 2 * math.pi * E * d / c2
    u_dphi = 2 * math.pi * E * d * d * math.tan(phi) / c2
    u_phiphi = 2 * math.pi * E * d ** 3 / 3 / c2 * (2 * math.tan(phi) ** 2 + 1 / c2)
    assert k[0, 0] == pytest.approx(2 * u_dd, rel=1e-12)
    assert k[1, 1] == pytest.approx(2 * ratio * u_dd, rel=1e-12)
    assert k[2, 2] == pytest.approx(2 * (u_phiphi + f * (a - d + w / 2))
                                    + 2 * ratio * u_dd * w * w / 4, rel=1e-9)
    assert k[0, 2] == pytest.approx(-2 * u_dphi, rel=1e-9)
    assert abs(k[0, 1]) < 1e-12 * k[0, 0] and abs(k[1, 2]) < 1e-9 * k[2, 2]


def test_yielding_fingers_lower_the_grasp_stiffness():
    rigid = evaluate_stiffness(GRIPPER, PHASE2).stiffness
    params = StabilityParams(finger_stiffness=FingerStiffness(5e3, 5e3, 2.0))
    soft = evaluate_stiffness(GRIPPER, PHASE2, params).stiffness
    assert np.all(soft.eigenvalues < rigid.eigenvalues)


def test_slip_margin_of_the_weight_by_hand():
    """Gravity along z (out of the fingers' plane): each contact carries m g / 2 in shear."""
    params = StabilityParams(object_mass=0.2, tau_slip=3e4)
    report = evaluate_slip_roll(GRIPPER, SYMMETRIC, params)
    a, d = GRIPPER.fingertip.radius, SYMMETRIC.d_l
    capacity = math.pi * (2 * a * d - d * d) * 3e4
    assert report.shear_capacity == pytest.approx((capacity, capacity), rel=1e-12)
    assert report.tangential_load == pytest.approx((0.2 * 9.81 / 2,) * 2, rel=1e-9)
    assert report.torsion_load == pytest.approx((0.0, 0.0), abs=1e-12)
    assert report.slip_margin == pytest.approx(capacity / (0.2 * 9.81 / 2), rel=1e-9)


def test_slip_margin_falls_with_load_and_external_wrench():
    margins = [evaluate_slip_roll(GRIPPER, PHASE2, StabilityParams(object_mass=m)).slip_margin
               for m in (0.05, 0.1, 0.2, 0.4)]
    assert all(b < a for a, b in zip(margins, margins[1:]))
    assert margins[0] / margins[1] == pytest.approx(2.0, rel=1e-9)       # linear in the load
    twisted = StabilityParams(external_wrench=(0.0, 0.0, 0.0, 0.05, 0.0, 0.0))
    assert evaluate_slip_roll(GRIPPER, PHASE2, twisted).slip_margin < margins[0]
    assert math.isinf(evaluate_slip_roll(GRIPPER, PHASE2, StabilityParams(object_mass=0.0))
                      .slip_margin)


def test_roll_margin_by_hand():
    """(f_n a_c / 4) / |dU/dphi| for each fingertip; the tilted phase-1 faces transmit a moment."""
    report = evaluate_slip_roll(GRIPPER, SYMMETRIC)
    tip, s = GRIPPER.fingertip, SYMMETRIC
    a_c = math.sqrt(2 * tip.radius * s.d_l - s.d_l ** 2)
    moment = abs(tip.elastic_moment(s.d_l, s.theta_l))
    assert report.roll_margin == pytest.approx(s.force_l * a_c / 4 / moment, rel=1e-12)
    assert report.bending_moment[0] == pytest.approx(report.bending_moment[1], rel=1e-12)


def test_stronger_friction_enlarges_the_generable_wrench():
    low = evaluate_wrench(GRIPPER, PHASE2, StabilityParams(roughness_shear_product=1e5)).index
    high = evaluate_wrench(GRIPPER, PHASE2, StabilityParams(roughness_shear_product=4e5)).index
    assert high > low > 0.0


def test_out_of_domain_states_are_flagged():
    tilted = PHASE2._replace(status=GraspStatus.OUT_OF_DOMAIN)
    result = evaluate_grasp(GRIPPER, tilted)
    assert not result.valid and result.wrench.force_closure     # still evaluated, flagged invalid
    crushed = PHASE2._replace(status=GraspStatus.OUT_OF_DOMAIN, d_r=0.021)
    result = evaluate_grasp(GRIPPER, crushed)
    assert 'beyond its radius' in result.reason and result.wrench.index == 0.0


def test_a_qhull_failure_is_reported_not_raised(monkeypatch):
    from scipy.spatial import QhullError
    import softfinger_ros.core.stability.grasp as grasp

    def failing(*_):
        raise QhullError('QH6154 Qhull precision error: initial simplex is flat')
    monkeypatch.setattr(grasp, 'wrench_index', failing)
    report = evaluate_wrench(GRIPPER, PHASE2)
    assert math.isnan(
        report.index) and not report.force_closure and 'qhull failed' in report.reason


def test_a_load_that_lifts_a_fingertip_off_leaves_no_slip_margin():
    """Pushing the block along n with more than twice the grip force unloads the left fingertip."""
    n = np.array([math.cos(PHASE2.theta_obj), math.sin(PHASE2.theta_obj)])
    push = 3.0 * PHASE2.force_l * n
    report = evaluate_slip_roll(GRIPPER, PHASE2,
                                StabilityParams(external_wrench=(*push, 0.0, 0.0, 0.0, 0.0)))
    assert report.slip_margin == 0.0 and 'lift' in report.reason
    assert report.normal_force_change[1] < -PHASE2.force_l            # left = index 1
    gentle = StabilityParams(external_wrench=(*(0.5 * PHASE2.force_l * n), 0.0, 0.0, 0.0, 0.0))
    assert evaluate_slip_roll(GRIPPER, PHASE2, gentle).slip_margin > 0.0


@pytest.mark.parametrize('name', ['max_normal_force', 'fingertip_weight_length', 'object_length'])
@pytest.mark.parametrize('value', [0.0, -1.0, float('nan'), float('inf')])
def test_optional_lengths_and_force_must_be_positive(name, value):
    """
    A negative xi made eq. 29's (xi / 2)^gamma complex and I_f silently wrong.

    NaN raised LinAlgError from deep inside; 0 fell back to the default unannounced.
    """
    with pytest.raises(ValueError, match=name):
        StabilityParams(**{name: value})
    assert getattr(StabilityParams(**{name: 0.01}), name) == 0.01


@pytest.mark.parametrize('kwargs', [{'object_mass': math.inf}, {'tau_slip': math.inf},
                                    {'roughness_shear_product': math.inf},
                                    {'torsion_shape_constant': math.inf},
                                    {'gravity': (math.nan, 0.0, -9.81)},
                                    {'external_wrench': (0.0, 0.0, 0.0, math.inf, 0.0, 0.0)}])
def test_non_finite_parameters_are_rejected(kwargs):
    """They gave NaN slip margins or a LinAlgError from the least squares / the hull's SVD."""
    with pytest.raises(ValueError, match='finite'):
        StabilityParams(**kwargs)


def light_and_symmetric_states():
    """
    Return states near first touch and of the symmetric closing.

    These are the states that made the subset hull fall back.
    """
    states = []
    for close_deg in (0.05, 0.5, 2.0, 4.0):
        solver = QuasiStaticSolver(GRIPPER)
        for s in np.linspace(0.1, 1.0, 10):
            state = solver.solve(math.radians(close_deg) * s, math.radians(close_deg) * s)
        states.append(state)
        states.append(solver.solve(math.radians(close_deg) * 1.3, math.radians(close_deg) * 0.7))
    return states


@pytest.mark.parametrize('state', light_and_symmetric_states())
def test_wrench_index_of_light_and_symmetric_states_is_scipys_and_verified(state):
    vertices = wrench_vertices(GRIPPER, state)
    result = evaluate_wrench(GRIPPER, state)
    plain = (-ConvexHull(vertices).equations[:, -1]).min()
    assert result.force_closure and result.index == pytest.approx(plain, rel=1e-9)
    assert (vertices @ result.weakest_direction).max() <= result.index * (1 + 1e-9)
