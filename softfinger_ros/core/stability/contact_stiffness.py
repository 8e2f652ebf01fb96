# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Planar stiffness of a block held between two fingers (Cutkosky & Wright 1986, Secs. 4-5).

The paper's appendix tables are missing from the text, so the stiffness is derived here from the
potential energy. A block of length ``w`` between its two contacted faces is squeezed by two
fingers pushing with ``f_a`` along x. Object displacement q = (x, y, gamma): x along the grasp
force, y along the faces, gamma about z. Each finger has a frame (a, b, alpha) with stiffness
K_q = diag(k_a, k_b, k_alpha); its rotation axis lies a lever ``l`` behind the contact.
The potential is the finger springs' energy minus the work of the preload f_a, with the contact
kinematics kept to second order (the geometric terms are what the preload contributes):

- pointed (Sec. 5.1): the tip sticks to the object point; the finger rotation alpha moves the tip
  sideways by l alpha and pulls it back by l alpha^2 / 2. Hessian in (x, y, gamma, alpha_l,
  alpha_r): springs k_a x (twice), k_b (y -+ w gamma / 2 -+ l alpha), k_alpha alpha; geometric
  terms -f_a w on gamma gamma and -f_a l on each alpha alpha;
- curved (Sec. 5.2): the tip is an arc of radius r_f centred on the rotation axis and rolls on the
  face (arc lengths equal). Same springs with l = r_f; geometric terms -f_a (w - 2 r_f) on
  gamma gamma and -f_a r_f on gamma alpha (no alpha alpha term: the axis is the arc's centre);
- soft (Sec. 5.3): a pad glued to the face and to the finger's tip, with compressive, shear and
  bending stiffness (k_n, k_s, k_theta), in series with the finger. Hessian in (x, y, gamma,
  u_l, v_l, alpha_l, u_r, v_r, alpha_r); the pad carries the preload, giving the same geometric
  terms as the pointed finger.

The grasp stiffness is the Schur complement of the Hessian onto q (the fingers' own coordinates
relax); the grasp is stable when the whole Hessian is positive definite. Restoring force -K dq.
Reading of the paper's conclusions: with k_alpha -> inf, K_gamma = k_b w^2 / 2 - f_a w (pointed)
and k_b w^2 / 2 + f_a (2 r_f - w) (curved): a larger f_a destabilises pointed fingers, a longer
block stabilises them, and r_f > w / 2 is stable even as k_b -> 0. Soft with k_theta -> 0 and
stiff k_n, k_s is the pointed finger; with k_theta -> inf it is a flat finger glued to the face.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np


OBJECT_DOFS = 3


@dataclass(frozen=True)
class FingerStiffness:
    """
    Stiffness K_q = diag(k_a [N/m], k_b [N/m], k_alpha [N m/rad]) of one finger.

    An infinite entry (inf) makes that axis rigid.
    """

    k_a: float
    k_b: float
    k_alpha: float

    def __post_init__(self) -> None:
        for name in ('k_a', 'k_b', 'k_alpha'):
            value = getattr(self, name)
            if not (value >= 0.0):
                raise ValueError(f'{name} must be >= 0 (inf allowed), got {value!r}')


@dataclass(frozen=True)
class PadStiffness:
    """
    A soft contact's own in-plane stiffness.

    ``normal``, ``shear`` [N/m], ``bending`` [N m/rad].
    """

    normal: float
    shear: float
    bending: float

    def __post_init__(self) -> None:
        for name in ('normal', 'shear', 'bending'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'{name} must be finite and >= 0, got {value!r}')


@dataclass(frozen=True)
class GraspStiffness:
    """
    K (3 x 3) in (x [m], y [m], gamma [rad]): N/m, N and N m/rad; ``stable`` iff the Hessian is PD.

    ``eigenvalues`` are K's (mixed units; only their signs are a verdict); ``hessian`` is the full
    Hessian including the fingers' free coordinates, whose smallest eigenvalue decides stability.
    """

    model: str
    matrix: np.ndarray
    eigenvalues: np.ndarray
    hessian: np.ndarray
    stable: bool

    @property
    def translational(self) -> tuple[float, float]:
        """(K_xx, K_yy) [N/m]."""
        return float(self.matrix[0, 0]), float(self.matrix[1, 1])

    @property
    def rotational(self) -> float:
        """K_gamma_gamma [N m/rad]."""
        return float(self.matrix[2, 2])


def _hessian(springs, geometric, size) -> np.ndarray:
    hessian = np.zeros((size, size))
    for stiffness, row in springs:
        row = np.asarray(row, dtype=float)
        hessian += stiffness * np.outer(row, row)
    for (i, j), value in geometric.items():
        hessian[i, j] += value
        if i != j:
            hessian[j, i] += value
    return hessian


def reduce_hessian(model: str, hessian: np.ndarray, fixed: set[int]) -> GraspStiffness:
    """
    Return K: the Schur complement of ``hessian`` onto its first three (object) coordinates.

    The ``fixed`` coordinates are removed first; ``stable`` iff the remaining Hessian is positive
    definite.
    """
    keep = [i for i in range(hessian.shape[0]) if i not in fixed]
    hessian = hessian[np.ix_(keep, keep)]
    matrix = hessian[:OBJECT_DOFS, :OBJECT_DOFS].copy()
    if hessian.shape[0] > OBJECT_DOFS:
        coupling = hessian[:OBJECT_DOFS, OBJECT_DOFS:]
        internal = hessian[OBJECT_DOFS:, OBJECT_DOFS:]
        try:
            matrix -= coupling @ np.linalg.solve(internal, coupling.T)
        except np.linalg.LinAlgError:          # a neutral finger coordinate: relax what can relax
            matrix -= coupling @ np.linalg.pinv(internal) @ coupling.T
    matrix = 0.5 * (matrix + matrix.T)
    stable = bool(np.linalg.eigvalsh(hessian)[0] > 0.0)
    return GraspStiffness(model, matrix, np.linalg.eigvalsh(matrix), hessian, stable)


def _finite(name: str, value: float) -> float:
    if not math.isfinite(value):
        raise ValueError(f'{name} must be finite for this contact model, got {value!r}')
    return value


def _check(grasp_force: float, block_length: float) -> None:
    if not (math.isfinite(grasp_force) and grasp_force >= 0.0):
        raise ValueError(f'grasp_force must be finite and >= 0, got {grasp_force!r}')
    if not (math.isfinite(block_length) and block_length > 0.0):
        raise ValueError(f'block_length must be finite and > 0, got {block_length!r}')


def _hard_tip_stiffness(model: str, finger: FingerStiffness, grasp_force: float,
                        block_length: float, lever: float, geometric: dict) -> GraspStiffness:
    """
    Return the stiffness of pointed and curved tips in (x, y, gamma, alpha_l, alpha_r).

    Springs k_a x (twice), k_b (y -+ w gamma / 2 -+ lever alpha), k_alpha alpha, plus the model's
    ``geometric`` terms; an infinite k_alpha holds alpha fixed.
    """
    _check(grasp_force, block_length)
    k_a, k_b = _finite('k_a', finger.k_a), _finite('k_b', finger.k_b)
    w = block_length
    springs = [(k_a, [1, 0, 0, 0, 0]), (k_a, [1, 0, 0, 0, 0]),
               (k_b, [0, 1, -w / 2, -lever, 0]), (k_b, [0, 1, w / 2, 0, lever])]
    if math.isfinite(finger.k_alpha):
        springs += [(finger.k_alpha, [0, 0, 0, 1, 0]), (finger.k_alpha, [0, 0, 0, 0, 1])]
    fixed = set() if math.isfinite(finger.k_alpha) else {3, 4}
    return reduce_hessian(model, _hessian(springs, geometric, 5), fixed)


def pointed_grasp_stiffness(finger: FingerStiffness, grasp_force: float, block_length: float,
                            lever: float) -> GraspStiffness:
    """Pointed fingertips (Sec. 5.1); ``lever`` [m] from the finger's rotation axis to its tip."""
    w, f = block_length, grasp_force
    return _hard_tip_stiffness('pointed', finger, f, w, lever,
                               {(2, 2): -f * w, (3, 3): -f * lever, (4, 4): -f * lever})


def curved_grasp_stiffness(finger: FingerStiffness, grasp_force: float, block_length: float,
                           tip_radius: float) -> GraspStiffness:
    """Hard curved tips of radius r_f rolling on the faces (Sec. 5.2); axis at the arc's centre."""
    w, f, r = block_length, grasp_force, tip_radius
    return _hard_tip_stiffness('curved', finger, f, w, r,
                               {(2, 2): -f * (w - 2 * r), (2, 3): -f * r, (2, 4): -f * r})


def soft_grasp_stiffness(finger: FingerStiffness, grasp_force: float, block_length: float,
                         pads: PadStiffness | tuple[PadStiffness, PadStiffness],
                         levers: float | tuple[float, float]) -> GraspStiffness:
    """
    Return the grasp stiffness of soft fingertips (Sec. 5.3): a pad per finger (left, right).

    Each pad is ``lever`` [m] ahead of its finger's axis. Rigid finger axes (inf in ``finger``) are
    held fixed; the pads must be finite.
    """
    _check(grasp_force, block_length)
    left, right = (pads, pads) if isinstance(pads, PadStiffness) else pads
    l_l, l_r = (levers, levers) if np.isscalar(levers) else levers
    w, f = block_length, grasp_force
    e = np.eye(9)
    springs = [(left.normal, e[0] - e[3]), (left.shear, [0, 1, -w / 2, 0, -1, -l_l, 0, 0, 0]),
               (left.bending, e[2] - e[5]),
               (right.normal, -e[0] - e[6]), (right.shear, [0, 1, w / 2, 0, 0, 0, 0, -1, l_r]),
               (right.bending, e[2] - e[8])]
    fixed = set()
    for stiffness, dofs in ((finger.k_a, (3, 6)), (finger.k_b, (4, 7)), (finger.k_alpha, (5, 8))):
        if math.isfinite(stiffness):
            springs += [(stiffness, e[dofs[0]]), (stiffness, e[dofs[1]])]
        else:
            fixed.update(dofs)
    geometric = {(2, 2): -f * w, (5, 5): -f * l_l, (8, 8): -f * l_r}
    return reduce_hessian('soft', _hessian(springs, geometric, 9), fixed)


def soft_pad_stiffness(compressive: float, bending_fraction: float) -> PadStiffness:
    """Sec. 5.3's pad: shear k_p / 3 (G = E / 3) and bending B k_p with B = A / 12 [m^2]."""
    return PadStiffness(normal=compressive, shear=compressive / 3.0,
                        bending=bending_fraction * compressive)
