# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Two rotational fingers with soft fingertips grasping a block (Inoue & Hirai 2005, eqs. 10-28).

Conventions (docs/model.md, "Frames and signs"): frame ``gripper_base`` with its origin at the left
finger's pivot, x toward the right pivot at (W_fi, 0), y along the fingers at zero angle. Joint
angles are positive when the finger closes. The object's orientation ``theta_obj`` is about z
(counter-clockwise positive); ``n = (cos theta_obj, sin theta_obj)`` is the inward normal of its
left face. Face tilts on the fingertips: ``phi_r = theta_obj - theta_r``, ``phi_l = theta_obj +
theta_l`` (eqs. 25-26). SI units throughout.

The solver follows the *local* minimum of eq. 27 over (d_r, theta_obj) from call to call
(Sec. V-A). At fixed theta_obj the minimum over d_r is force balance along n,
``d_r / cos phi_r = d_l / cos phi_l``, which reduces eq. 27 to one variable:

    U*(theta_obj) = (pi E / 3) D^3 / (cos phi_r + cos phi_l)^2,   D = d_r + d_l   (eqs. 17-20)

and both fingertips push with ``F = pi E D^2 / (cos phi_r + cos phi_l)^2``. Newton's method on
``d/dtheta log U*`` tracks the minimum; the tests check the result against a direct 2-D
minimisation of eq. 27.
"""
from __future__ import annotations

from dataclasses import dataclass
import enum
import math
from typing import NamedTuple

import numpy as np
from softfinger_ros.core.fingertip import HemisphericalFingertip, require_positive


NAN = float('nan')
# QuasiStaticSolver.solve_run's columns: 1.0 for OK (0.0 for NO_CONTACT), then GraspState's fields
RUN_COLUMNS = ('ok', 'theta_obj', 'd_r', 'd_l', 'energy', 'force', 'x', 'y',
               'rotational_stiffness', 'iterations')
_NO_CONTACT_ROW = (0.0, NAN, 0.0, 0.0, 0.0, 0.0, NAN, NAN, NAN, 0)


class GraspStatus(enum.Enum):
    """What the solver could say about a pair of finger angles."""

    OK = 'ok'                         # tracked local minimum inside the model's validity domain
    NO_CONTACT = 'no_contact'         # fingers open: some orientation leaves the object untouched
    OUT_OF_DOMAIN = 'out_of_domain'   # minimum found, but a fingertip is beyond the model's limits
    NO_MINIMUM = 'no_minimum'         # no local minimum left near the tracked one: squeezed out


class GraspState(NamedTuple):
    """
    The quasi-static grasp for one pair of finger angles (SI units; NaN where undefined).

    ``x, y`` is the object point (``TwoFingerGripper.object_offset``) in ``gripper_base``;
    ``force_r, force_l`` are the fingertip normal forces; ``rotational_stiffness`` is
    d^2 U*/d theta_obj^2 [N m/rad] of the reduced energy at the minimum.
    """

    theta_r: float
    theta_l: float
    status: GraspStatus
    theta_obj: float = NAN
    d_r: float = 0.0
    d_l: float = 0.0
    energy: float = 0.0
    force_r: float = 0.0
    force_l: float = 0.0
    x: float = NAN
    y: float = NAN
    rotational_stiffness: float = NAN
    iterations: int = 0

    @property
    def in_contact(self) -> bool:
        return self.status is not GraspStatus.NO_CONTACT

    @property
    def converged(self) -> bool:
        """Return whether a local minimum was found (maybe outside the validity domain)."""
        return self.status in (GraspStatus.OK, GraspStatus.OUT_OF_DOMAIN)

    @property
    def valid(self) -> bool:
        """Return whether the state is a minimum and the model holds for both fingertips."""
        return self.status is GraspStatus.OK


@dataclass(frozen=True)
class TwoFingerGripper:
    """
    Geometry of the two-finger gripper (eqs. 10-22).

    In the conventions of docs/model.md ("Frames and signs"). ``finger_length`` L (pivot to
    fingertip centre), ``finger_spacing`` W_fi (pivot to pivot), ``object_width`` W_obj (between
    the two contacted faces) [m]. ``object_offset = (w, h)`` is a point fixed in the object,
    offsets along (n, along the face) from the foot of the perpendicular from O_l to the left face
    (eqs. 21-22); the default is the object's centre (W_obj/2, 0). The paper's own w, h (eq. 22)
    are measured from the object's centre, so its simulation's w = h = 0 is this default, not
    (0, 0).
    """

    fingertip: HemisphericalFingertip
    finger_length: float
    finger_spacing: float
    object_width: float
    object_offset: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        require_positive(finger_length=self.finger_length, finger_spacing=self.finger_spacing,
                         object_width=self.object_width)
        if self.object_offset is None:
            object.__setattr__(self, 'object_offset', (0.5 * self.object_width, 0.0))
        w, h = self.object_offset
        if not (math.isfinite(w) and math.isfinite(h)):
            raise ValueError(f'object_offset must be finite, got {self.object_offset!r}')
        object.__setattr__(self, 'object_offset', (float(w), float(h)))

    @property
    def contact_span(self) -> float:
        """2a + W_obj [m]: fingertip-centre distance along n at which both faces just touch."""
        return 2.0 * self.fingertip.radius + self.object_width

    def fingertip_centres(self, theta_r: float, theta_l: float) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the fingertip centres O_r, O_l (eqs. 10-11).

        O_r = (W_fi - L sin theta_r, L cos theta_r), O_l = (L sin theta_l, L cos theta_l).
        """
        L = self.finger_length
        o_r = np.array([self.finger_spacing - L * math.sin(theta_r), L * math.cos(theta_r)])
        o_l = np.array([L * math.sin(theta_l), L * math.cos(theta_l)])
        return o_r, o_l

    def total_displacement(self, theta_obj, theta_r: float, theta_l: float):
        """D = d_r + d_l = 2a + W_obj - (O_r - O_l) . n (eqs. 17-20)."""
        o_r, o_l = self.fingertip_centres(theta_r, theta_l)
        dx, dy = o_r - o_l
        return self.contact_span - dx * np.cos(theta_obj) - dy * np.sin(theta_obj)

    def total_energy(self, d_r, theta_obj, theta_r: float, theta_l: float):
        """Eq. 27: U_r(d_r, theta_obj - theta_r) + U_l(D - d_r, theta_l + theta_obj) [J]."""
        d_l = self.total_displacement(theta_obj, theta_r, theta_l) - d_r
        tip = self.fingertip
        return tip.energy(d_r, theta_obj - theta_r) + tip.energy(d_l, theta_obj + theta_l)

    def energy_hessian(self, state: GraspState) -> np.ndarray:
        """
        Hessian of eq. 27 in (d_r [m], theta_obj [rad]) at ``state`` (analytic).

        ``H[0,0]`` is the normal stiffness [N/m]; the Schur complement
        ``H[1,1] - H[0,1]^2 / H[0,0]`` equals ``state.rotational_stiffness``.
        """
        if not state.converged:
            raise ValueError(f'no minimum to evaluate: the grasp is {state.status.value}')
        tip = self.fingertip
        o_r, o_l = self.fingertip_centres(state.theta_r, state.theta_l)
        dx, dy = o_r - o_l
        th = state.theta_obj
        d_prime = dx * math.sin(th) - dy * math.cos(th)
        d_second = dx * math.cos(th) + dy * math.sin(th)
        phi_r, phi_l = th - state.theta_r, th + state.theta_l
        r_dd, r_dp, r_pp = tip.energy_second_derivatives(state.d_r, phi_r)
        l_dd, l_dp, l_pp = tip.energy_second_derivatives(state.d_l, phi_l)
        l_d = tip.normal_force(state.d_l, phi_l)
        h_dd = r_dd + l_dd
        h_dt = r_dp - l_dd * d_prime - l_dp
        h_tt = r_pp + l_dd * d_prime ** 2 + 2 * l_dp * d_prime + l_pp + l_d * d_second
        return np.array([[h_dd, h_dt], [h_dt, h_tt]])


