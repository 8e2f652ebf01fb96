# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Grasp stability indices (Cutkosky & Wright 1986; Watanabe), ROS-agnostic, SI units.

Entry point for the live grasp: :func:`evaluate_grasp` (all families, or a subset so that a node
can rate-limit the expensive generable-wrench index), with :class:`StabilityParams`.
"""
from softfinger_ros.core.stability.contact import deformation_from_force, SoftContact
from softfinger_ros.core.stability.contact_stiffness import (curved_grasp_stiffness,
                                                             FingerStiffness, GraspStiffness,
                                                             PadStiffness, pointed_grasp_stiffness,
                                                             soft_grasp_stiffness,
                                                             soft_pad_stiffness)
from softfinger_ros.core.stability.grasp import (ALL_FAMILIES, CHEAP_FAMILIES, evaluate_grasp,
                                                 evaluate_manipulability, evaluate_slip_roll,
                                                 evaluate_stiffness, evaluate_wrench, Family,
                                                 grasp_contacts, GraspContacts, GraspStability,
                                                 ManipulabilityReport, SlipRollReport,
                                                 StabilityParams, StiffnessReport, wrench_vertices,
                                                 WrenchReport)
from softfinger_ros.core.stability.grasp_stiffness import (CUTKOSKY_PAD_SHEAR_RATIO,
                                                           live_grasp_stiffness,
                                                           LiveGraspStiffness)
from softfinger_ros.core.stability.manipulability import (manipulability_index,
                                                          manipulability_matrix)
from softfinger_ros.core.stability.soft_pad import SoftPad
from softfinger_ros.core.stability.wrench_space import (FrictionModel, minkowski_wrench_bounds,
                                                        object_wrench_vertices, wrench_index,
                                                        wrench_index_qhull, WrenchIndex)


__all__ = [
    'ALL_FAMILIES', 'CHEAP_FAMILIES', 'CUTKOSKY_PAD_SHEAR_RATIO', 'Family', 'FingerStiffness',
    'FrictionModel', 'GraspContacts', 'GraspStability', 'GraspStiffness', 'LiveGraspStiffness',
    'ManipulabilityReport', 'PadStiffness', 'SlipRollReport', 'SoftContact', 'SoftPad',
    'StabilityParams', 'StiffnessReport', 'WrenchIndex', 'WrenchReport', 'curved_grasp_stiffness',
    'deformation_from_force', 'evaluate_grasp', 'evaluate_manipulability', 'evaluate_slip_roll',
    'evaluate_stiffness', 'evaluate_wrench', 'grasp_contacts', 'live_grasp_stiffness',
    'manipulability_index', 'manipulability_matrix', 'minkowski_wrench_bounds',
    'object_wrench_vertices', 'pointed_grasp_stiffness', 'soft_grasp_stiffness',
    'soft_pad_stiffness', 'wrench_index', 'wrench_index_qhull', 'wrench_vertices',
]
