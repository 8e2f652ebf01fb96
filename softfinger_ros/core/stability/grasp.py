# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Every stability index for the live two-finger grasp (the solver's GraspState), one entry point.

Contacts come from the quasi-static state (docs/model.md, "Frames and signs"; embedded in 3-D with
z out of the plane): the left contact is A = O_l + (a - d_l) n with normal
n = (cos th_obj, sin th_obj, 0) into the object, the right one O_r - (a - d_r) n with normal -n;
Δr = d (Watanabe eq. 2), r = a, the normal force is the fingertip's, and eq. 1 holds exactly with
zeta = 2, k = pi E / cos^2 phi. The object frame is the block's centre, A + (W_obj / 2) n.

Families (evaluate them together with :func:`evaluate_grasp`, or one at a time; each records how
long it took, so a node can rate-limit the expensive one, the generable wrench I_f):

- ``STIFFNESS``: the Hessian of the grasp's total potential (:mod:`.grasp_stiffness`): eq. 27's
  fingertip energy under a small displacement of the object about its centre, the fingers' springs
  in series, and the tangential model (Cutkosky's pad shear, ``tangential_stiffness_ratio``) that
  alone gives K_yy.
- ``SLIP_ROLL``: the shearing model on the circular patch of radius a_c = sqrt(2 a d - d^2):
  shear capacity pi a_c^2 tau_slip (eq. 2), torsion capacity 2 pi a_c^3 tau_slip / 3 (eq. 15). The
  contact wrenches that hold the object's weight and the external wrench are the least-squares
  distribution in capacity-normalised units; slip margin =
  1 / sqrt((f_t / F_max)^2 + (m / M_max)^2) of the worst contact, 0 if the load would lift a
  fingertip off (take more than its present normal force). Roll margin = (f_n a_c / 4) / |dU/dphi|,
  the circular patch's analogue of Cutkosky's f_n w / 6, against the bending moment the tilted
  fingertip transmits.
- ``MANIPULABILITY``: Watanabe's I_m (eq. 21).
- ``WRENCH``: Watanabe's I_f (eq. 35) of eq. 32 and the force-closure verdict.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import enum
import math
import time
from typing import Iterable

import numpy as np
from softfinger_ros.core.fingertip import require_positive
from softfinger_ros.core.gripper import GraspState, TwoFingerGripper
from softfinger_ros.core.stability.contact import SoftContact
from softfinger_ros.core.stability.contact_stiffness import FingerStiffness
from softfinger_ros.core.stability.grasp_stiffness import (CUTKOSKY_PAD_SHEAR_RATIO,
                                                           live_grasp_stiffness,
                                                           LiveGraspStiffness)
from softfinger_ros.core.stability.manipulability import (fingertip_weight, manipulability_index,
                                                          object_weight)
from softfinger_ros.core.stability.soft_pad import (circular_roll_moment_limit,
                                                    torsion_full_slip_torque)
from softfinger_ros.core.stability.wrench_space import (contact_wrench_basis, FrictionModel,
                                                        object_wrench_vertices, polyhedron_seed,
                                                        wrench_index, WrenchIndex)


class Family(enum.Enum):
    """The index families, one DiagnosticStatus each in the node."""

    STIFFNESS = 'contact stiffness'
    SLIP_ROLL = 'slip/roll'
    MANIPULABILITY = 'manipulability'
    WRENCH = 'generable wrench'


ALL_FAMILIES = frozenset(Family)
CHEAP_FAMILIES = frozenset({Family.STIFFNESS, Family.SLIP_ROLL, Family.MANIPULABILITY})


@dataclass(frozen=True)
class StabilityParams:
    """
    Parameters of the stability evaluation, SI units (defaults in brackets).

    object_mass [0.05 kg] and gravity [(0, 0, -9.81) m/s^2 in gripper_base, i.e. the fingers'
    plane horizontal]: the weight the contacts must hold. external_wrench [zeros]: an extra wrench
    (Fx, Fy, Fz [N], Tx, Ty, Tz [N m]) on the object about its centre, in gripper_base, that the
    grasp must resist as well (the bound the slip margin is computed for).
    tau_slip [4.0e4 Pa]: interface shear strength of the shearing model (Cutkosky eq. 2).
    roughness_shear_product [3.04e5 Pa]: Q (1 - nu^2) tau_shearing of Watanabe eq. 24; with the
    paper's E = 0.304 MPa it gives mu_soft = 1.0. torsion_shape_constant [0.6]: alpha_i of eq. 25.
    tangential_segments L [8] and moment_segments K [9]: the friction polyhedron (eq. 29).
    max_normal_force [None]: xi_i of eq. 29 [N]; None uses each contact's present normal force.
    finger_stiffness [rigid]: k_a, k_b [N/m], k_alpha [N m/rad] of each finger behind its
    fingertip; inf for position-controlled joints that do not yield.
    tangential_stiffness_ratio [1/3]: the tangential model of the grasp stiffness, k_t = ratio *
    d^2U/dd^2 per fingertip (Cutkosky & Wright Sec. 5.3 pad shear, G = E / 3); eq. 27 has none.
    fingertip_weight_length [None]: r in W_fi = diag(1,1,1,r^2,r^2,r^2) [m]; None = fingertip
    radius.
    object_length [None]: rho in W_o = diag(1,1,1,rho,rho,rho) and M_fo = diag(1,1,1,1/rho,...)
    [m]; None = half the object's width.
    max_normal_force, fingertip_weight_length and object_length are None or finite and > 0.
    """

    object_mass: float = 0.05
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    external_wrench: tuple[float, float, float, float, float, float] = (0.0,) * 6
    tau_slip: float = 4.0e4
    roughness_shear_product: float = 3.04e5
    torsion_shape_constant: float = 0.6
    tangential_segments: int = 8
    moment_segments: int = 9
    max_normal_force: float | None = None
    finger_stiffness: FingerStiffness = field(
        default_factory=lambda: FingerStiffness(math.inf, math.inf, math.inf))
    tangential_stiffness_ratio: float = CUTKOSKY_PAD_SHEAR_RATIO
    fingertip_weight_length: float | None = None
    object_length: float | None = None

    def __post_init__(self) -> None:
        if not (self.object_mass >= 0 and self.tau_slip > 0 and self.roughness_shear_product > 0
                and self.torsion_shape_constant > 0):
            raise ValueError('object_mass must be >= 0; tau_slip, roughness_shear_product and '
                             'torsion_shape_constant > 0')
        if len(self.gravity) != 3 or len(self.external_wrench) != 6:
            raise ValueError('gravity is a 3-vector and external_wrench a 6-vector')
        if self.tangential_segments < 3 or self.moment_segments < 2:
            raise ValueError('need tangential_segments >= 3 and moment_segments >= 2')
        if not all(math.isfinite(v) for v in (self.object_mass, self.tau_slip,
                                              self.roughness_shear_product,
                                              self.torsion_shape_constant, *self.gravity,
                                              *self.external_wrench)):
            raise ValueError('object_mass, tau_slip, roughness_shear_product, '
                             'torsion_shape_constant, gravity and external_wrench must be finite')
        if not (math.isfinite(self.tangential_stiffness_ratio)
                and self.tangential_stiffness_ratio >= 0.0):
            raise ValueError(f'tangential_stiffness_ratio must be finite and >= 0, got '
                             f'{self.tangential_stiffness_ratio!r}')
        optional = {'max_normal_force': self.max_normal_force,
                    'fingertip_weight_length': self.fingertip_weight_length,
                    'object_length': self.object_length}
        require_positive(**{name: v for name, v in optional.items() if v is not None})

    @property
    def friction(self) -> FrictionModel:
        return FrictionModel(self.roughness_shear_product, self.torsion_shape_constant,
                             self.tangential_segments, self.moment_segments)


@dataclass(frozen=True)
class GraspContacts:
    """Both contacts of a grasp (right, left) and the object's centre p_o [m] in gripper_base."""

    right: SoftContact
    left: SoftContact
    object_position: np.ndarray
    tilts: tuple[float, float]          # (phi_r, phi_l) [rad]: face tilt on each fingertip

    @property
    def contacts(self) -> tuple[SoftContact, SoftContact]:
        return self.right, self.left


def grasp_contacts(gripper: TwoFingerGripper, state: GraspState) -> GraspContacts:
    """Contacts of a converged state (positions, normals, normal forces, Δr = d, r = a)."""
    if not state.converged:
        raise ValueError(f'no grasp to evaluate: the state is {state.status.value}')
    tip = gripper.fingertip
    a = tip.radius
    o_r, o_l = gripper.fingertip_centres(state.theta_r, state.theta_l)
    n = np.array([math.cos(state.theta_obj), math.sin(state.theta_obj), 0.0])
    in_plane_tangent = np.array([-n[1], n[0], 0.0])
    phi_r, phi_l = state.theta_obj - state.theta_r, state.theta_obj + state.theta_l
    left_position = np.append(o_l, 0.0) + (a - state.d_l) * n
    right_position = np.append(o_r, 0.0) - (a - state.d_r) * n

    def contact(position, normal, tangent, d, force, phi):
        return SoftContact(position, normal, tangent, a, d, force,
                           math.pi * tip.young_modulus / math.cos(phi) ** 2, 2.0)

    return GraspContacts(
        right=contact(right_position, -n, -in_plane_tangent, state.d_r, state.force_r, phi_r),
        left=contact(left_position, n, in_plane_tangent, state.d_l, state.force_l, phi_l),
        object_position=left_position + 0.5 * gripper.object_width * n,
        tilts=(phi_r, phi_l))


@dataclass(frozen=True)
class StiffnessReport:
    """
    Stiffness of the live grasp (:mod:`.grasp_stiffness`); ``elapsed`` [s] of the evaluation.

    ``stiffness.stiffness.matrix`` is K in the object's frame: x along n (the grasp force), y along
    the faces, gamma about z through the object's centre. ``energy_rotational_stiffness`` is the
    solver's d^2U*/dth_obj^2 [N m/rad], the Schur complement of ``stiffness.energy_block``.
    """

    stiffness: LiveGraspStiffness | None
    energy_rotational_stiffness: float
    elapsed: float
    reason: str = ''


@dataclass(frozen=True)
class SlipRollReport:
    """
    Slip and roll margins (>= 1: holds; < 1: slips / rolls) and per-contact (right, left) terms.

    shear_capacity, tangential_load [N]; torsion_capacity, torsion_load, roll_limit,
    bending_moment [N m]; normal_force_change [N] of the load distribution.
    """

    slip_margin: float
    roll_margin: float
    shear_capacity: tuple[float, float]
    tangential_load: tuple[float, float]
    torsion_capacity: tuple[float, float]
    torsion_load: tuple[float, float]
    normal_force_change: tuple[float, float]
    roll_limit: tuple[float, float]
    bending_moment: tuple[float, float]
    elapsed: float
    reason: str = ''


@dataclass(frozen=True)
class ManipulabilityReport:
    """I_m (eq. 21) [m/s of weighted object velocity per unit weighted fingertip speed]."""

    index: float
    elapsed: float
    reason: str = ''


@dataclass(frozen=True)
class WrenchReport:
    """
    I_f (eq. 35) [N, torques weighted by 1/rho], force closure and the weakest direction.

    The weakest direction is a unit 6-vector; ``exact``: the nearest facet was verified against
    every vertex (``WrenchIndex.exact``).
    """

    index: float
    force_closure: bool
    degenerate: bool
    weakest_direction: np.ndarray | None
    hull_points: int
    elapsed: float
    reason: str = ''
    exact: bool = False


@dataclass(frozen=True)
class GraspStability:
    """The families asked for (None for the others); ``valid``: the fingertip model holds."""

    stiffness: StiffnessReport | None = None
    slip_roll: SlipRollReport | None = None
    manipulability: ManipulabilityReport | None = None
    wrench: WrenchReport | None = None
    valid: bool = False
    reason: str = ''


def _no_grasp_reason(state: GraspState, gripper: TwoFingerGripper) -> str:
    """Why the indices cannot be evaluated ("" when they can)."""
    if not state.converged:
        return f'no grasp: {state.status.value}'
    if not all(math.isfinite(v) for v in (state.theta_obj, state.d_r, state.d_l, state.force_r,
                                          state.force_l)):
        return f'no grasp: the {state.status.value} state has no pose'
    if max(state.d_r, state.d_l) >= gripper.fingertip.radius:
        return 'no grasp: a fingertip is compressed beyond its radius'
    return ''


def evaluate_stiffness(gripper: TwoFingerGripper, state: GraspState,
                       params: StabilityParams = StabilityParams()) -> StiffnessReport:
    """
    Return the Hessian of the grasp's total potential (eq. 27).

    With the fingers in series and the tangential model.
    """
    start = time.perf_counter()
    reason = _no_grasp_reason(state, gripper)
    if reason:
        return StiffnessReport(None, math.nan, time.perf_counter() - start, reason)
    stiffness = live_grasp_stiffness(gripper, state, params.finger_stiffness,
                                     params.tangential_stiffness_ratio)
    return StiffnessReport(stiffness, state.rotational_stiffness, time.perf_counter() - start)


def _required_object_wrench(params: StabilityParams) -> np.ndarray:
    weight = params.object_mass * np.asarray(params.gravity, dtype=float)
    return -(np.concatenate((weight, np.zeros(3))) + np.asarray(params.external_wrench, float))


def evaluate_slip_roll(gripper: TwoFingerGripper, state: GraspState,
                       params: StabilityParams = StabilityParams()) -> SlipRollReport:
    """Slip margin (shearing model) and roll margin of the live grasp."""
    start = time.perf_counter()
    reason = _no_grasp_reason(state, gripper)
    zeros = (0.0, 0.0)
    if reason:
        return SlipRollReport(0.0, 0.0, zeros, zeros, zeros, zeros, zeros, zeros, zeros,
                              time.perf_counter() - start, reason)
    contacts = grasp_contacts(gripper, state)
    tip = gripper.fingertip
    radii = [math.sqrt(max(2.0 * c.radius * c.deformation - c.deformation ** 2, 0.0))
             for c in contacts.contacts]
    shear = [math.pi * r * r * params.tau_slip for r in radii]
    torsion = [torsion_full_slip_torque(r, params.tau_slip) for r in radii]
    # least-squares contact loads in units of each capacity (normal: of the present force)
    columns, scales = [], []
    for contact, f_max, m_max in zip(contacts.contacts, shear, torsion):
        basis = contact_wrench_basis(contact, contacts.object_position)
        scale = np.array([max(contact.normal_force, 1e-12), max(f_max, 1e-12), max(f_max, 1e-12),
                          max(m_max, 1e-15)])
        columns.append(basis * scale)
        scales.append(scale)
    loads = np.linalg.lstsq(np.hstack(columns), _required_object_wrench(params), rcond=None)[0]
    loads = loads.reshape(2, 4)
    utilisation = np.sqrt(np.sum(loads[:, 1:] ** 2, axis=1))
    slip = [math.inf if u == 0.0 else 1.0 / u for u in utilisation]
    tangential = [float(np.hypot(*(y[1:3] * s[1:3]))) for y, s in zip(loads, scales)]
    torsion_load = [float(abs(y[3] * s[3])) for y, s in zip(loads, scales)]
    normal_change = [float(y[0] * s[0]) for y, s in zip(loads, scales)]
    bending = [abs(float(tip.elastic_moment(c.deformation, phi)))
               for c, phi in zip(contacts.contacts, contacts.tilts)]
    roll_limit = [circular_roll_moment_limit(c.normal_force, r)
                  for c, r in zip(contacts.contacts, radii)]
    roll = [math.inf if m == 0.0 else lim / m for lim, m in zip(roll_limit, bending)]
    unloaded = bool(np.any(loads[:, 0] <= -1.0))     # a fingertip would have to pull
    return SlipRollReport(0.0 if unloaded else float(min(slip)), float(min(roll)), tuple(shear),
                          tuple(tangential), tuple(torsion), tuple(torsion_load),
                          tuple(normal_change), tuple(roll_limit), tuple(bending),
                          time.perf_counter() - start,
                          'the load would lift a fingertip off' if unloaded else '')


def _weights(gripper: TwoFingerGripper, params: StabilityParams) -> tuple[float, float]:
    r = params.fingertip_weight_length or gripper.fingertip.radius
    rho = params.object_length or 0.5 * gripper.object_width
    return r, rho


def evaluate_manipulability(gripper: TwoFingerGripper, state: GraspState,
                            params: StabilityParams = StabilityParams()) -> ManipulabilityReport:
    """Watanabe's I_m (eq. 21) with Δr_i = d_i."""
    start = time.perf_counter()
    reason = _no_grasp_reason(state, gripper)
    if reason:
        return ManipulabilityReport(0.0, time.perf_counter() - start, reason)
    contacts = grasp_contacts(gripper, state)
    r, rho = _weights(gripper, params)
    index = manipulability_index(contacts.contacts, contacts.object_position,
                                 [fingertip_weight(r)] * 2, object_weight(rho))
    return ManipulabilityReport(index, time.perf_counter() - start)


def wrench_vertices(gripper: TwoFingerGripper, state: GraspState,
                    params: StabilityParams = StabilityParams()) -> np.ndarray:
    """
    Return the 2 (L (K - 1) + 3) object-wrench vertices of eq. 32 for the live grasp.

    In N, M_fo-weighted.
    """
    contacts = grasp_contacts(gripper, state)
    _, rho = _weights(gripper, params)
    forces = [params.max_normal_force or c.normal_force for c in contacts.contacts]
    return object_wrench_vertices(contacts.contacts, contacts.object_position, params.friction,
                                  gripper.fingertip.young_modulus, forces, rho)


def evaluate_wrench(gripper: TwoFingerGripper, state: GraspState,
                    params: StabilityParams = StabilityParams()) -> WrenchReport:
    """Watanabe's I_f (eq. 35 of eq. 32) and force closure for the live grasp."""
    start = time.perf_counter()
    reason = _no_grasp_reason(state, gripper)
    if reason:
        empty = WrenchIndex.empty()
        return WrenchReport(empty.index, False, True, None, 0, time.perf_counter() - start, reason)
    from scipy.spatial import QhullError         # here: the nodes start without scipy
    points = wrench_vertices(gripper, state, params)
    try:
        result = wrench_index(points, polyhedron_seed(params.tangential_segments,
                                                      params.moment_segments, points))
    except QhullError as error:      # not seen on the swing; never let it reach a node
        return WrenchReport(math.nan, False, False, None, 0, time.perf_counter() - start,
                            f'qhull failed: {str(error).splitlines()[0]}')
    return WrenchReport(result.index, result.force_closure, result.degenerate,
                        result.facet_normal, result.hull_points, time.perf_counter() - start,
                        '' if result.force_closure else 'no force closure', result.exact)


_EVALUATORS = {
    Family.STIFFNESS: ('stiffness', evaluate_stiffness),
    Family.SLIP_ROLL: ('slip_roll', evaluate_slip_roll),
    Family.MANIPULABILITY: ('manipulability', evaluate_manipulability),
    Family.WRENCH: ('wrench', evaluate_wrench),
}


def evaluate_grasp(gripper: TwoFingerGripper, state: GraspState,
                   params: StabilityParams = StabilityParams(),
                   families: Iterable[Family] = ALL_FAMILIES) -> GraspStability:
    """
    Evaluate all requested index families for one solver state.

    Each report carries its own ``elapsed``.
    """
    reports = {}
    for family in families:
        name, evaluator = _EVALUATORS[family]
        reports[name] = evaluator(gripper, state, params)
    return GraspStability(**reports, valid=state.valid, reason=_no_grasp_reason(state, gripper))
