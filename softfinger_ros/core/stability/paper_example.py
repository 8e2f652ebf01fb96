# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Watanabe's numerical example (Table I, Figs. 6-8): a hexagonal prism held by three fingertips.

Trap (b) (docs/stability.md, "Watanabe's Table I example and the two traps"): Table I puts p_c2
at 120 deg, but the grasping force it gives for I_m,
[-0.433 -0.75 0 | 0.866 0 0 | -0.433 0.75 0] N, balances (and is normal to the faces) only with
the second contact at 180 deg. This package's reading is **180 deg** (``SECOND_CONTACT_BALANCED``):
all three contacts push with 0.866 N along their normals. The literal reading
(``SECOND_CONTACT_AS_PRINTED`` = 120 deg) is also available: the second force then has a normal
component of 0.433 N (which sets Δr_2 through eq. 1) and a tangential 0.75 N, and the three forces
do not sum to zero. Both readings give the trends of Figs. 7-8.
"""
from __future__ import annotations

import math

import numpy as np
from softfinger_ros.core.stability.contact import deformation_from_force, SoftContact
from softfinger_ros.core.stability.manipulability import (fingertip_weight, manipulability_index,
                                                          object_weight)
from softfinger_ros.core.stability.wrench_space import (FrictionModel, object_wrench_vertices,
                                                        polyhedron_seed, wrench_index, WrenchIndex)


INRADIUS = 0.025                 # [m] hexagon's inscribed-circle radius
FINGERTIP_RADIUS = 0.01          # [m] r_i
MAX_FORCE = 1.0                  # [N] xi_i
FRICTION = FrictionModel(roughness_shear_product=30000.0 / math.pi, shape_constant=0.6,
                         tangential_segments=8, moment_segments=9)
GRASP_FORCE = np.array([-0.433, -0.75, 0.0, 0.866, 0.0, 0.0, -0.433, 0.75, 0.0])  # [N]
SECOND_CONTACT_BALANCED = 180.0  # [deg] this package's reading of p_c2
SECOND_CONTACT_AS_PRINTED = 120.0
STIFFNESS_RANGE = np.linspace(1e4, 1e5, 10)          # k_i [N/m^zeta] of Figs. 7-8
EXPONENTS = (1.5, 1.5 + 1.0 / 6.0, 1.5 + 1.0 / 3.0, 2.0)   # zeta of Figs. 7-8


def contact_angles(second_contact_deg: float = SECOND_CONTACT_BALANCED) -> tuple[float, ...]:
    """Face-centre angles [rad] of p_c1, p_c2, p_c3 (Table I)."""
    return tuple(math.radians(a) for a in (60.0, second_contact_deg, -60.0))


def table_one_contacts(stiffness: float, exponent: float,
                       second_contact_deg: float = SECOND_CONTACT_BALANCED,
                       forces: np.ndarray = GRASP_FORCE) -> list[SoftContact]:
    """
    Return the three contacts with Δr_i from the given grasping force (eq. 1).

    Δr_i follows from the force's normal component. k_i = pi E (Sec. III) enters both eq. 1
    and eq. 24 (E = k_i / pi).
    """
    contacts = []
    for angle, force in zip(contact_angles(second_contact_deg), np.reshape(forces, (3, 3))):
        outward = np.array([math.cos(angle), math.sin(angle), 0.0])
        normal = -outward
        f_n = max(float(force @ normal), 0.0)
        contacts.append(SoftContact(
            position=INRADIUS * outward, normal=normal, tangent=np.cross([0.0, 0.0, 1.0], normal),
            radius=FINGERTIP_RADIUS, deformation=deformation_from_force(f_n, stiffness, exponent),
            normal_force=f_n, stiffness=stiffness, exponent=exponent))
    return contacts


def table_one_manipulability(stiffness: float, exponent: float,
                             second_contact_deg: float = SECOND_CONTACT_BALANCED) -> float:
    """I_m (eq. 21) with W_fi = diag(1,1,1,r^2,r^2,r^2) and W_o = diag(1,1,1,.025,.025,.025)."""
    contacts = table_one_contacts(stiffness, exponent, second_contact_deg)
    return manipulability_index(contacts, np.zeros(3),
                                [fingertip_weight(FINGERTIP_RADIUS)] * 3, object_weight(INRADIUS))


def table_one_wrench_vertices(stiffness: float, exponent: float,
                              second_contact_deg: float = SECOND_CONTACT_BALANCED) -> np.ndarray:
    """
    Return the 3 x 67 object-wrench vertices of eq. 32 with W_fo = diag(1,1,1,40,40,40).

    With xi_i = 1 N.
    """
    contacts = table_one_contacts(stiffness, exponent, second_contact_deg)
    return object_wrench_vertices(contacts, np.zeros(3), FRICTION, stiffness / math.pi,
                                  [MAX_FORCE] * 3, INRADIUS)


def table_one_wrench_index(stiffness: float, exponent: float,
                           second_contact_deg: float = SECOND_CONTACT_BALANCED) -> WrenchIndex:
    """I_f (eq. 35) from eq. 32."""
    points = table_one_wrench_vertices(stiffness, exponent, second_contact_deg)
    return wrench_index(points, polyhedron_seed(FRICTION.tangential_segments,
                                                FRICTION.moment_segments, points))
