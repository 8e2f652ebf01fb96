# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The paper's simulation parameters (Inoue & Hirai 2005, Sec. V-B) in SI units.

The paper gives E = 0.304 MPa, a = 20 mm (40 mm diameter) and L = 51 mm; it does not give the
widths. This package's defaults, W_obj = 30 mm and W_fi = W_obj + 2a = 70 mm, make the fingertips
just touch the object when the fingers are parallel (phase 0).
"""
from __future__ import annotations

from softfinger_ros.core.fingertip import HemisphericalFingertip
from softfinger_ros.core.gripper import TwoFingerGripper


PAPER_YOUNG_MODULUS = 0.304e6   # [Pa]
PAPER_FINGERTIP_RADIUS = 0.020  # [m]
PAPER_FINGER_LENGTH = 0.051     # [m]
DEFAULT_OBJECT_WIDTH = 0.030    # [m]
DEFAULT_FINGER_SPACING = DEFAULT_OBJECT_WIDTH + 2 * PAPER_FINGERTIP_RADIUS  # [m]


def paper_gripper(object_offset: tuple[float, float] | None = None) -> TwoFingerGripper:
    """
    Return the gripper of the paper's simulation.

    ``object_offset`` defaults to the object's centre.
    """
    return TwoFingerGripper(
        HemisphericalFingertip(radius=PAPER_FINGERTIP_RADIUS, young_modulus=PAPER_YOUNG_MODULUS),
        finger_length=PAPER_FINGER_LENGTH,
        finger_spacing=DEFAULT_FINGER_SPACING,
        object_width=DEFAULT_OBJECT_WIDTH,
        object_offset=object_offset,
    )
