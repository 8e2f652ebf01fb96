# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
A fingertip contact as the stability indices see it (Watanabe, Fig. 1; SI units, 3-D).

Planar grasps are embedded in 3-D with z out of the plane, so every index is computed with the
same formulas as the paper's three-finger example.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _unit(vector) -> np.ndarray:
    v = np.asarray(vector, dtype=float).reshape(3)
    norm = float(np.linalg.norm(v))
    if not np.isfinite(norm) or norm == 0.0:
        raise ValueError(f'expected a non-zero finite 3-vector, got {vector!r}')
    return v / norm


@dataclass(frozen=True, eq=False)
class SoftContact:
    """
    One hemispherical fingertip touching a flat face of a rigid object.

    ``position`` p_ci [m]: centre of the contact patch; ``normal`` n_i: unit normal pointing into
    the object; ``tangent`` t_1i: a unit vector in the face (t_2i = n_i x t_1i completes the
    frame); ``radius`` r_i [m] of the hemisphere; ``deformation`` Δr_i [m]
    (eq. 2: p_ci = p_i + (r_i - Δr_i) n_i);
    ``normal_force`` f_ni [N]; ``stiffness`` k_i [N/m^ζ] and ``exponent`` ζ of eq. 1, f_n = k Δr^ζ.
    """

    position: np.ndarray
    normal: np.ndarray
    tangent: np.ndarray
    radius: float
    deformation: float
    normal_force: float
    stiffness: float
    exponent: float = 2.0

    def __post_init__(self) -> None:
        n = _unit(self.normal)
        t = np.asarray(self.tangent, dtype=float).reshape(3)
        t = _unit(t - (t @ n) * n)
        object.__setattr__(self, 'normal', n)
        object.__setattr__(self, 'tangent', t)
        object.__setattr__(self, 'position', np.asarray(self.position, dtype=float).reshape(3))
        if not (self.radius > 0 and 0 <= self.deformation <= self.radius):
            raise ValueError(f'need radius > 0 and 0 <= deformation <= radius, got '
                             f'{self.radius!r}, {self.deformation!r}')
        if not (self.normal_force >= 0 and self.stiffness > 0 and self.exponent > 0):
            raise ValueError('normal_force must be >= 0, stiffness and exponent > 0')

    @property
    def binormal(self) -> np.ndarray:
        """t_2i = n_i x t_1i."""
        return np.cross(self.normal, self.tangent)

    @property
    def fingertip_centre(self) -> np.ndarray:
        """p_i = p_ci - (r_i - Δr_i) n_i (eq. 2) [m]."""
        return self.position - (self.radius - self.deformation) * self.normal

    def rotated(self, rotation: np.ndarray, translation=(0.0, 0.0, 0.0)) -> 'SoftContact':
        """
        Return the same contact seen after the rigid motion x -> R x + p.

        For invariance checks.
        """
        R = np.asarray(rotation, dtype=float)
        return SoftContact(R @ self.position + np.asarray(translation, float), R @ self.normal,
                           R @ self.tangent, self.radius, self.deformation, self.normal_force,
                           self.stiffness, self.exponent)


def deformation_from_force(normal_force: float, stiffness: float, exponent: float) -> float:
    """Δr = (f_n / k)^(1/ζ), the inverse of eq. 1 [m]."""
    return (normal_force / stiffness) ** (1.0 / exponent)


def skew(v: np.ndarray) -> np.ndarray:
    """[v x], the cross-product matrix."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
