# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Stiffness of the live grasp: the Hessian of the grasp's total potential (Inoue & Hirai eq. 27).

The object is displaced from the solver's minimum by ``x`` along n (the left face's inward
normal), ``y`` along the faces and ``gamma`` about its centre P; each fingertip centre O_i by
``u_i`` along n, ``v_i`` along the faces and ``alpha_i`` about O_i, held by its finger's springs
K_q = diag(k_a, k_b, k_alpha) (Cutkosky & Wright Sec. 5: the origin of the finger's (a, b) frame
at the tip's centre of curvature). Coordinates
q = (x, y, gamma, u_l, v_l, alpha_l, u_r, v_r, alpha_r). The total potential is

    V(q) = U(d_l(q), phi_l(q)) + U(d_r(q), phi_r(q))                    normal model, eq. 27
           + sum_i k_t,i s_i(q)^2 / 2                                     tangential model
           + sum_i (k_a u_i^2 + k_b v_i^2 + k_alpha alpha_i^2) / 2        fingers (in series)

with the exact kinematics of a plane face on a hemisphere (sigma_l = +1, sigma_r = -1, rho_i and
tau_i the components of P - O_i along n and along the faces at the minimum):

    d_i = a + W/2 - sigma_i [cos(gamma) (rho_i + x - u_i) + sin(gamma) (tau_i + y - v_i)]
    phi_i = phi_i(0) + gamma - alpha_i.

Its Hessian at q = 0 is analytic (every cross term, including d^2U/dd dphi and the preload terms
dU/dd d^2 d_i: F (a - d_i + W/2) on gamma gamma, -+F on y gamma and +-F on v_i gamma). The grasp
stiffness K is its Schur complement onto (x, y, gamma) (the fingers relax); the grasp is stable
when the whole Hessian is positive definite.

**The tangential model is a choice.** The virtual springs of eq. 27 stand parallel to the
fingertip's axis and resist no sliding of the face: y enters V only through the tangential springs.
They are Cutkosky & Wright's pad shear (Sec. 5.3: G = E / 3 for rubber, so the shear stiffness is
k_p / 3), with k_p the fingertip's own normal stiffness d^2U/dd^2: k_t,i = ratio * d^2U/dd^2 with
``ratio`` = :data:`CUTKOSKY_PAD_SHEAR_RATIO` = 1/3 by default. Their stretch is the tangential
displacement of the object's material point at the contact relative to the fingertip's,
``s_i = y - sigma_i W/2 gamma - v_i - sigma_i (a - d_i) alpha_i`` (no preload: eq. 27's contact
force has no tangential component). Which model gives which entry (rigid fingers):

