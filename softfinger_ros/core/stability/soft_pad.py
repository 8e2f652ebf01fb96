# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Soft pad stiffness and its slip and roll limits (Cutkosky & Wright 1986, Secs. 3 and 4.3).

A rectangular elastomer pad of sides ``width`` x ``height`` (the contact area A = w h) and
``thickness`` t, modulus E and shear modulus G = E / (2 (1 + nu)), G = E / 3 for rubber
(nu = 1/2). First-order stiffnesses (Sec. 4.3, superposed): compression E A / t (4.3.3), shear
G A / t (4.3.2), bending E I / t (4.3.1) and torsion G J / t (4.3.4), with I and J = I_ww + I_hh
the section's second and polar moments; for a square pad bending is B k_p and torsion
(2/3) B k_p with B = A / 12 (Sec. 5.3). Friction is the shearing model (eq. 2): the interface
slips when the shear stress reaches tau_slip, so the largest shear force is A tau_slip whatever
the normal load.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

from softfinger_ros.core.fingertip import require_positive


@dataclass(frozen=True)
class SoftPad:
    """Rectangular pad: ``width``, ``height``, ``thickness`` [m], ``young_modulus`` [Pa], nu."""

    width: float
    height: float
    thickness: float
    young_modulus: float
    poisson_ratio: float = 0.5

    def __post_init__(self) -> None:
        require_positive(width=self.width, height=self.height, thickness=self.thickness,
                         young_modulus=self.young_modulus)
        if not 0.0 <= self.poisson_ratio <= 0.5:
            raise ValueError(f'poisson_ratio must lie in [0, 0.5], got {self.poisson_ratio!r}')

    @classmethod
    def square(cls, area: float, thickness: float, young_modulus: float,
               poisson_ratio: float = 0.5) -> 'SoftPad':
        """Return a square pad of the given contact ``area`` [m^2]."""
        side = math.sqrt(area)
        return cls(side, side, thickness, young_modulus, poisson_ratio)

    @property
    def area(self) -> float:
        """Return the contact area A = w h [m^2]."""
        return self.width * self.height

    @property
    def shear_modulus(self) -> float:
        """G = E / (2 (1 + nu)) [Pa]; E / 3 for nu = 1/2."""
        return self.young_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def compressive_stiffness(self) -> float:
        """k_p = E A / t [N/m] (Sec. 4.3.3)."""
        return self.young_modulus * self.area / self.thickness

    @property
    def shear_stiffness(self) -> float:
        """G A / t [N/m] (Sec. 4.3.2)."""
        return self.shear_modulus * self.area / self.thickness

    def bending_stiffness(self, about_width_axis: bool = True) -> float:
        """E I / t [N m/rad] (Sec. 4.3.1); I = w h^3 / 12 for bending about the axis along w."""
        w, h = (self.width, self.height) if about_width_axis else (self.height, self.width)
        return self.young_modulus * w * h ** 3 / 12.0 / self.thickness

    @property
    def torsional_stiffness(self) -> float:
        """G J / t [N m/rad], J = A (w^2 + h^2) / 12 (Sec. 4.3.4; warping neglected: thin pad)."""
        polar = self.area * (self.width ** 2 + self.height ** 2) / 12.0
        return self.shear_modulus * polar / self.thickness

    @property
    def equivalent_radius(self) -> float:
        """r_o = sqrt(A / pi) [m]: the round pad of equal area used for the torsion slip limits."""
        return math.sqrt(self.area / math.pi)

    def shear_capacity(self, tau_slip: float) -> float:
        """Largest shear force A tau_slip [N] before the interface slips (eq. 2)."""
        return self.area * tau_slip

    def friction_coefficient(self, tau_slip: float, normal_force: float) -> float:
        """
        Return the Coulomb coefficient the shearing model amounts to at this load.

        It is A tau_slip / f_n.
        """
        return self.shear_capacity(tau_slip) / normal_force

    def roll_moment_limit(self, normal_force: float, about_width_axis: bool = True) -> float:
        """
        Bending moment f_n s / 6 [N m] at which one edge goes tensile and the pad rolls (eq. 8).

        ``s`` is the side perpendicular to the bending axis (h for the axis along w).
        """
        side = self.height if about_width_axis else self.width
        return rectangular_roll_moment_limit(normal_force, side)

    def torsion_slip_start_torque(self, tau_slip: float) -> float:
        """Torque [N m] at which the rim of the equal-area round pad starts to slip (eq. 13)."""
        return torsion_slip_start_torque(self.equivalent_radius, tau_slip)

    def torsion_full_slip_torque(self, tau_slip: float) -> float:
        """Torque [N m] for full slip of the equal-area round pad, 4/3 of the start (eq. 15)."""
        return torsion_full_slip_torque(self.equivalent_radius, tau_slip)

    def torsion_torque(self, twist: float, tau_slip: float) -> float:
        """Torque [N m] to twist the equal-area round pad by ``twist`` [rad] (eqs. 12-14)."""
        return round_pad_torsion_torque(twist, self.equivalent_radius, self.thickness,
                                        self.shear_modulus, tau_slip)


def rectangular_roll_moment_limit(normal_force: float, side: float) -> float:
    """f_n s / 6 [N m]: the no-tension limit of a uniformly loaded rectangle of side s (eq. 8)."""
    return normal_force * side / 6.0


def circular_roll_moment_limit(normal_force: float, radius: float) -> float:
    """f_n a / 4 [N m]: eq. 8's argument for a round patch of radius a (kern radius a / 4)."""
    return normal_force * radius / 4.0


def torsion_slip_start_torque(radius: float, tau_slip: float) -> float:
    """Return pi r^3 tau_slip / 2 [N m]: the rim shear stress T r / J reaches tau_slip (eq. 13)."""
    return 0.5 * math.pi * radius ** 3 * tau_slip


def torsion_full_slip_torque(radius: float, tau_slip: float) -> float:
    """2 pi r^3 tau_slip / 3 [N m]: tau_slip over the whole disc (eq. 15), 4/3 of eq. 13."""
    return 2.0 * math.pi * radius ** 3 * tau_slip / 3.0


def round_pad_torsion_torque(twist: float, radius: float, thickness: float, shear_modulus: float,
                             tau_slip: float) -> float:
    """
    Torque [N m] of a round pad twisted by ``twist`` [rad] (eq. 14).

    Slip spreads from the rim: the stress G r twist / t is elastic inside
    r_slip = tau_slip t / (G twist) and equal to tau_slip outside it:
    T = (2 pi tau_slip r^3 / 3) (1 - (r_slip / r)^3 / 4) once r_slip < r.
    """
    twist = abs(twist)
    if twist == 0.0:
        return 0.0
    slip_radius = tau_slip * thickness / (shear_modulus * twist)
    if slip_radius >= radius:
        return shear_modulus * (0.5 * math.pi * radius ** 4) * twist / thickness
    return torsion_full_slip_torque(radius, tau_slip) * (1.0 - 0.25 * (slip_radius / radius) ** 3)
