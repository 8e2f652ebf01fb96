# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The torques the finger joints hold in a grasp: statics by virtual work (Inoue & Hirai 2005).

With the object held still, turning finger i by d theta_i changes the grasp's energy (eq. 27) by
tau_i d theta_i, so the joint holds tau_i = dU/d theta_i (closing positive: a positive torque
resists closing). Holding the object fixes its faces: the fingertip's displacement into its face
changes as its centre moves along the face normal, d d_i / d theta_i = L cos phi_i (from the
fingertip centres of eqs. 10-11 and the faces of eqs. 17-20), and the face tilt changes as the
finger turns, d phi_r / d theta_r = -1, d phi_l / d theta_l = +1 (eqs. 25-26). With
dU/dd = F (the normal force) and dU/dphi = -M (the elastic moment of eq. 6's closed form):

    tau_r = F_r L cos phi_r + M_r,    tau_l = F_l L cos phi_l - M_l.

At the tracked minimum these equal the derivatives of the minimum's energy along each joint
(the envelope theorem), which is how the tests check them besides a finite difference with the
object held. docs/model.md, "Joint torques", states the convention.

Along a recorded path (calibration) the same torques come from the envelope theorem on the
reduced energy U*(theta_obj) of the tracked minimum, at fixed theta_obj, where both fingertips
push with the same force F: with D = d_r + d_l, C = cos phi_r + cos phi_l,
dD/dtheta_i = L cos phi_i (eqs. 17-20) and dC/dtheta_r = sin phi_r, dC/dtheta_l = -sin phi_l,

    tau_r = F (L cos phi_r - 2 D sin phi_r / (3 C)),
    tau_l = F (L cos phi_l + 2 D sin phi_l / (3 C)),

on numpy arrays (:func:`minimum_joint_torques`; the tests hold both derivations equal).
"""

from __future__ import annotations

import math

import numpy as np

from softfinger_ros.core.gripper import GraspState, GraspStatus, TwoFingerGripper


def joint_torques(gripper: TwoFingerGripper, state: GraspState) -> tuple[float, float]:
    """
    Return (tau_r, tau_l) [N m], the torques the right and left joints hold at ``state``.

    Closing positive, in the model's convention (docs/model.md, "Frames and signs"). Zero with
    no contact, NaN without a minimum; a state outside the validity domain gets its (flagged)
    values like every other output.
    """
    if state.status is GraspStatus.NO_CONTACT:
        return 0.0, 0.0
    if not state.converged:
        return math.nan, math.nan
    length, stiffness = gripper.finger_length, math.pi * gripper.fingertip.young_modulus
    torques = []
    for d, phi, side in ((state.d_r, state.theta_obj - state.theta_r, 1.0),
                         (state.d_l, state.theta_obj + state.theta_l, -1.0)):
        # the fingertip's closed forms (eq. 6) in scalars: solver_node calls this per message
        d, cos = max(float(d), 0.0), math.cos(phi)
        force = stiffness * d * d / (cos * cos)                          # F = pi E d^2 / cos^2
        moment = -2.0 * force * d * math.sin(phi) / (3.0 * cos)         # M = -dU/dphi
        torques.append(force * length * cos + side * moment)
    return torques[0], torques[1]


def converged_joint_torques(gripper: TwoFingerGripper, theta_r, theta_l, theta_obj, d_r, d_l
                            ) -> tuple[np.ndarray, np.ndarray]:
    """
    Return :func:`joint_torques` of many converged states, on arrays, bit for bit.

    The same operations in the same order, with ``math.cos`` and ``math.sin`` (numpy's may differ
    from them in the last bit), so the offline ``process`` writes what solver_node publishes.
    """
    length, stiffness = gripper.finger_length, math.pi * gripper.fingertip.young_modulus
    torques = []
    for d, phi, side in ((np.asarray(d_r, float), np.asarray(theta_obj) - theta_r, 1.0),
                         (np.asarray(d_l, float), np.asarray(theta_obj) + theta_l, -1.0)):
        angles = phi.tolist()
        d = np.maximum(d, 0.0)
        cos = np.fromiter(map(math.cos, angles), float, len(angles))
        sin = np.fromiter(map(math.sin, angles), float, len(angles))
        force = stiffness * d * d / (cos * cos)
        moment = -2.0 * force * d * sin / (3.0 * cos)
        torques.append(force * length * cos + side * moment)
    return torques[0], torques[1]


def minimum_joint_torques(finger_length: float, theta_r, theta_l, theta_obj, d_r, d_l, force):
    """
    Return (tau_r, tau_l) [N m] at a tracked minimum, closing positive, on arrays (module doc).

    ``force`` is the normal force of both fingertips there; 0 force (no contact) gives 0.
    """
    cos_r, cos_l = np.cos(theta_obj - theta_r), np.cos(theta_obj + theta_l)
    sin_r, sin_l = np.sin(theta_obj - theta_r), np.sin(theta_obj + theta_l)
    moment_arm = 2.0 * (d_r + d_l) / (3.0 * (cos_r + cos_l))
    return (force * (finger_length * cos_r - moment_arm * sin_r),
            force * (finger_length * cos_l + moment_arm * sin_l))
