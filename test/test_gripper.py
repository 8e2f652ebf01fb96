# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The quasi-static solver, the geometry, the swing sequence and every bad input.

The solver against a direct 2-D minimisation of eq. 27, the geometry, the swing sequence's
behaviour (paper Sec. V-B, Figs. 9-10) and every bad input.
"""
import math

import numpy as np
import pytest
from scipy import optimize
from softfinger_ros.core.fingertip import HemisphericalFingertip
from softfinger_ros.core.gripper import (GraspStatus, QuasiStaticSolver, RUN_COLUMNS,
                                         TwoFingerGripper)
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.core.swing import SWING_ANGLE, swing_sequence


GRIPPER = paper_gripper()


def eq27_energy(gripper, theta_r, theta_l):
    """Return eq. 27 as a function of (d_r [mm], theta_obj [rad]) in mJ, for a 2-D minimiser."""
    def energy(v):
        d_r, theta = v[0] * 1e-3, v[1]
        d_l = gripper.total_displacement(theta, theta_r, theta_l) - d_r
        if d_r <= 0 or d_l <= 0:
            return 1e3
        return gripper.total_energy(d_r, theta, theta_r, theta_l) * 1e3
    return energy


def direct_minimum(gripper, theta_r, theta_l):
    """
    Minimise eq. 27 over (d_r, theta_obj) directly, from several starts.

    The minimum is unique if they agree.
    """
    energy = eq27_energy(gripper, theta_r, theta_l)
    # fatol in mJ: tighter than the energies' resolution (one ulp of 200 mJ is 3e-14 mJ) asks
    # for equal values, which some starts never reach, running to maxiter unconverged
    results = [optimize.minimize(energy, x0, method='Nelder-Mead',
                                 options={'xatol': 1e-11, 'fatol': 1e-12, 'maxiter': 20000})
               for x0 in ([3.0, -0.1], [6.0, 0.1], [1.0, 0.0])]
    assert all(r.success for r in results), [r.message for r in results]
    best = min(results, key=lambda r: r.fun)
    unique = all(np.allclose(r.x, best.x, atol=1e-6) for r in results)
    return best.x[0] * 1e-3, best.x[1], best.fun * 1e-3, unique


def test_solver_matches_direct_2d_minimisation():
    rng = np.random.default_rng(20050418)
    checked = 0
    for _ in range(12):
        closing = rng.uniform(3.0, 12.0)
        rotation = rng.uniform(-20.0, 20.0)
        theta_r, theta_l = math.radians(closing + rotation), math.radians(closing - rotation)
        d_r, theta, energy, unique = direct_minimum(GRIPPER, theta_r, theta_l)
        if not unique:
            continue
        state = QuasiStaticSolver(GRIPPER).solve(theta_r, theta_l)
        assert state.valid
        assert state.theta_obj == pytest.approx(theta, abs=1e-7)
        assert state.d_r == pytest.approx(d_r, abs=1e-9)
        assert state.energy == pytest.approx(energy, rel=1e-9)
        checked += 1
    assert checked >= 10


def test_geometry_is_consistent():
    solver = QuasiStaticSolver(paper_gripper(object_offset=(0.004, -0.003)))
    gripper = solver.gripper
    a, w_obj = gripper.fingertip.radius, gripper.object_width
    for theta_r, theta_l in np.radians([(8.0, 8.0), (20.0, -4.0), (-3.0, 17.0)]):
        state = solver.solve(float(theta_r), float(theta_l))
        n = np.array([math.cos(state.theta_obj), math.sin(state.theta_obj)])
        t = np.array([-n[1], n[0]])
        w, h = gripper.object_offset
        left_face_point = np.array([state.x, state.y]) - w * n - h * t
        right_face_point = left_face_point + w_obj * n
        o_r, o_l = gripper.fingertip_centres(theta_r, theta_l)
        assert np.dot(left_face_point - o_l, n) == pytest.approx(a - state.d_l, abs=1e-12)
        assert np.dot(o_r - right_face_point, n) == pytest.approx(a - state.d_r, abs=1e-12)
        assert np.dot(right_face_point - left_face_point, n) == pytest.approx(w_obj, abs=1e-15)
        # both fingertips push with the force of eq. 27's d-derivative
        tip = gripper.fingertip
        assert state.force_r == pytest.approx(
            tip.normal_force(state.d_r, state.theta_obj - theta_r))
        assert state.force_l == pytest.approx(
            tip.normal_force(state.d_l, state.theta_obj + theta_l))


def test_energy_hessian_matches_finite_differences_and_the_reduced_stiffness():
    theta_r, theta_l = math.radians(22.0), math.radians(-6.0)
    state = QuasiStaticSolver(GRIPPER).solve(theta_r, theta_l)
    hessian = GRIPPER.energy_hessian(state)

    def u(d_r, theta):
        return GRIPPER.total_energy(d_r, theta, theta_r, theta_l)

    h_d, h_t, d0, t0 = 1e-6, 1e-4, state.d_r, state.theta_obj
    fd = np.empty((2, 2))
    fd[0, 0] = (u(d0 + h_d, t0) - 2 * u(d0, t0) + u(d0 - h_d, t0)) / h_d ** 2
    fd[1, 1] = (u(d0, t0 + h_t) - 2 * u(d0, t0) + u(d0, t0 - h_t)) / h_t ** 2
    fd[0, 1] = fd[1, 0] = (u(d0 + h_d, t0 + h_t) - u(d0 + h_d, t0 - h_t)
                           - u(d0 - h_d, t0 + h_t) + u(d0 - h_d, t0 - h_t)) / (4 * h_d * h_t)
    np.testing.assert_allclose(hessian, fd, rtol=1e-4)
    assert np.all(np.linalg.eigvalsh(hessian) > 0)
    schur = hessian[1, 1] - hessian[0, 1] ** 2 / hessian[0, 0]
    assert schur == pytest.approx(state.rotational_stiffness, rel=1e-9)
    # and the reduced stiffness is the curvature of min over d_r of eq. 27

    def reduced(theta):
        total = GRIPPER.total_displacement(theta, theta_r, theta_l)
        return optimize.minimize_scalar(lambda d: u(d, theta), bounds=(0, total),
                                        method='bounded', options={'xatol': 1e-14}).fun
    curvature = (reduced(t0 + 1e-3) - 2 * reduced(t0) + reduced(t0 - 1e-3)) / 1e-6
    assert curvature == pytest.approx(state.rotational_stiffness, rel=1e-4)


def swing_states(swings=2):
    seq = swing_sequence(rate_hz=200.0, swings=swings)
    solver = QuasiStaticSolver(GRIPPER)
    states = [solver.solve(float(r), float(l)) for r, l in zip(seq.theta_r, seq.theta_l)]
    return seq, states


def test_swing_sequence_shows_the_papers_behaviour():
    seq, states = swing_states()
    phase = seq.phase
    rotation = (seq.theta_r - seq.theta_l) / 2  # counter-clockwise past the phase-1 pose
    energy = np.array([s.energy for s in states])
    theta_obj = np.array([s.theta_obj for s in states])
    d_r, d_l = np.array([s.d_r for s in states]), np.array([s.d_l for s in states])

    assert all(not s.in_contact for s, p in zip(states, phase) if p == 0)
    assert all(s.valid for s, p in zip(states, phase) if p > 0)
    closing = phase == 1
    np.testing.assert_allclose(theta_obj[closing], 0.0, atol=1e-12)
    np.testing.assert_allclose(d_r[closing], d_l[closing], rtol=1e-12)
    assert np.all(np.diff(energy[closing]) > 0)
    # counter-clockwise finger rotation tilts the object clockwise, d_l > d_r; phase 3 mirrors it
    ccw, cw = rotation > 1e-3, rotation < -1e-3
    assert np.all(theta_obj[ccw] < 0) and np.all(d_l[ccw] > d_r[ccw])
    assert np.all(theta_obj[cw] > 0) and np.all(d_r[cw] > d_l[cw])
    extreme_ccw = np.argmin(np.abs(rotation - SWING_ANGLE))
    extreme_cw = np.argmin(np.abs(rotation + SWING_ANGLE))
    assert theta_obj[extreme_cw] == pytest.approx(-theta_obj[extreme_ccw], rel=1e-9)
    assert d_r[extreme_cw] == pytest.approx(d_l[extreme_ccw], rel=1e-9)
    # energy peaks at the end of phase 1, then swings between that maximum and minima at the
    # extremes
    end_of_phase1 = np.flatnonzero(closing)[-1]
    assert energy.max() == pytest.approx(energy[end_of_phase1], rel=1e-12)
    swinging = energy[phase >= 2]
    interior = swinging[1:-1]
    minima = np.sum((interior < swinging[:-2]) & (interior < swinging[2:]))
    maxima = np.sum((interior > swinging[:-2]) & (interior > swinging[2:]))
    assert minima == 2 * 2 - 1 and maxima == 2 * 2 - 1   # last extreme is the end of the sequence
    assert swinging.min() < 0.95 * energy.max()


def test_tracking_warm_starts_and_resets():
    solver = QuasiStaticSolver(GRIPPER)
    assert solver.tracked_theta_obj is None
    first = solver.solve(math.radians(18.0), math.radians(-2.0))
    assert solver.tracked_theta_obj == first.theta_obj
    again = solver.solve(math.radians(18.0), math.radians(-2.0))
    assert again.iterations == 1 and again.theta_obj == first.theta_obj
    solver.reset()
    assert solver.tracked_theta_obj is None
    cold = solver.solve(math.radians(18.0), math.radians(-2.0))
    assert cold.iterations > 1 and cold.theta_obj == pytest.approx(first.theta_obj, abs=1e-12)


def test_fingers_open_is_no_contact_with_zero_displacement_and_no_pose():
    solver = QuasiStaticSolver(GRIPPER)
    solver.solve(math.radians(8.0), math.radians(8.0))
    state = solver.solve(math.radians(-5.0), math.radians(-5.0))
    assert state.status is GraspStatus.NO_CONTACT and not state.in_contact
    assert (state.d_r, state.d_l, state.energy, state.force_r) == (0.0, 0.0, 0.0, 0.0)
    assert math.isnan(state.x) and math.isnan(state.theta_obj) and not state.converged
    assert solver.tracked_theta_obj is None   # the next contact starts afresh


def test_outside_the_validity_domain_is_flagged():
    state = QuasiStaticSolver(GRIPPER).solve(math.radians(30.0), math.radians(30.0))
    assert state.status is GraspStatus.OUT_OF_DOMAIN
    assert state.converged and not state.valid and state.d_r > GRIPPER.fingertip.radius
    # a tilt beyond max_tilt with a shallow displacement is out of the domain too
    solver = QuasiStaticSolver(GRIPPER)
    for rotation in np.radians(np.arange(0.0, 45.0, 1.0)):
        state = solver.solve(math.radians(8.0) + rotation, math.radians(8.0) - rotation)
    tip = GRIPPER.fingertip
    assert state.status is GraspStatus.OUT_OF_DOMAIN and state.d_r < tip.radius
    assert abs(state.theta_obj - state.theta_r) > tip.max_tilt(state.d_r)


def test_no_local_minimum_left_when_the_object_is_squeezed_out():
    solver = QuasiStaticSolver(GRIPPER)
    statuses = []
    for rotation in np.radians(np.arange(0.0, 90.0, 1.0)):
        statuses.append(solver.solve(math.radians(8.0) + rotation, math.radians(8.0) - rotation))
    lost = next(s for s in statuses if s.status is GraspStatus.NO_MINIMUM)
    assert not lost.converged and math.isnan(lost.theta_obj) and math.isnan(lost.x)
    assert all(math.isnan(v)
               for v in (lost.d_r, lost.d_l, lost.energy, lost.force_r, lost.force_l))
    assert solver.tracked_theta_obj is None
    # just before, the right fingertip's displacement had shrunk towards zero: it was rolling off
    before = statuses[statuses.index(lost) - 1]
    assert before.converged and before.d_r < 0.1 * before.d_l


def test_solve_run_gives_solve_s_numbers_up_to_the_first_other_case():
    """Swings, open fingers, then a squeeze out of the domain: the columns of solve's states."""
    seq = swing_sequence(rate_hz=200.0, swings=1)
    opened = [(math.radians(-5.0), math.radians(-5.0))] * 3
    squeeze = [(math.radians(8.0) + r, math.radians(8.0) - r) for r in np.radians(range(90))]
    angles = [*zip(seq.theta_r.tolist(), seq.theta_l.tolist()), *opened, *squeeze]
    one, run = QuasiStaticSolver(GRIPPER), QuasiStaticSolver(GRIPPER)
    states = [one.solve(r, l) for r, l in angles]
    rows = run.solve_run([r for r, _ in angles], [l for _, l in angles])
    last = next(i for i, s in enumerate(states)
                if s.status not in (GraspStatus.OK, GraspStatus.NO_CONTACT))
    assert len(rows) == last > len(seq.theta_r) + len(opened)
    for state, row in zip(states, rows):
        assert RUN_COLUMNS[0] == 'ok' and row[0] == (state.status is GraspStatus.OK)
        assert state.force_r == state.force_l
        expected = tuple(getattr(state, name if name != 'force' else 'force_r')
                         for name in RUN_COLUMNS[1:])
        assert repr(tuple(row[1:])) == repr(expected)
    tracked = states[last - 1].theta_obj if states[last - 1].valid else None
    assert run.tracked_theta_obj == tracked


