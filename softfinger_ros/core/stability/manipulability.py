# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Manipulability index I_m with fingertip deformation (Watanabe, eqs. 8-21).

Per contact (eq. 9): G_fi^T = [[I, -(r_i - Δr_i)[n_i x]], [0, n_i^T]] maps fingertip velocity
(p_i', w_i) to contact velocity, G_oi^T = [[I, -[c_i x]], [0, n_i^T]] maps object velocity with
c_i = p_ci - p_o. With P = (G_f^T W_f^-1 G_f)^-1 (block diagonal) and N = diag([n_i; 0]),
eliminating the deformation rates Δr' by completing the square (eq. 19) leaves

    A_3 = G_o (P - P N (N^T P N)^-1 N^T P) G_o^T,   M = W_o^-T A_3 W_o^-1   (eq. 20),

and I_m = 1 / sqrt(lambda_max(M)) (eq. 21): the largest weighted object velocity generable in
every direction by fingertip velocities with x_f'^T W_f x_f' <= 1 (eq. 11).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from softfinger_ros.core.stability.contact import skew, SoftContact


def fingertip_weight(radius: float) -> np.ndarray:
    """W_fi = diag(1, 1, 1, r^2, r^2, r^2) (Table I): fingertip rotation weighted as rim speed."""
    return np.diag([1.0, 1.0, 1.0, radius ** 2, radius ** 2, radius ** 2])


def object_weight(length: float) -> np.ndarray:
    """
    W_o = diag(1, 1, 1, rho, rho, rho) (Table I, rho = 0.025 m).

    It weights object rotation as speed at rho.
    """
    return np.diag([1.0, 1.0, 1.0, length, length, length])


def contact_velocity_maps(contact: SoftContact, object_position) -> tuple[np.ndarray, np.ndarray]:
    """(G_fi^T, G_oi^T), both 4 x 6 (eq. 9)."""
    n = contact.normal
    lever = contact.position - np.asarray(object_position, dtype=float)
    g_f = np.zeros((4, 6))
    g_f[:3, :3] = np.eye(3)
    g_f[:3, 3:] = -(contact.radius - contact.deformation) * skew(n)
    g_f[3, 3:] = n
    g_o = np.zeros((4, 6))
    g_o[:3, :3] = np.eye(3)
    g_o[:3, 3:] = -skew(lever)
    g_o[3, 3:] = n
    return g_f, g_o


def manipulability_matrix(contacts: Sequence[SoftContact], object_position,
                          fingertip_weights: Sequence[np.ndarray], object_weights: np.ndarray
                          ) -> np.ndarray:
    """
    M of eq. 20 (6 x 6) for block-diagonal W_f = diag(W_fi).

    The paper assumes a block-diagonal W_f after eq. 13.
    """
    a3 = np.zeros((6, 6))
    for contact, w_fi in zip(contacts, fingertip_weights, strict=True):
        g_f, g_o = contact_velocity_maps(contact, object_position)
        p = np.linalg.inv(g_f @ np.linalg.solve(w_fi, g_f.T))
        p_n = p[:, :3] @ contact.normal                      # P N_i with N_i = [n_i; 0]
        projected = p - np.outer(p_n, p_n) / (contact.normal @ p_n[:3])
        a3 += g_o.T @ projected @ g_o
    w_inv = np.linalg.inv(object_weights)
    return w_inv.T @ a3 @ w_inv


def manipulability_index(contacts: Sequence[SoftContact], object_position,
                         fingertip_weights: Sequence[np.ndarray], object_weights: np.ndarray
                         ) -> float:
    """
    I_m = 1 / sqrt(lambda_max(M)) (eq. 21) [m/s per unit weighted fingertip speed].

    0 if there is no contact.
    """
    if len(contacts) == 0:
        return 0.0
    m = manipulability_matrix(contacts, object_position, fingertip_weights, object_weights)
    return 1.0 / math.sqrt(float(np.linalg.eigvalsh(0.5 * (m + m.T))[-1]))
