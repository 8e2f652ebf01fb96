"""softfinger_ros: quasi-static grasp of an object by two fingers with hemispherical soft fingertips.

The core (``fingertip``, ``gripper``, ``params``, ``swing``) is ROS-agnostic and SI throughout.
"""
from .fingertip import HemisphericalFingertip, quadrature_energy
from .gripper import GraspState, GraspStatus, QuasiStaticSolver, TwoFingerGripper
from .params import paper_gripper
from .swing import SwingSequence, swing_sequence

__all__ = ["HemisphericalFingertip", "quadrature_energy", "GraspState", "GraspStatus",
           "QuasiStaticSolver", "TwoFingerGripper", "paper_gripper", "SwingSequence",
           "swing_sequence"]
