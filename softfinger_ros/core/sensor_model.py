# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
What a gripper's sensors see of a grasp, as the model predicts it (Inoue & Hirai 2005).

Four kinds of measurement (docs/calibration.md), each compared channel by channel:

- ``orientation``: theta_obj [rad], the object's turn about z (a camera, motion capture);
- ``position``: the object's centre (x, y) in ``gripper_base`` [m], A + (W_obj / 2) n with
  A = O_l + (a - d_l) n (eqs. 10-11, 21-22);
- ``force``: the normal force's component along each fingertip's axis, F cos phi_i [N], what a
  load cell behind the fingertip reads (the face normal is tilted by phi_i from the fingertip's
  axis, eqs. 25-26);
- ``effort``: each joint's effort in the driver's convention and units,
  ``scale_i * sign_i * tau_i`` (docs/model.md, "Joint torques").

Every function takes numpy arrays or floats. The predicted efforts are
``joint_statics.minimum_joint_torques`` along the recording.
"""
from __future__ import annotations

from enum import StrEnum

import numpy as np
from softfinger_ros.core.gripper import TwoFingerGripper


class MeasurementKind(StrEnum):
    """What a measurement measures; the value is the name the statuses and files use."""

    ORIENTATION = 'orientation'     # the object's yaw theta_obj [rad]
    POSITION = 'position'           # its centre (x, y) [m]
    FORCE = 'force'                 # the fingertips' normal forces [N]
    EFFORT = 'effort'               # the finger joints' efforts [the driver's units]


KINDS = tuple(kind.value for kind in MeasurementKind)
CHANNELS = {'orientation': ('theta_obj',), 'position': ('x', 'y'),
            'force': ('right', 'left'), 'effort': ('right', 'left')}
UNITS = {'orientation': 'rad', 'position': 'm', 'force': 'N', 'effort': 'effort units'}


def object_centre(gripper: TwoFingerGripper, theta_r, theta_l, theta_obj, d_l):
    """Return (x, y) [m] of the object's centre in ``gripper_base`` (eqs. 10-11, 21-22)."""
    length = gripper.finger_length
    along_n = gripper.fingertip.radius - d_l + 0.5 * gripper.object_width
    return (length * np.sin(theta_l) + along_n * np.cos(theta_obj),
            length * np.cos(theta_l) + along_n * np.sin(theta_obj))


def axial_forces(theta_r, theta_l, theta_obj, force_r, force_l):
    """Return F_i cos phi_i [N]: each normal force along its fingertip's axis (eqs. 25-26)."""
    return force_r * np.cos(theta_obj - theta_r), force_l * np.cos(theta_obj + theta_l)


def wrapped(angle):
    """Return ``angle`` [rad] wrapped into [-pi, pi) (orientation residuals)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def centre_from_marker(x, y, yaw, marker_offset):
    """
    Return (x, y, theta_obj) of the object's centre from a tracked marker's planar pose.

    ``marker_offset = (along, across, yaw)``: the centre as seen from the marker, in the marker's
    frame [m, m], and the object's turn from the marker's [rad].
    """
    along, across, turn = marker_offset
    c, s = np.cos(yaw), np.sin(yaw)
    return x + c * along - s * across, y + s * along + c * across, wrapped(yaw + turn)
