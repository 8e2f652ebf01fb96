# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The package's one place for the frame conventions of docs/model.md ("Frames and signs").

Rotations about z as quaternions (x, y, z, w) and back (REP-103: counter-clockwise positive),
and the mapping between a driver's joint position and the model's closing angle,
``theta = sign * (position - offset)`` [rad] (docs/model.md, "Joint mapping").
"""
from __future__ import annotations

import math


def quaternion_about_z(theta: float) -> tuple[float, float, float, float]:
    """Return (x, y, z, w) of a rotation by ``theta`` [rad] about z."""
    return 0.0, 0.0, math.sin(0.5 * theta), math.cos(0.5 * theta)


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """
    Return the yaw [rad] in (-pi, pi] of a quaternion (the z angle of its z-y-x Euler angles).

    Any scale (it is divided out first, so 1e300 does not overflow):
    ``atan2(2 (w z + x y), w^2 + x^2 - y^2 - z^2)``. For a rotation about z only this is
    ``2 atan2(z, w)`` wrapped; a tilted quaternion keeps the heading of its x axis.
    """
    scale = max(abs(x), abs(y), abs(z), abs(w))
    if scale > 0.0:
        x, y, z, w = x / scale, y / scale, z / scale, w / scale
    return math.atan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)


def closing_angle(sign, position, offset):
    """Return the model's closing angle [rad] of a driver position (floats or numpy arrays)."""
    return sign * (position - offset)


def driver_position(sign, theta, offset):
    """Return the driver position of a model closing angle: ``offset + sign * theta``."""
    return offset + sign * theta
