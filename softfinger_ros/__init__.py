# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
softfinger_ros: quasi-static grasp of an object by two fingers with hemispherical soft fingertips.

The core (``fingertip``, ``gripper``, ``params``, ``swing``) is ROS-agnostic and SI throughout.
"""
from softfinger_ros.core.fingertip import HemisphericalFingertip, quadrature_energy
from softfinger_ros.core.gripper import (GraspState, GraspStatus, QuasiStaticSolver,
                                         TwoFingerGripper)
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.core.swing import swing_sequence, SwingSequence


__all__ = ['HemisphericalFingertip', 'quadrature_energy', 'GraspState', 'GraspStatus',
           'QuasiStaticSolver', 'TwoFingerGripper', 'paper_gripper', 'SwingSequence',
           'swing_sequence']