def newton_terms(dx, dy, span, ct, st, cr, sr, cl, sl):
    """
    Return the terms of one Newton step on d log U*/d theta_obj (eq. 27 reduced, eqs. 17-20).

    (D, cos phi_r, cos phi_l, cos phi_r + cos phi_l, slope, curvature) at theta_obj, from
    ``dx, dy`` = O_r - O_l, ``span`` = 2a + W_obj and the cos and sin of theta_obj, theta_r and
    theta_l: U* = (pi E / 3) D^3 / C^2 with C = cos phi_r + cos phi_l, D'' = 2a + W_obj - D and
    C'' = -C, so slope = 3 D'/D - 2 C'/C and curvature = its derivative plus slope^2 (Gauss-Newton
    on log U*, exact at the minimum). The step is -slope / curvature. Floats or numpy arrays
    alike: the solver's warm-started iteration and the calibration's settling of a whole path
    (:func:`softfinger_ros.core.calibration.settle_path`) share it. A face turned away (D <= 0
    or a cosine <= 0) is the caller's to refuse.
    """
    dxc, dys = dx * ct, dy * st
    total = span - dxc - dys
    cos_r, cos_l = ct * cr + st * sr, ct * cl - st * sl      # phi_r = th - theta_r, th + theta_l
    c_sum = cos_r + cos_l
    u = (dx * st - dy * ct) / total
    v = -((st * cr - ct * sr) + (st * cl + ct * sl)) / c_sum
    return (total, cos_r, cos_l, c_sum, 3.0 * u - 2.0 * v,
            3.0 * ((dxc + dys) / total - u * u) + 2.0 + 2.0 * v * v)


