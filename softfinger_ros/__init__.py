# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
softfinger_ros: quasi-static grasp of an object by two fingers with hemispherical soft fingertips.

The core (``fingertip``, ``gripper``, ``paper_parameters``, ``swing``) is ROS-agnostic and SI
throughout; its classes are importable from here, loaded on first use.
"""
import importlib
import os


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


def one_blas_thread() -> None:
    """
    Make OpenBLAS compute in the calling thread, unless ``OPENBLAS_NUM_THREADS`` is set.

    The package's matrices are small (6 x 134 at most): OpenBLAS's extra threads only spin, and
    took a second core from ``softfinger process`` (docs/benchmarks.md). Effective only before
    numpy is first imported: the console scripts call it first.
    """
    os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
