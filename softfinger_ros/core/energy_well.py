# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Energy well at the tracked minimum (Inoue & Hirai 2005, eq. 27): whether it is a stable minimum.

ROS-agnostic; SI units. For a converged :class:`~softfinger_ros.core.gripper.GraspState` this
gives the Hessian of the total energy in (d_r [m], theta_obj [rad])
(``TwoFingerGripper.energy_hessian``), its eigenvalues, the two physically meaningful stiffnesses
and the margins to the fingertip model's validity domain:

- normal stiffness ``H[0,0]`` [N/m]: how the energy rises when the object slides along the face
  normal with the fingers still (d_r up, d_l down by the same amount);
- rotational stiffness, the Schur complement ``H[1,1] - H[0,1]^2 / H[0,0]`` [N m/rad]: the
  restoring moment per radian when the object is rotated and d_r re-balances (equal to the
  solver's ``GraspState.rotational_stiffness``).

The Hessian mixes units (N/m, N, N m/rad), so its eigenvalues depend on the units and are reported
as numbers in SI only; whether the point is a strict local minimum does not: H is positive
definite exactly when both stiffnesses above are positive.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from softfinger_ros.core.gripper import GraspState, GraspStatus, TwoFingerGripper


NAN = float('nan')


@dataclass(frozen=True)
class EnergyWell:
    """The energy well of one grasp state; NaN where undefined (no contact, no minimum)."""

    hessian: np.ndarray            # 2x2 in (d_r [m], theta_obj [rad]); NaN-filled if undefined
    eigenvalues: tuple[float, float]  # ascending, SI (mixed units, see module doc)
    normal_stiffness: float        # H[0,0] [N/m]
    rotational_stiffness: float    # Schur complement [N m/rad]
    depth_margin_r: float          # a - d_r [m]
    depth_margin_l: float          # a - d_l [m]
    tilt_margin_r: float           # max_tilt(d_r) - |theta_obj - theta_r| [rad]
    tilt_margin_l: float           # max_tilt(d_l) - |theta_obj + theta_l| [rad]
    minimum_exists: bool           # the solver converged and H is positive definite

    @property
    def depth_margin(self) -> float:
        """Return the smaller of the two depth margins [m]."""
        return min(self.depth_margin_r, self.depth_margin_l)

    @property
    def tilt_margin(self) -> float:
        """Return the smaller of the two tilt margins [rad]."""
        return min(self.tilt_margin_r, self.tilt_margin_l)

    @property
    def within_domain(self) -> bool:
        """Both fingertips inside the model's validity domain (a - d > 0, tilt margin >= 0)."""
        return self.depth_margin > 0.0 and self.tilt_margin >= 0.0


def energy_well(gripper: TwoFingerGripper, state: GraspState) -> EnergyWell:
    """
    Return the energy well of ``state`` (see the module doc). Never raises for a valid GraspState.

    For a state without a minimum (no contact, no minimum) or without values the Hessian and
    stiffnesses are NaN and ``minimum_exists`` is False; the margins are those of the undeformed
    fingertips for no contact.
    """
    tip = gripper.fingertip
    defined = all(math.isfinite(v) for v in (state.theta_obj, state.d_r, state.d_l))
    if not (state.converged and defined):
        a = tip.radius
        margins = (a, a, NAN, NAN) if state.status is GraspStatus.NO_CONTACT else (NAN,) * 4
        return EnergyWell(np.full((2, 2), NAN), (NAN, NAN), NAN, NAN, *margins,
                          minimum_exists=False)
    hessian = gripper.energy_hessian(state)
    eig = np.linalg.eigvalsh(hessian)
    h_dd, h_dt, h_tt = float(hessian[0, 0]), float(hessian[0, 1]), float(hessian[1, 1])
    normal = h_dd
    rotational = h_tt - h_dt * h_dt / h_dd if h_dd != 0.0 else NAN
    depth, tilt = tip.validity_margin(np.array([state.d_r, state.d_l]),
                                      np.array([state.theta_obj - state.theta_r,
                                                state.theta_obj + state.theta_l]))
    minimum = bool(math.isfinite(normal) and math.isfinite(rotational)
                   and normal > 0.0 and rotational > 0.0)
    return EnergyWell(hessian, (float(eig[0]), float(eig[1])), normal, rotational,
                      float(depth[0]), float(depth[1]), float(tilt[0]), float(tilt[1]),
                      minimum_exists=minimum)