@pytest.mark.parametrize('theta_r, theta_l', [(float('nan'), 0.1), (0.1, float('inf')),
                                              (-float('inf'), 0.0), (None, 0.1), ('0.1', 0.1)])
def test_non_finite_input_is_a_clear_value_error(theta_r, theta_l):
    solver = QuasiStaticSolver(GRIPPER)
    with pytest.raises(ValueError, match='finite'):
        solver.solve(theta_r, theta_l)


@pytest.mark.parametrize('kwargs', [{'finger_length': 0.0}, {'finger_spacing': -0.07},
                                    {'object_width': float('nan')},
                                    {'object_offset': (float('inf'), 0.0)}])
def test_bad_geometry_is_rejected(kwargs):
    args = {'fingertip': HemisphericalFingertip(0.02, 0.304e6), 'finger_length': 0.051,
            'finger_spacing': 0.07, 'object_width': 0.03}
    args.update(kwargs)
    with pytest.raises(ValueError):
        TwoFingerGripper(**args)


def test_default_object_point_is_the_centre():
    assert GRIPPER.object_offset == (0.015, 0.0)
    state = QuasiStaticSolver(GRIPPER).solve(math.radians(8.0), math.radians(8.0))
    assert state.x == pytest.approx(GRIPPER.finger_spacing / 2, abs=1e-15)
