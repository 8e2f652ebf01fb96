# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
softfinger_ros: quasi-static grasp of an object by two fingers with hemispherical soft fingertips.

The core (``fingertip``, ``gripper``, ``paper_parameters``, ``swing``) is ROS-agnostic and SI
throughout; its classes are importable from here, loaded on first use.
"""
import importlib


_EXPORTS = {'HemisphericalFingertip': 'fingertip', 'quadrature_energy': 'fingertip',
            'GraspState': 'gripper', 'GraspStatus': 'gripper', 'QuasiStaticSolver': 'gripper',
            'TwoFingerGripper': 'gripper', 'paper_gripper': 'paper_parameters',
            'SwingSequence': 'swing', 'swing_sequence': 'swing'}
__all__ = list(_EXPORTS)


def __getattr__(name: str):
    """
    Return the core's ``name``, imported on first use (PEP 562).

    So importing the package (every console script does) loads no numpy or scipy before its
    entry point runs.
    """
    if name not in _EXPORTS:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    return getattr(importlib.import_module(f'softfinger_ros.core.{_EXPORTS[name]}'), name)