class QuasiStaticSolver:
    """
    Tracks the local minimum of eq. 27 as the finger angles change (paper Sec. V-A).

    Each :meth:`solve` starts Newton's method from the previous minimum. The first call after
    construction, :meth:`reset` or a lost contact starts from the orientation at which the object
    is first touched by both fingertips, ``atan2`` of O_r - O_l.
    """

    max_iterations = 60
    tolerance = 1e-12          # [rad] Newton step at which theta_obj is converged
    max_step = 0.05            # [rad] largest Newton step (keeps the iteration in one basin)
    max_tracking_jump = 0.35   # [rad] a warm-started minimum further than this was not tracked

    def __init__(self, gripper: TwoFingerGripper):
        self.gripper = gripper
        tip = gripper.fingertip
        self._radius = tip.radius
        self._stiffness = math.pi * tip.young_modulus
        self._length = gripper.finger_length
        self._spacing = gripper.finger_spacing
        self._span = gripper.contact_span
        self._offset = gripper.object_offset
        self._theta: float | None = None

    @property
    def tracked_theta_obj(self) -> float | None:
        """Return the minimum the next call starts from, or None before the first contact."""
        return self._theta

    def reset(self) -> None:
        """Forget the tracked minimum; the next call starts from first contact."""
        self._theta = None

    def track_from(self, theta_obj: float | None) -> None:
        """
        Start the next call from the minimum at ``theta_obj`` [rad] (None: from first contact).

        For example, to evaluate a neighbour of a tracked state without following it.
        """
        self._theta = None if theta_obj is None else float(theta_obj)

    def solve(self, theta_r: float, theta_l: float) -> GraspState:
        """
        Return the quasi-static grasp for finger angles ``theta_r, theta_l`` [rad].

        The angles are positive when the fingers close.
        """
        # This runs for every solver_node input, mostly on a cold cache, where each builtin it
        # calls costs about a microsecond: so the class test before isinstance, comparisons
        # instead of abs, min and max, and no range object.
        if not ((theta_r.__class__ is float or isinstance(theta_r, (int, float)))
                and (theta_l.__class__ is float or isinstance(theta_l, (int, float)))
                and math.isfinite(theta_r) and math.isfinite(theta_l)):
            raise ValueError(f'finger angles must be finite numbers, got '
                             f'theta_r={theta_r!r}, theta_l={theta_l!r}')
        sin, cos = math.sin, math.cos
        L = self._length
        cr, sr, cl, sl = cos(theta_r), sin(theta_r), cos(theta_l), sin(theta_l)
        olx, oly = L * sl, L * cl
        dx = self._spacing - L * sr - olx
        dy = L * cr - oly
        span = self._span
        if span - math.hypot(dx, dy) <= 0.0:
            self._theta = None
            return GraspState(theta_r, theta_l, GraspStatus.NO_CONTACT)

        warm = self._theta is not None
        start = self._theta if warm else math.atan2(dy, dx)
        th = start
        max_step, tolerance, max_iterations = self.max_step, self.tolerance, self.max_iterations
        terms = newton_terms
        iteration = 0
        while iteration < max_iterations:
            iteration += 1
            ct, st = cos(th), sin(th)
            try:
                total, cos_r, cos_l, c_sum, slope, curvature = terms(dx, dy, span, ct, st, cr,
                                                                     sr, cl, sl)
            except ZeroDivisionError:
                break                        # a face just lost (D = 0 or C = 0)
            if total <= 0.0 or cos_r <= 0.0 or cos_l <= 0.0:
                break                        # a face turned away or lost: no minimum here
            step = -slope / curvature if curvature > 0.0 else -math.copysign(max_step, slope)
            if -tolerance < step < tolerance and curvature > 0.0:      # abs(step) < tolerance
                jump = th - start
                if warm and (jump > self.max_tracking_jump or jump < -self.max_tracking_jump):
                    break
                return self._state(theta_r, theta_l, th, ct, st, total, cos_r, cos_l, c_sum,
                                   curvature, olx, oly, iteration)
            if not step < max_step:          # th += max(-max_step, min(max_step, step))
                step = max_step
            if not step > -max_step:
                step = -max_step
            th += step
        self._theta = None
        return GraspState(theta_r, theta_l, GraspStatus.NO_MINIMUM, d_r=NAN, d_l=NAN, energy=NAN,
                          force_r=NAN, force_l=NAN, iterations=iteration)

    def solve_run(self, theta_r: list[float], theta_l: list[float]) -> list[tuple]:
        """
        Solve consecutive finger angles as :meth:`solve` one after the other, as columns.

        One tuple per pair, the :data:`RUN_COLUMNS` of the state :meth:`solve` returns, up to
        the first pair whose state is neither OK nor NO_CONTACT (left out); the next call tracks
        from the last state returned. The same arithmetic in the same order, so the same numbers,
        without a GraspState each. The angles must be finite floats.
        """
        sin, cos, hypot, atan2, sqrt = math.sin, math.cos, math.hypot, math.atan2, math.sqrt
        L, spacing, span, a = self._length, self._spacing, self._span, self._radius
        stiffness = self._stiffness
        w, h = self._offset
        max_step, tolerance, max_iterations = self.max_step, self.tolerance, self.max_iterations
        max_jump = self.max_tracking_jump
        theta = self._theta
        rows = []
        for theta_r_i, theta_l_i in zip(theta_r, theta_l):
            cr, sr, cl, sl = cos(theta_r_i), sin(theta_r_i), cos(theta_l_i), sin(theta_l_i)
            olx, oly = L * sl, L * cl
            dx = spacing - L * sr - olx
            dy = L * cr - oly
            if span - hypot(dx, dy) <= 0.0:
                theta = None
                rows.append(_NO_CONTACT_ROW)
                continue
            start = th = theta if theta is not None else atan2(dy, dx)
            iteration, converged = 0, False
            while iteration < max_iterations:      # solve's loop, newton_terms inlined
                iteration += 1
                ct, st = cos(th), sin(th)
                dxc, dys = dx * ct, dy * st
                total = span - dxc - dys
                cos_r, cos_l = ct * cr + st * sr, ct * cl - st * sl
                if total <= 0.0 or cos_r <= 0.0 or cos_l <= 0.0:
                    break                          # solve's ZeroDivisionError cases among them
                c_sum = cos_r + cos_l
                u = (dx * st - dy * ct) / total
                v = -((st * cr - ct * sr) + (st * cl + ct * sl)) / c_sum
                slope = 3.0 * u - 2.0 * v
                curvature = 3.0 * ((dxc + dys) / total - u * u) + 2.0 + 2.0 * v * v
                step = -slope / curvature if curvature > 0.0 else -math.copysign(max_step, slope)
                if -tolerance < step < tolerance and curvature > 0.0:
                    converged = True
                    break
                if not step < max_step:
                    step = max_step
                if not step > -max_step:
                    step = -max_step
                th += step
            if not converged:
                break                              # no minimum (a face turned away or lost)
            jump = th - start
            if theta is not None and (jump > max_jump or jump < -max_jump):
                break                              # not tracked
            d_r = total * cos_r / c_sum            # _state's arithmetic
            d_l = total * cos_l / c_sum
            if not (d_r < a and d_l < a):
                break                              # out of the validity domain
            limit_r = atan2(a - d_r, sqrt(2.0 * a * d_r - d_r * d_r))
            limit_l = atan2(a - d_l, sqrt(2.0 * a * d_l - d_l * d_l))
            phi_r, phi_l = th - theta_r_i, th + theta_l_i
            if not (-limit_r <= phi_r <= limit_r and -limit_l <= phi_l <= limit_l):
                break
            theta = th
            force = stiffness * total * total / (c_sum * c_sum)
            energy = force * total / 3.0
            along_n = a - d_l + w
            rows.append((1.0, th, d_r, d_l, energy, force, olx + along_n * ct - h * st,
                         oly + along_n * st + h * ct, energy * curvature, iteration))
        self._theta = theta
        return rows

    def _state(self, theta_r, theta_l, th, ct, st, total, cos_r, cos_l, c_sum, curvature,
               olx, oly, iterations) -> GraspState:
        """Return the state at the minimum ``th`` (``ct, st``: its cos and sin)."""
        self._theta = th
        a = self._radius
        d_r = total * cos_r / c_sum
        d_l = total * cos_l / c_sum
        force = self._stiffness * total * total / (c_sum * c_sum)
        energy = force * total / 3.0
        valid = d_r < a and d_l < a
        if valid:       # each face tilt |phi| within atan2(a - d, sqrt(2ad - d^2))
            limit_r = math.atan2(a - d_r, math.sqrt(2.0 * a * d_r - d_r * d_r))
            limit_l = math.atan2(a - d_l, math.sqrt(2.0 * a * d_l - d_l * d_l))
            phi_r, phi_l = th - theta_r, th + theta_l
            valid = -limit_r <= phi_r <= limit_r and -limit_l <= phi_l <= limit_l
        w, h = self._offset
        along_n = a - d_l + w
        # GraspState(...) without its Python-level __new__ (tuple.__new__ is what it calls): the
        # hot path, so every field is given, in order
        return tuple.__new__(GraspState, (
            theta_r, theta_l, GraspStatus.OK if valid else GraspStatus.OUT_OF_DOMAIN,
            th, d_r, d_l, energy, force, force,
            olx + along_n * ct - h * st, oly + along_n * st + h * ct,
            energy * curvature, iterations))
