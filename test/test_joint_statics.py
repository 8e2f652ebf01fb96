# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Joint torques against the energy with the object held, the minimum's energy and hand statics."""

import math

import numpy as np
import pytest

from softfinger_ros.core.fingertip import HemisphericalFingertip
from softfinger_ros.core.gripper import GraspStatus, QuasiStaticSolver, TwoFingerGripper
from softfinger_ros.core.joint_statics import joint_torques
from softfinger_ros.core.paper_parameters import paper_gripper

OTHER = TwoFingerGripper(HemisphericalFingertip(0.015, 0.6 * 0.304e6), 0.06, 0.058, 0.026)
CASES = [(paper_gripper(), 8.0, 8.0), (paper_gripper(), 28.0, -12.0),
         (paper_gripper(), -12.0, 28.0), (paper_gripper(), 12.0, 5.0),
         (OTHER, 10.0, 10.0), (OTHER, 12.0, 7.0)]


def _solve(gripper, theta_r, theta_l):
    """Return the state tracked from closing both fingers to (theta_r, theta_l) [rad]."""
    solver = QuasiStaticSolver(gripper)
    for s in np.linspace(0.0, 1.0, 60):
        state = solver.solve(s * theta_r, s * theta_l) if s else solver.solve(0.0, 0.0)
    return solver, state


def _held_energy(gripper, state, theta_r, theta_l):
    """Return eq. 27 with the object where ``state`` holds it and the fingers at the angles."""
    tip, a = gripper.fingertip, gripper.fingertip.radius
    n = np.array([math.cos(state.theta_obj), math.sin(state.theta_obj)])
    _, o_l0 = gripper.fingertip_centres(state.theta_r, state.theta_l)
    left_face = o_l0 @ n + a - state.d_l        # n . X on the object's left face
    o_r, o_l = gripper.fingertip_centres(theta_r, theta_l)
    d_r = left_face + gripper.object_width + a - o_r @ n
    d_l = o_l @ n + a - left_face
    return (tip.energy(d_r, state.theta_obj - theta_r)
            + tip.energy(d_l, state.theta_obj + theta_l))


@pytest.mark.parametrize('gripper, right_deg, left_deg', CASES)
def test_torques_are_the_energy_derivative_with_the_object_held(gripper, right_deg, left_deg):
    _, state = _solve(gripper, math.radians(right_deg), math.radians(left_deg))
    assert state.status is GraspStatus.OK
    h = 1e-6
    r, left = state.theta_r, state.theta_l
    fd_r = (_held_energy(gripper, state, r + h, left)
            - _held_energy(gripper, state, r - h, left)) / (2 * h)
    fd_l = (_held_energy(gripper, state, r, left + h)
            - _held_energy(gripper, state, r, left - h)) / (2 * h)
    assert abs(_held_energy(gripper, state, r, left) - state.energy) < 1e-9 * state.energy
    tau_r, tau_l = joint_torques(gripper, state)
    assert tau_r == pytest.approx(fd_r, rel=1e-6)
    assert tau_l == pytest.approx(fd_l, rel=1e-6)


@pytest.mark.parametrize('gripper, right_deg, left_deg', CASES)
def test_torques_are_the_derivatives_of_the_tracked_minimum(gripper, right_deg, left_deg):
    """The envelope theorem: holding the object or letting it settle gives the same first order."""
    solver, state = _solve(gripper, math.radians(right_deg), math.radians(left_deg))
    h = 1e-6

    def minimum(theta_r, theta_l):
        solver.track_from(state.theta_obj)
        return solver.solve(theta_r, theta_l).energy
    r, left = state.theta_r, state.theta_l
    fd_r = (minimum(r + h, left) - minimum(r - h, left)) / (2 * h)
    fd_l = (minimum(r, left + h) - minimum(r, left - h)) / (2 * h)
    tau_r, tau_l = joint_torques(gripper, state)
    assert tau_r == pytest.approx(fd_r, rel=1e-5)
    assert tau_l == pytest.approx(fd_l, rel=1e-5)


@pytest.mark.parametrize('degrees', [2.0, 8.0, 12.0])
def test_symmetric_grasp_by_hand_statics(degrees):
    """
    Each fingertip pushed back along the face normal by F, plus the face's elastic moment.

    Left finger, object upright (n = x): the object pushes the fingertip centre O_l with
    f = (-F, 0); closing turns the finger clockwise (about -z), so the load's torque against
    closing is -(O_l x f)_z... = F L cos theta; the face, tilted by theta on the fingertip,
    resists further tilt with the elastic moment M (< 0 for theta > 0), which the joint holds
    too. Mirror symmetry gives the right finger the same torque.
    """
    gripper = paper_gripper()
    theta = math.radians(degrees)
    _, state = _solve(gripper, theta, theta)
    assert abs(state.theta_obj) < 1e-12 and state.force_l == pytest.approx(state.force_r)
    o_r, o_l = gripper.fingertip_centres(theta, theta)
    force_on_tip = np.array([-state.force_l, 0.0])
    cross_z = o_l[0] * force_on_tip[1] - o_l[1] * force_on_tip[0]
    moment = gripper.fingertip.elastic_moment(state.d_l, theta)
    expected = cross_z - moment
    tau_r, tau_l = joint_torques(gripper, state)
    assert tau_l == pytest.approx(expected, rel=1e-12)
    assert tau_r == pytest.approx(tau_l, rel=1e-12)
    assert tau_l > 0.0                       # the joints push closing to hold the object
    if degrees == 8.0:                      # the paper's phase 1: F = 49 N, L = 51 mm
        assert state.force_l == pytest.approx(49.07, abs=0.05)
        assert tau_l == pytest.approx(49.07 * 0.051 * math.cos(theta) + 0.0326, abs=2e-3)


def test_no_contact_holds_nothing_and_a_lost_minimum_is_nan():
    gripper = paper_gripper()
    open_state = QuasiStaticSolver(gripper).solve(0.0, 0.0)
    assert open_state.status is GraspStatus.NO_CONTACT
    assert joint_torques(gripper, open_state) == (0.0, 0.0)
    lost = open_state._replace(status=GraspStatus.NO_MINIMUM)
    assert all(math.isnan(t) for t in joint_torques(gripper, lost))
