# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Hemispherical soft fingertip (Inoue & Hirai, ICRA 2005, eqs. 1-9).

Fingertip frame: origin at the centre of the hemisphere's flat base, z along its axis toward
the object. The object face is the plane ``x sin(theta) + z cos(theta) = a - d``: ``d`` is the
maximum displacement along the face normal, ``theta`` the tilt of the face from the base.

Everything is SI: metres, radians, pascals, newtons, joules.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np


def require_positive(**values: float) -> None:
    """Raise ValueError naming the first value that is not a finite positive int or float."""
    for name, value in values.items():
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f'{name} must be a finite positive number, got {value!r}')


@dataclass(frozen=True)
class HemisphericalFingertip:
    """
    Virtual-spring model of a hemispherical soft fingertip.

    ``radius`` a [m] and ``young_modulus`` E [Pa]. The double integral of eq. 6 has the closed
    form ``U = pi E d^3 / (3 cos^2 theta)`` (independent of a), checked in the tests against
    :func:`quadrature_energy`, an independent numerical quadrature of eqs. 6-9.
    """

    radius: float
    young_modulus: float

    def __post_init__(self) -> None:
        require_positive(radius=self.radius, young_modulus=self.young_modulus)

    def energy(self, d, theta):
        """Elastic potential energy U(d, theta) [J] (eq. 6, closed form); 0 for d <= 0."""
        d = np.maximum(d, 0.0)
        return math.pi * self.young_modulus * d ** 3 / (3.0 * np.cos(theta) ** 2)

    def normal_force(self, d, theta):
        """Force along the face normal, dU/dd = pi E d^2 / cos^2 theta [N]; 0 for d <= 0."""
        d = np.maximum(d, 0.0)
        return math.pi * self.young_modulus * d ** 2 / np.cos(theta) ** 2

    def elastic_moment(self, d, theta):
        """Moment -dU/dtheta [N m] driving the face back to theta = 0 (the minimum of Fig. 5)."""
        d = np.maximum(d, 0.0)
        c = np.cos(theta)
        return -2.0 * math.pi * self.young_modulus * d ** 3 * np.sin(theta) / (3.0 * c ** 3)

    def energy_second_derivatives(self, d, theta):
        """
        (d^2U/dd^2 [N/m], d^2U/dd dtheta [N], d^2U/dtheta^2 [N m/rad]) of eq. 6's closed form.

        With k = pi E / 3: 6 k d sec^2, 6 k d^2 sec^2 tan and 2 k d^3 sec^2 (2 tan^2 + sec^2);
        0 for d <= 0.
        """
        d = np.maximum(d, 0.0)
        k = math.pi * self.young_modulus / 3.0
        sec2, tan = 1.0 / np.cos(theta) ** 2, np.tan(theta)
        return (6.0 * k * d * sec2, 6.0 * k * d * d * sec2 * tan,
                2.0 * k * d ** 3 * sec2 * (2.0 * tan * tan + sec2))

    def max_tilt(self, d):
        """
        Largest |theta| [rad] for which the face does not cut below the base.

        See docs/model.md, "Validity domain". ``atan((a - d) / sqrt(2 a d - d^2))``; pi/2 at d = 0,
        0 at d = a.
        """
        a = self.radius
        d = np.asarray(d, dtype=float)
        return np.arctan2(a - d, np.sqrt(np.maximum(2.0 * a * d - d * d, 0.0)))

    def validity_margin(self, d, theta):
        """
        Signed distance to the model's validity domain: (a - d) [m] and max_tilt - |theta| [rad].

        Both must be positive (the first) and non-negative (the second) for the model to hold.
        """
        return self.radius - np.asarray(d, dtype=float), self.max_tilt(d) - np.abs(theta)

    def in_domain(self, d, theta):
        """Elementwise: 0 <= d < a and |theta| <= max_tilt(d)."""
        depth_margin, tilt_margin = self.validity_margin(d, theta)
        return (np.asarray(d) >= 0) & (depth_margin > 0) & (tilt_margin >= 0)

    def is_valid(self, d, theta) -> bool:
        """Return true if every (d, theta) is in the domain (:meth:`in_domain`)."""
        return bool(np.all(self.in_domain(d, theta)))


def quadrature_energy(fingertip: HemisphericalFingertip, d: float, theta: float,
                      rel_tol: float = 1e-10) -> float:
    """
    Compute a reference U(d, theta) [J] by adaptive double quadrature of eqs. 6-9.

    Slow; for the tests and the benchmark. Integrates ``1/2 E eps^2 l0`` with
    ``l0 = sqrt(a^2 - x^2 - y^2)``, shrinkage ``PQ = l0 - (a - d - x sin theta)/cos theta`` and
    ``eps = PQ / l0`` (eqs. 2-3) over the projected contact ellipse x in [A, B] (eqs. 7-8),
    |y| <= b(x) (eq. 9).
    """
    a, young = fingertip.radius, fingertip.young_modulus
    if not fingertip.is_valid(d, theta):       # also 0 <= d < a
        raise ValueError(f"(d={d!r}, theta={theta!r}) is outside the model's validity domain")
    if d == 0.0:
        return 0.0
    c = a - d
    s, co = math.sin(theta), math.cos(theta)
    rho = math.sqrt(a * a - c * c)
    x_a, x_b = c * s - co * rho, c * s + co * rho

    def half_width(x: float) -> float:
        return math.sqrt(max(a * a - x * x - ((c - x * s) / co) ** 2, 0.0))

    def energy_density(y: float, x: float) -> float:
        l0 = math.sqrt(max(a * a - x * x - y * y, 0.0))
        if l0 == 0.0:
            return 0.0
        shrinkage = l0 - (c - x * s) / co
        return 0.5 * young * shrinkage * shrinkage / l0

    from scipy import integrate     # here: the nodes never need it, and it costs their start-up

    value, _ = integrate.dblquad(energy_density, x_a, x_b, lambda x: -half_width(x), half_width,
                                 epsabs=0.0, epsrel=rel_tol)
    return value
