# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
What the sensors see, predicted: joint torques, the object's centre, axial forces, the path.

The torques of the reduced energy (envelope theorem) against virtual work with the object held
(core.joint_statics) and a finite difference of eq. 27 with the object held; the centre against
the fingertip geometry by hand; the path settled next to a tracked branch against re-tracking.
"""
import math

import numpy as np
import pytest
from softfinger_ros.core.calibration import (CalibrationParameters, JointPath, predict_path,
                                             settle_path)
from softfinger_ros.core.gripper import GraspStatus, QuasiStaticSolver
from softfinger_ros.core.joint_statics import joint_torques, minimum_joint_torques
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.core.sensor_model import (axial_forces, centre_from_marker,
                                              object_centre, wrapped)
from softfinger_ros.core.swing import swing_sequence
from test_joint_statics import _held_energy, _solve, CASES


R = math.radians


def held_gradient(gripper, state, h=1e-6):
    """Return (dU/dtheta_r, dU/dtheta_l) of eq. 27 with the object held, central differences."""
    r, left = state.theta_r, state.theta_l
    return tuple((_held_energy(gripper, state, r + dr, left + dl)
                  - _held_energy(gripper, state, r - dr, left - dl)) / (2 * h)
                 for dr, dl in ((h, 0.0), (0.0, h)))


@pytest.mark.parametrize('gripper, right_deg, left_deg', CASES)
def test_minimum_torques_are_the_held_energy_derivatives(gripper, right_deg, left_deg):
    _, state = _solve(gripper, R(right_deg), R(left_deg))
    tau = minimum_joint_torques(gripper.finger_length, state.theta_r, state.theta_l,
                                state.theta_obj, state.d_r, state.d_l, state.force_r)
    assert tau == pytest.approx(joint_torques(gripper, state), rel=1e-10)
    assert tau == pytest.approx(held_gradient(gripper, state), rel=1e-6)


def test_centre_and_axial_forces_of_the_symmetric_grasp_by_hand():
    """Closed by 8 deg: the object upright midway, each face tilted by 8 deg on its fingertip."""
    gripper = paper_gripper()
    _, state = _solve(gripper, R(8.0), R(8.0))
    x, y = object_centre(gripper, state.theta_r, state.theta_l, state.theta_obj, state.d_l)
    assert x == pytest.approx(0.5 * gripper.finger_spacing, abs=1e-12)
    # the centre is level with the fingertip centres: L cos 8 deg
    assert y == pytest.approx(gripper.finger_length * math.cos(R(8.0)), abs=1e-12)
    forces = axial_forces(state.theta_r, state.theta_l, state.theta_obj, state.force_r,
                          state.force_l)
    assert forces == pytest.approx((49.07 * math.cos(R(8.0)),) * 2, abs=0.05)


def test_centre_is_the_solvers_object_point_in_asymmetric_grasps():
    gripper = paper_gripper()           # object point = the centre
    for right_deg, left_deg in [(28.0, -12.0), (12.0, 5.0), (-12.0, 28.0)]:
        _, state = _solve(gripper, R(right_deg), R(left_deg))
        centre = object_centre(gripper, state.theta_r, state.theta_l, state.theta_obj, state.d_l)
        assert centre == pytest.approx((state.x, state.y), abs=1e-12)


def test_marker_offset_moves_the_centre_in_the_markers_frame():
    x, y, theta = centre_from_marker(0.01, 0.02, R(90.0), (0.003, 0.001, R(-5.0)))
    assert (x, y) == pytest.approx((0.01 - 0.001, 0.02 + 0.003), abs=1e-15)
    assert theta == pytest.approx(R(85.0))
    assert wrapped(R(350.0)) == pytest.approx(R(-10.0))


PAPER = CalibrationParameters(0.304e6, 0.020, 0.051, 0.070, 0.030)


def _swing_path(offsets=(0.0, 0.0)):
    seq = swing_sequence(rate_hz=50.0, swings=1)
    n = len(seq)
    return JointPath(np.arange(n) * 20_000_000, seq.theta_r + offsets[0],
                     seq.theta_l + offsets[1], np.zeros(n, dtype=bool))


def test_path_prediction_tracks_as_the_solver_does():
    path = _swing_path()
    prediction = predict_path(PAPER, path)
    solver = QuasiStaticSolver(paper_gripper())
    states = [solver.solve(r, left) for r, left in zip(path.right_position.tolist(),
                                                       path.left_position.tolist())]
    assert [s.status.value for s in states] == prediction.status.tolist()
    ok = prediction.valid
    assert np.array_equal(prediction.theta_obj[ok], [s.theta_obj for s in states if s.valid])
    efforts = prediction.channels('effort')
    for i in np.nonzero(ok)[0][::25]:
        assert efforts[i] == pytest.approx(joint_torques(paper_gripper(), states[i]), rel=1e-9)
    open_fingers = prediction.status == GraspStatus.NO_CONTACT.value
    assert open_fingers.any() and np.all(efforts[open_fingers] == 0.0)
    assert np.all(np.isnan(prediction.channels('orientation')[open_fingers]))


def test_settling_next_to_a_branch_is_re_tracking():
    path = _swing_path()
    branch = predict_path(PAPER, path)
    same = settle_path(PAPER, path, branch)
    ok = branch.valid
    assert np.allclose(same.theta_obj[ok], branch.theta_obj[ok], rtol=0, atol=1e-13)
    assert np.allclose(same.force[ok], branch.force[ok], rtol=1e-12)
    nearby = PAPER.with_values({'object_width': 0.0301, 'right_offset': 1e-4,
                                'young_modulus': 0.31e6})
    settled, tracked = settle_path(nearby, path, branch), predict_path(nearby, path)
    both = ok & tracked.valid
    for kind in ('orientation', 'position', 'force', 'effort'):
        assert np.allclose(settled.channels(kind)[both], tracked.channels(kind)[both],
                           rtol=1e-10, atol=1e-13), kind