- K_xx, K_x gamma: the normal model alone (eq. 27);
- K_yy: the tangential model alone, k_t,r + k_t,l (eq. 27 gives exactly 0);
- K_y gamma: the tangential model, (k_t,r - k_t,l) W / 2 (eq. 27's F_r - F_l is 0 at balance);
- K_gamma gamma: eq. 27 plus the tangential model's (k_t,r + k_t,l) W^2 / 4.

The (x, gamma) block of eq. 27 alone (:attr:`LiveGraspStiffness.energy_block`) has the Schur
complement ``GraspState.rotational_stiffness``.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from softfinger_ros.core.gripper import GraspState, TwoFingerGripper
from softfinger_ros.core.stability.contact_stiffness import (FingerStiffness, GraspStiffness,
                                                             reduce_hessian)


CUTKOSKY_PAD_SHEAR_RATIO = 1.0 / 3.0   # k_s = k_p / 3 (Cutkosky & Wright Sec. 5.3, G = E / 3)
TANGENTIAL_MODEL = 'Cutkosky & Wright Sec. 5.3 pad shear: k_t = ratio * d^2U/dd^2'
OBJECT, LEFT, RIGHT = (0, 1, 2), (3, 4, 5), (6, 7, 8)
SIZE = 9


@dataclass(frozen=True)
class LiveGraspStiffness:
    """
    The stiffness of the live grasp (see the module doc); SI units, object frame (n, faces, z).

    ``stiffness``: K (3 x 3) in (x, y, gamma) and the full Hessian; ``energy_block``: the
    (x, gamma) Hessian of eq. 27 alone with the fingers held rigid [[N/m, N], [N, N m/rad]];
    ``tangential_stiffness``: (k_t right, k_t left) [N/m]; ``tangential_ratio``: k_t / (d^2U/dd^2).
    """

    stiffness: GraspStiffness
    energy_block: np.ndarray
    tangential_stiffness: tuple[float, float]
    tangential_ratio: float
    tangential_model: str = TANGENTIAL_MODEL

    @property
    def matrix(self) -> np.ndarray:
        """K (3 x 3) in (x, y, gamma)."""
        return self.stiffness.matrix

    @property
    def eigenvalues(self) -> np.ndarray:
        return self.stiffness.eigenvalues

    @property
    def hessian(self) -> np.ndarray:
        """Return the Hessian of V over the coordinates the fingers leave free."""
        return self.stiffness.hessian

    @property
    def stable(self) -> bool:
        return self.stiffness.stable


def _fingertip_terms(gripper: TwoFingerGripper, state: GraspState):
    """Per fingertip (left, right): sigma, rho, tau, d, (U_d, U_dd, U_dphi, U_phiphi)."""
    tip = gripper.fingertip
    a, w = tip.radius, gripper.object_width
    th = state.theta_obj
    n = np.array([math.cos(th), math.sin(th)])
    t = np.array([-n[1], n[0]])
    o_r, o_l = gripper.fingertip_centres(state.theta_r, state.theta_l)
    centre = o_l + (a - state.d_l + 0.5 * w) * n
    terms = []
    for sigma, o, d, phi in ((1.0, o_l, state.d_l, th + state.theta_l),
                             (-1.0, o_r, state.d_r, th - state.theta_r)):
        u_dd, u_dphi, u_phiphi = (float(v) for v in tip.energy_second_derivatives(d, phi))
        terms.append((sigma, float((centre - o) @ n), float((centre - o) @ t), d,
                      (float(tip.normal_force(d, phi)), u_dd, u_dphi, u_phiphi)))
    return terms


def _potential_hessian(gripper: TwoFingerGripper, state: GraspState, ratio: float,
                       finger: FingerStiffness | None) -> tuple[np.ndarray, list[float]]:
    """Hessian of V at q = 0 (9 x 9) and the tangential stiffnesses (left, right)."""
    a, half_w = gripper.fingertip.radius, 0.5 * gripper.object_width
    x, y, gamma = OBJECT
    hessian = np.zeros((SIZE, SIZE))
    tangential = []
    for (sigma, rho, tau, d, (u_d, u_dd, u_dphi, u_phiphi)), (u, v, alpha) in zip(
            _fingertip_terms(gripper, state), (LEFT, RIGHT)):
        grad_d, grad_phi = np.zeros(SIZE), np.zeros(SIZE)
        grad_d[[x, u, gamma]] = -sigma, sigma, -sigma * tau
        grad_phi[[gamma, alpha]] = 1.0, -1.0
        hess_d = np.zeros((SIZE, SIZE))
        hess_d[gamma, gamma] = sigma * rho
        for other, value in ((y, -sigma), (v, sigma)):
            hess_d[gamma, other] = hess_d[other, gamma] = value
        cross = np.outer(grad_d, grad_phi)
        hessian += (u_dd * np.outer(grad_d, grad_d) + u_dphi * (cross + cross.T)
                    + u_phiphi * np.outer(grad_phi, grad_phi) + u_d * hess_d)
        k_t = ratio * u_dd
        stretch = np.zeros(SIZE)
        stretch[[y, gamma, v, alpha]] = 1.0, -sigma * half_w, -1.0, -sigma * (a - d)
        hessian += k_t * np.outer(stretch, stretch)
        tangential.append(k_t)
        if finger is not None:
            for dof, k in ((u, finger.k_a), (v, finger.k_b), (alpha, finger.k_alpha)):
                if math.isfinite(k):
                    hessian[dof, dof] += k
    return hessian, tangential


def live_grasp_stiffness(gripper: TwoFingerGripper, state: GraspState,
                         finger: FingerStiffness = FingerStiffness(math.inf, math.inf, math.inf),
                         tangential_ratio: float = CUTKOSKY_PAD_SHEAR_RATIO
                         ) -> LiveGraspStiffness:
    """K of a converged state (module doc); an infinite finger stiffness holds that coordinate."""
    if not state.converged:
        raise ValueError(f'no grasp to evaluate: the state is {state.status.value}')
    if not (math.isfinite(tangential_ratio) and tangential_ratio >= 0.0):
        raise ValueError(f'tangential_ratio must be finite and >= 0, got {tangential_ratio!r}')
    hessian, (k_t_left, k_t_right) = _potential_hessian(gripper, state, tangential_ratio, finger)
    fixed = {dof for dofs in (LEFT, RIGHT)
             for dof, k in zip(dofs, (finger.k_a, finger.k_b, finger.k_alpha)) if math.isinf(k)}
    rigid, _ = _potential_hessian(gripper, state, 0.0, None)
    x, _, gamma = OBJECT
    energy_block = rigid[np.ix_((x, gamma), (x, gamma))]
    return LiveGraspStiffness(reduce_hessian('energy', hessian, fixed), energy_block,
                              (k_t_right, k_t_left), tangential_ratio)
