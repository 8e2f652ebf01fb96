# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Quasi-static manipulation: finger angles for a commanded object orientation and grasp force.

The forward model (``gripper.QuasiStaticSolver``, Inoue & Hirai 2005 eqs. 17-28) maps the finger
angles q = (theta_r, theta_l) along the tracked branch of minima of eq. 27 to the object's
orientation theta_obj and the normal force F = pi E D^2 / (cos phi_r + cos phi_l)^2, equal on
both fingertips. :class:`OrientationPlanner` inverts that map: it solves

    theta_obj(q) = theta_goal,   log F(q) = log F_goal

by Newton's method on q (Jacobian by finite differences of the forward solver), and gets there by
continuation: first the force at the current orientation, then the orientation at the goal
force, in small goal steps, with joint waypoints at most ``max_step`` apart. Every waypoint is
solved by the forward solver warm-started from the previous one, so the plan stays on the branch
the gripper follows and never jumps to another minimum. A plan from open fingers first closes
both fingers by the same angle until they touch the object.

What is reachable is limited by the model (0 <= d < a, the tilt limit of docs/model.md, "Validity
domain"), by the existence of the energy well (positive rotational stiffness, i.e. a positive
definite Hessian of eq. 27) and by the joints' ``angle_limits``:
:meth:`OrientationPlanner.reachable_orientations` finds that interval by the same continuation,
bisecting its ends. :func:`continued_path` and :func:`trajectory_times` make the trajectory a
driver is sent (starting where it is commanded now, at most ``max_joint_velocity``), and
:class:`PlanExecution` follows its execution from measured joint angles (reached / diverged).
ROS-agnostic; SI units (rad, N, s).
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from softfinger_ros.core.gripper import (GraspState, GraspStatus, QuasiStaticSolver,
                                         TwoFingerGripper)


DEFAULT_MAX_STEP = math.radians(0.5)   # [rad] largest joint motion between two waypoints


class PlanRefused(ValueError):
    """
    A goal the planner will not plan.

    ``reason`` is one line; ``reachable`` is the (low, high) interval of theta_obj [rad] at the
    requested force, or None if it could not be computed.
    """

    def __init__(self, reason: str, reachable: tuple[float, float] | None = None):
        super().__init__(reason)
        self.reason = reason
        self.reachable = reachable


@dataclass(frozen=True)
class Plan:
    """
    Joint waypoints, their predicted states and the goal they were planned for.

    ``angles`` (N x 2: theta_r, theta_l [rad], the first is the start) and the predicted
    ``states`` of every waypoint (tracked in order).
    """

    angles: np.ndarray
    states: tuple[GraspState, ...]
    theta_obj_goal: float
    normal_force_goal: float

    @property
    def final(self) -> GraspState:
        return self.states[-1]


EXECUTING, REACHED, DIVERGED = 'executing', 'reached', 'diverged'

DELIVERY_ALLOWANCE = 0.1    # [s] the first point of a trajectory is this much later than needed
MIN_POINT_INTERVAL = 1e-6   # [s] between two trajectory points, so that their times increase


def trajectory_times(angles, max_joint_velocity: float, allowance: float = DELIVERY_ALLOWANCE,
                     also_from=None) -> np.ndarray:
    """
    Return the time_from_start [s] of every vertex of a path; the first vertex is at 0.

    The first vertex is where the driver is commanded when the trajectory is sent. Each step takes
    its largest joint motion over ``max_joint_velocity`` [rad/s] (at least
    :data:`MIN_POINT_INTERVAL`, in whole nanoseconds rounded up), and the first point comes
    ``allowance`` [s] later still: a driver
    that replaces its trajectory on arrival, from where it is commanded then (as
    joint_trajectory_controller and gripper_sim do), stays within the velocity limit even if the
    message arrives up to ``allowance`` late, while the previous trajectory moved it on at that
    limit. ``also_from`` (2 angles [rad], or k x 2) are other positions the driver may be
    commanded at: the first step is timed from the farthest.
    """
    angles = np.asarray(angles, float)
    if len(angles) < 2:
        return np.zeros(len(angles))
    steps = np.maximum(np.abs(np.diff(angles, axis=0)).max(axis=1) / max_joint_velocity,
                       MIN_POINT_INTERVAL)
    if also_from is not None:
        steps[0] = max(steps[0], float(np.abs(angles[1] - np.asarray(also_from, float)).max())
                       / max_joint_velocity)
    steps[0] += allowance
    # whole nanoseconds, each step rounded up: a message's time_from_start holds them exactly,
    # so no step of a few microseconds is made faster by the rounding
    return np.concatenate(([0.0], np.cumsum(np.ceil(steps * 1e9)))) / 1e9


@dataclass
class PlanExecution:
    """
    A trajectory as sent to the driver, and the monitor of its execution (:meth:`update`).

    ``angles`` (N x 2: theta_r, theta_l [rad]) are the path's vertices: the first is where the
    driver is commanded when the trajectory is sent, the others are the published points, at
    ``times`` [s] (the first 0) from ``start`` [s, any monotonic clock]; ``seeds`` [rad] is the
    tracked minimum's theta_obj at each vertex (to warm-start a plan from there). The result is:

    - ``reached`` once the path's time is over by ``settle`` [s] (the delivery allowance: the
      driver may have got the trajectory that late) and the joints are within ``tolerance``
      [rad] of its end;
    - ``diverged`` once they have been further than ``tolerance`` from the path for ``timeout``
      [s], or have not moved (by ``tolerance / 2``) for ``timeout`` while more than ``tolerance``
      from where the path commands them, or are still short of its end ``timeout`` after its
      planned end, or nothing was measured for ``timeout`` (:meth:`silent`).

    The distance is to the path, not to the point the clock says: a driver that starts late or
    lags (transport, its own controller) follows all the same, as long as it moves. Being off the
    path counts only once the joints have joined it. A trajectory that starts from rest is
    judged from ``watch_from`` (when its first point is due at the driver, :meth:`from_rest`):
    a driver is never called stopped before it could have moved.
    """

    angles: np.ndarray
    times: np.ndarray
    seeds: np.ndarray
    start: float
    tolerance: float
    timeout: float
    settle: float = DELIVERY_ALLOWANCE
    also_from: np.ndarray | None = None   # k x 2: where else the driver may have been commanded
    watch_from: float = -math.inf    # [s] motion and path are judged from then on
    joint_error: float = math.nan    # [rad] the latest distance to the path
    reason: str = ''
    _off_since: float | None = None
    _joined: bool = False            # the joints have been on the path once
    _still_at: np.ndarray | None = None   # where the joints were when they last moved
    _still_since: float = -math.inf
    _seen_at: float | None = None         # when the latest measurement was taken

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    @property
    def end(self) -> float:
        """Return when the path's time is over [s, the clock of ``start``]."""
        return self.start + self.duration

    def commanded(self, now: float) -> np.ndarray:
        """Return where the path commands the joints at ``now`` (its end after it)."""
        t = now - self.start
        return np.array([np.interp(t, self.times, self.angles[:, j]) for j in (0, 1)])

    def commanded_also(self, now: float) -> list[np.ndarray]:
        """
        Return where else the driver may be commanded at ``now`` (``also_from``).

        A driver commanded at one of ``also_from`` when the trajectory came moves from there to
        the first published point, reached at the same time; after it, the paths agree (empty).
        A path of one vertex publishes nothing: such a driver stays where it was commanded.
        """
        if self.also_from is None:
            return []
        if len(self.angles) < 2:
            return list(np.atleast_2d(self.also_from))
        t = now - self.start
        if t >= self.times[1]:
            return []
        share = max(t, 0.0) / self.times[1]
        return [c + (self.angles[1] - c) * share for c in np.atleast_2d(self.also_from)]

    def seed(self, now: float) -> float:
        """Return the tracked theta_obj [rad] at the vertex the path has reached at ``now``."""
        k = int(np.searchsorted(self.times, now - self.start, side='right')) - 1
        return float(self.seeds[min(max(k, 0), len(self.seeds) - 1)])

    def stretch(self, t_from: float, t_to: float) -> tuple[list, list]:
        """
        Return the path from its commanded position at ``t_from`` to that at ``t_to``.

        (angles, seeds) of both ends and of the vertices between, in travel order: backwards
        along the path if ``t_to < t_from``. Times on the clock of ``start``.
        """
        a, b = t_from - self.start, t_to - self.start
        lo, hi = min(a, b), max(a, b)
        inner = [k for k in range(len(self.times)) if lo < self.times[k] < hi]
        if b < a:
            inner.reverse()
        angles = ([self.commanded(t_from)] + [self.angles[k] for k in inner]
                  + [self.commanded(t_to)])
        seeds = [self.seed(t_from)] + [float(self.seeds[k]) for k in inner] + [self.seed(t_to)]
        return angles, seeds

    def from_rest(self) -> None:
        """Judge motion from when the first point is due at the driver (nothing ran before)."""
        self.watch_from = self.start + float(self.times[min(1, len(self.times) - 1)])

    def following(self, measured, at: float) -> bool:
        """
        Return whether the joints ``measured`` at ``at`` [s] follow the path.

        Following: within ``tolerance`` of where the path commanded them at some time of the
        last ``settle`` (a driver may have got the trajectory that late).
        """
        angles, _ = self.stretch(at - self.settle, at)
        return polyline_distance(angles, measured) <= self.tolerance

    def watch_on(self, previous: PlanExecution) -> None:
        """
        Take over ``previous``'s watch of the joints' motion (this trajectory pre-empted it).

        A driver that stopped under the previous trajectory is not given a new timeout by each
        pre-empting goal.
        """
        self._still_at, self._still_since = previous._still_at, previous._still_since
        self._seen_at = previous._seen_at

    def path_distance(self, measured) -> float:
        """Largest joint deviation [rad] from the nearest point of the path's polyline."""
        return polyline_distance(self.angles, measured)

    def update(self, measured, now: float, measured_at: float | None = None) -> str:
        """
        Return EXECUTING, REACHED or DIVERGED for the ``measured`` angles at ``now``.

        ``measured`` is (theta_r, theta_l) [rad], taken at ``measured_at`` (default ``now``; an
        earlier time when the latest measurement is judged again later). Motion seen in a
        measurement may have happened any time since the one before, so it counts from then.
        """
        measured = np.asarray(measured, float)
        final_error = float(np.abs(measured - self.angles[-1]).max())
        self.joint_error = self.path_distance(measured)
        late = now - self.end
        if late >= self.settle and final_error <= self.tolerance:
            self.joint_error, self._off_since = final_error, None
            return REACHED
        moved = (self._still_at is None
                 or np.abs(measured - self._still_at).max() > 0.5 * self.tolerance)
        seen = now if measured_at is None else measured_at
        if moved:
            self._still_at = measured
            self._still_since = seen if self._seen_at is None else min(seen, self._seen_at)
        self._seen_at = seen
        self._still_since = max(self._still_since, self.watch_from)
        if self.joint_error <= self.tolerance:
            self._joined = True
        if self.joint_error > self.tolerance and self._joined and now >= self.watch_from:
            self._off_since = now if self._off_since is None else self._off_since
            if now - self._off_since >= self.timeout:
                self.reason = (f'the joints did not follow the plan: '
                               f'{self.joint_error:.4g} rad off its path for '
                               f'{now - self._off_since:.2f} s (tolerance {self.tolerance:g} rad)')
                return DIVERGED
        else:
            self._off_since = None
        behind = float(np.abs(measured - self.commanded(now)).max())
        if behind > self.tolerance and now - self._still_since >= self.timeout:
            self.reason = (f'the joints stopped: they have not moved for '
                           f'{now - self._still_since:.2f} s while the plan moved on '
                           f'({behind:.4g} rad away, tolerance {self.tolerance:g} rad)')
            return DIVERGED
        if late >= self.timeout:
            self.reason = (f'the joints did not follow the plan: still {final_error:.4g} rad from '
                           f'its end {late:.2f} s after its planned end (tolerance '
                           f'{self.tolerance:g} rad)')
            return DIVERGED
        return EXECUTING

    def silent(self, last_input: float, now: float) -> str:
        """
        Return DIVERGED if no angles were measured for ``timeout``, else EXECUTING.

        ``last_input`` is when angles last arrived (their arrival, not when they were handled).
        """
        if now - last_input >= self.timeout:
            self.reason = f'no joint states for {now - last_input:.2f} s while executing'
            return DIVERGED
        return EXECUTING


def polyline_distance(vertices, measured) -> float:
    """Largest joint deviation [rad] of ``measured`` from the nearest point of a polyline."""
    q = np.asarray(measured, float)
    vertices = np.asarray(vertices, float)
    a, b = vertices[:-1], vertices[1:]
    if len(a) == 0:
        return float(np.abs(q - vertices[0]).max())
    ab = b - a
    length2 = np.einsum('ij,ij->i', ab, ab)
    f = np.clip(np.einsum('ij,ij->i', q - a, ab) / np.where(length2 > 0, length2, 1.0), 0, 1)
    return float(np.abs(a + ab * f[:, None] - q).max(axis=1).min())


def continued_path(plan: Plan, previous: PlanExecution | None = None, now: float = 0.0,
                   plan_start: float = 0.0,
                   min_motion: float = 1e-7) -> tuple[np.ndarray, np.ndarray]:
    """
    Return (angles, seeds) of the path a driver is sent for ``plan``.

    Without ``previous`` the path is the plan. When ``plan`` pre-empts the trajectory
    ``previous``, it was planned from that trajectory's commanded position at ``plan_start``
    [s, its clock]; the path starts at its commanded position at ``now`` (where the driver is
    commanded when the new trajectory is sent) and follows it to ``plan_start`` -- forwards if
    planning ended earlier, backwards if later -- so the driver never jumps. Consecutive
    vertices closer than ``min_motion`` [rad] are merged.
    """
    angles = [np.asarray(q, float) for q in plan.angles]
    seeds = [float(s.theta_obj) for s in plan.states]
    if len(seeds) < len(angles):           # a plan that does not move keeps one state
        seeds = [seeds[-1]] * len(angles)
    if previous is not None:
        head, head_seeds = previous.stretch(now, plan_start)
        angles, seeds = head[:-1] + angles, head_seeds[:-1] + seeds
    keep = [0] + [k for k in range(1, len(angles))
                  if np.abs(angles[k] - angles[k - 1]).max() > min_motion]
    if len(keep) > 1:
        keep[-1] = len(angles) - 1          # the end is the plan's (within min_motion)
    elif previous is not None and now < previous.end:
        keep.append(0)                      # a hold point: the driver must stop the old motion
    return np.array([angles[k] for k in keep]), np.array([seeds[k] for k in keep])


def _usable(state: GraspState) -> bool:
    """
    Return whether ``state`` is a valid grasp with an energy well.

    Valid: the model holds for both fingertips; energy well: H is positive definite. The normal
    stiffness (sum of 2 pi E d / cos^2 phi) is positive exactly when the fingertips push (F > 0); a
    converged state has a positive rotational stiffness; both are tested.
    """
    return (state.status is GraspStatus.OK and state.rotational_stiffness > 0.0
            and state.force_r > 0.0)


def unusable_reason(state: GraspState) -> str:
    """Return, in plain words, why ``state`` is not a usable grasp (see :func:`_usable`)."""
    if state.status is GraspStatus.OUT_OF_DOMAIN:
        return "a fingertip leaves the model's validity domain"
    if state.status is GraspStatus.NO_MINIMUM:
        return 'the object loses its energy minimum (it would be squeezed out)'
    if state.status is GraspStatus.NO_CONTACT or not state.force_r > 0.0:
        return 'a fingertip loses contact with the object'
    return 'the grasp loses its energy well (no positive rotational stiffness)'


class _Failed(Exception):
    """The continuation cannot take this goal step (left the domain, lost the well, no Newton)."""


class OrientationPlanner:
    """Inverse of the quasi-static grasp map along the tracked branch (see the module doc)."""

    theta_tolerance = 1e-10      # [rad] Newton's residual in theta_obj
    log_force_tolerance = 1e-10  # [1] Newton's residual in log F
    theta_substep = math.radians(0.25)   # [rad] goal step of the orientation continuation
    log_force_substep = 0.25     # [1] goal step of the force continuation (about 28 %)
    fd_step = 1e-7               # [rad] finite-difference step of the Jacobian
    newton_iterations = 12
    min_motion = 1e-7            # [rad] waypoints closer than this to the previous are dropped
    boundary_tolerance = 1e-6    # [rad] ends of the reachable interval; [1] in log F
    sweep_limit = math.radians(45.0)     # [rad] the reachable interval is searched this far

    def __init__(self, gripper: TwoFingerGripper,
                 angle_limits: tuple[float, float] = (-math.pi, math.pi)):
        """
        Plan for ``gripper`` with both joints' closing angles within ``angle_limits``.

        ``angle_limits`` = (min_angle, max_angle) [rad], the mapping's limits: every waypoint,
        and so the reachable range, stays inside them.
        """
        low, high = (float(v) for v in angle_limits)
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise ValueError(f'angle_limits must be finite with min < max, got {angle_limits!r}')
        self.gripper = gripper
        self.angle_limits = (low, high)
        self._solver = QuasiStaticSolver(gripper)

    def _limit_reason(self, q) -> str | None:
        """Return which limit the angles ``q`` pass, in plain words, or None inside."""
        low, high = self.angle_limits
        if max(q[0], q[1]) > high:
            return f'a finger passes max_angle = {high:.4g} rad'
        if min(q[0], q[1]) < low:
            return f'a finger passes min_angle = {low:.4g} rad'
        return None

    # -- forward evaluations ----------------------------------------------------------------
    def _solve_from(self, q, seed: float | None) -> GraspState:
        self._solver.track_from(seed)
        return self._solver.solve(float(q[0]), float(q[1]))

    def current_state(self, theta_r: float, theta_l: float,
                      theta_obj_seed: float | None = None) -> GraspState:
        """
        Return the forward solution at the current angles.

        Solved from ``theta_obj_seed`` (the tracked minimum, e.g. the solver's last output) or
        from first contact.
        """
        return self._solve_from((theta_r, theta_l), theta_obj_seed)

    # -- the continuation -------------------------------------------------------------------
    def _segment(self, q0, s0: GraspState, q1, max_step: float):
        """
        Return the waypoints from q0 (excluded) to q1 (included), tracked from s0.

        Raise _Failed if one is not usable.
        """
        q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
        n = max(1, math.ceil(float(np.abs(q1 - q0).max()) / max_step))
        angles, states, seed = [], [], s0.theta_obj
        for k in range(1, n + 1):
            q = q0 + (q1 - q0) * (k / n)
            beyond = self._limit_reason(q)
            if beyond is not None:
                raise _Failed(beyond)
            s = self._solve_from(q, seed)
            if not _usable(s):
                raise _Failed(unusable_reason(s))
            angles.append(q)
            states.append(s)
            seed = s.theta_obj
        return angles, states

    def _residual(self, s: GraspState, goal) -> np.ndarray:
        return np.array([s.theta_obj - goal[0], math.log(s.force_r) - goal[1]])

    def _jacobian(self, q, s: GraspState) -> np.ndarray:
        jac = np.empty((2, 2))
        base = np.array([s.theta_obj, math.log(s.force_r)])
        for j in range(2):
            qh = np.array(q, float)
            qh[j] += self.fd_step
            sh = self._solve_from(qh, s.theta_obj)
            if not sh.converged or sh.force_r <= 0.0:
                raise _Failed('the object loses its energy minimum next to a waypoint')
            jac[:, j] = (np.array([sh.theta_obj, math.log(sh.force_r)]) - base) / self.fd_step
        return jac

    def _correct(self, q, s: GraspState, goal, max_step: float, jac):
        """
        Run Newton from waypoint (q, s) to the angles whose tracked minimum is ``goal``.

        ``goal`` = (theta_obj, log F); returns (waypoints, states, jacobian).
        """
        angles, states = [], []
        for _ in range(self.newton_iterations):
            r = self._residual(s, goal)
            if abs(r[0]) <= self.theta_tolerance and abs(r[1]) <= self.log_force_tolerance:
                return angles, states, jac
            if jac is None:
                jac = self._jacobian(q, s)
            try:
                step = -np.linalg.solve(jac, r)
            except np.linalg.LinAlgError:
                raise _Failed(
                    'orientation and force are not independent there (singular Jacobian)'
                ) from None
            if not np.all(np.isfinite(step)):
                raise _Failed('orientation and force are not independent there '
                              '(singular Jacobian)')
            q_new = np.asarray(q, float) + step
            seg_a, seg_s = self._segment(q, s, q_new, max_step)
            angles += seg_a
            states += seg_s
            q, s = q_new, seg_s[-1]
            # re-linearise after big steps
            jac = None if np.abs(step).max() > 10 * self.fd_step else jac
        raise _Failed("Newton's method did not converge")

    def _follow(self, q, s: GraspState, start, end, steps: int, max_step: float):
        """
        Continue the goal from ``start`` to ``end`` (theta_obj, log F) in ``steps`` steps.

        Returns (angles, states, last reached fraction t, failure or None).
        """
        angles, states, jac = [], [], None
        start, end = np.asarray(start, float), np.asarray(end, float)
        t_done = 0.0
        for k in range(1, steps + 1):
            t = k / steps
            try:
                a, st, jac = self._correct(q, s, start + (end - start) * t, max_step, jac)
            except _Failed as failure:
                return angles, states, t_done, str(failure)
            if a:
                angles += a
                states += st
                q, s = a[-1], st[-1]
            t_done = t
        return angles, states, 1.0, None

    def _close_until_contact(self, theta_r: float, theta_l: float, max_step: float):
        """
        Return the waypoints closing the fingers from open fingers to a first usable contact.

        Both fingers close by the same angle.
        """
        g = self.gripper

        def gap(delta):
            o_r, o_l = g.fingertip_centres(theta_r + delta, theta_l + delta)
            return float(np.hypot(*(o_r - o_l))) - g.contact_span

        if gap(0.0) < 0.0:
            raise PlanRefused('fingers in contact but no usable grasp at the current angles')
        touch = 0.0
        reach = min(math.pi / 2, self.angle_limits[1] - max(theta_r, theta_l))
        while gap(touch) > 0.0:          # the first touch: scan, then refine in the bracket
            if touch >= reach:
                raise PlanRefused(
                    'the fingers cannot reach the object: closing them never touches it'
                    + (f' within max_angle = {self.angle_limits[1]:.4g} rad'
                       if reach < math.pi / 2 else ''))
            if gap(touch + max_step) <= 0.0:
                from scipy.optimize import brentq   # here: the nodes start without scipy
                touch = brentq(gap, touch, touch + max_step, xtol=1e-14)
                break
            touch += max_step
        q0 = np.array([theta_r, theta_l])
        n = max(1, math.ceil(touch / max_step))
        angles = [q0 + touch * k / n for k in range(1, n + 1)]
        states = [GraspState(float(q[0]), float(q[1]), GraspStatus.NO_CONTACT) for q in angles]
        angles[-1] = q0 + touch          # the solver says no contact exactly at touch
        q = q0 + touch + min(max_step, 1e-3)
        beyond = self._limit_reason(q)
        if beyond is not None:
            raise PlanRefused(f'no grasp right after the fingers touch the object: {beyond}')
        s = self._solve_from(q, None)
        if not _usable(s):
            raise PlanRefused(f'no usable grasp right after the fingers touch the object: '
                              f'{unusable_reason(s)}')
        return angles + [q], states + [s], q, s

    def _to_force(self, q, s, log_force_goal: float, max_step: float):
        """Continuation of the force at the current orientation; refuses with the largest force."""
        steps = max(1, math.ceil(abs(log_force_goal - math.log(s.force_r))
                                 / self.log_force_substep))
        start = (s.theta_obj, math.log(s.force_r))
        angles, states, t, failure = self._follow(q, s, start, (s.theta_obj, log_force_goal),
                                                  steps, max_step)
        if failure is not None:
            limit = self._boundary(q, s, start, (s.theta_obj, log_force_goal), steps, t, max_step)
            f_limit = math.exp(start[1] + (log_force_goal - start[1]) * limit)
            below = log_force_goal < start[1]
            bound, side = ('at least', 'below') if below else ('at most', 'above')
            raise PlanRefused(f'force goal {math.exp(log_force_goal):.4g} N out of reach from '
                              f'this grasp: {bound} {f_limit:.4g} N at theta_obj = '
                              f'{math.degrees(s.theta_obj):+.3f} deg; {side} that {failure}')
        return angles, states

    def _boundary(self, q, s, start, end, steps, t_good, max_step) -> float:
        """
        Return the fraction t of the goal path start -> end at which the continuation fails.

        Found by bisection.
        """
        t_bad = min(1.0, t_good + 1.0 / steps)
        start, end = np.asarray(start, float), np.asarray(end, float)
        span = float(np.abs(end - start).max())
        # re-run up to t_good once, then bisect from there
        a, st, t, _ = self._follow(q, s, start, start + (end - start) * t_good,
                                   max(1, round(t_good * steps)), max_step)
        q_good, s_good = (a[-1], st[-1]) if a else (q, s)
        lo_goal = start + (end - start) * t_good
        while (t_bad - t_good) * span > self.boundary_tolerance:
            t_mid = 0.5 * (t_good + t_bad)
            a, st, _, failure = self._follow(q_good, s_good, lo_goal,
                                             start + (end - start) * t_mid, 1, max_step)
            if failure is None:
                t_good, lo_goal = t_mid, start + (end - start) * t_mid
                if a:
                    q_good, s_good = a[-1], st[-1]
            else:
                t_bad = t_mid
        return t_good

    # -- public -----------------------------------------------------------------------------
    def _grasp(self, theta_r, theta_l, normal_force_goal, max_step, theta_obj_seed):
        """
        Check the inputs, then return waypoints to the goal force at the current orientation.

        The current orientation is 0 from open fingers. Returns (angles, states) starting with the
        current angles.
        """
        for name, value in (('theta_r', theta_r), ('theta_l', theta_l)):
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise PlanRefused(f'{name} must be a finite angle, got {value!r}')
        if not (isinstance(max_step, (int, float)) and math.isfinite(max_step) and max_step > 0):
            raise PlanRefused(f'max_step must be a positive angle, got {max_step!r}')
        if normal_force_goal is not None and not (math.isfinite(normal_force_goal)
                                                  and normal_force_goal > 0.0):
            raise PlanRefused(
                f'force goal must be a finite force > 0 N, got {normal_force_goal!r}')
        q = np.array([float(theta_r), float(theta_l)])
        beyond = self._limit_reason(q)
        if beyond is not None:
            raise PlanRefused(f'the current angles ({q[0]:.4g}, {q[1]:.4g}) rad are outside '
                              f'[min_angle, max_angle]: {beyond}')
        s = self.current_state(q[0], q[1], theta_obj_seed)
        angles, states = [q], [s]
        if not s.in_contact:
            if normal_force_goal is None:
                raise PlanRefused(
                    'no contact and no force goal: give a grasp force to close the fingers')
            a, st, q, s = self._close_until_contact(q[0], q[1], max_step)
            angles += a
            states += st
        elif not _usable(s):
            raise PlanRefused(f'no usable grasp at the current angles: {unusable_reason(s)}')
        if normal_force_goal is not None:
            a, st = self._to_force(q, s, math.log(normal_force_goal), max_step)
            angles += a
            states += st
        return angles, states

    def plan(self, theta_r: float, theta_l: float, theta_obj_goal: float | None = None,
             normal_force_goal: float | None = None, max_step: float = DEFAULT_MAX_STEP,
             theta_obj_seed: float | None = None) -> Plan:
        """
        Return the waypoints from (theta_r, theta_l) [rad] to the orientation and force goals.

        They end at angles whose tracked minimum has ``theta_obj_goal`` [rad] (None: keep the
        current orientation, 0 from open fingers) and ``normal_force_goal`` [N] (None: keep the
        current force). :class:`PlanRefused` otherwise; its reason always says what is reachable
        (at the current force if the force goal is bad).
        """
        try:
            return self._plan(theta_r, theta_l, theta_obj_goal, normal_force_goal, max_step,
                              theta_obj_seed)
        except PlanRefused as refused:
            if refused.reachable is not None:
                raise
            raise self._with_range(refused, theta_r, theta_l, max_step, theta_obj_seed) from None

    def _with_range(self, refused: PlanRefused, theta_r, theta_l, max_step, seed) -> PlanRefused:
        """``refused`` with the range reachable at the current force added to its reason."""
        try:
            low, high = self.reachable_orientations(theta_r, theta_l, None, max_step, seed)
        except PlanRefused:        # no usable grasp now: nothing reachable until one is made
            return PlanRefused(f'{refused.reason}; no grasp now, so no reachable orientation')
        s = self.current_state(theta_r, theta_l, seed)
        return PlanRefused(f'{refused.reason}; reachable now: [{math.degrees(low):+.3f}, '
                           f'{math.degrees(high):+.3f}] deg at {s.force_r:.4g} N', (low, high))

    def _plan(self, theta_r, theta_l, theta_obj_goal, normal_force_goal, max_step, theta_obj_seed):
        if theta_obj_goal is not None and not (isinstance(theta_obj_goal, (int, float))
                                               and math.isfinite(theta_obj_goal)):
            raise PlanRefused(f'orientation goal must be a finite angle, got {theta_obj_goal!r}')
        angles, states = self._grasp(theta_r, theta_l, normal_force_goal, max_step, theta_obj_seed)
        q, s = angles[-1], states[-1]
        log_force = math.log(s.force_r)
        goal = s.theta_obj if theta_obj_goal is None else float(theta_obj_goal)
        steps = max(1, math.ceil(abs(goal - s.theta_obj) / self.theta_substep))
        a, st, _, failure = self._follow(q, s, (s.theta_obj, log_force), (goal, log_force),
                                         steps, max_step)
        if failure is not None:
            low, high = self._sweep(q, s, max_step)
            raise PlanRefused(f'orientation goal {math.degrees(goal):+.3f} deg outside the '
                              f'reachable range [{math.degrees(low):+.3f}, '
                              f'{math.degrees(high):+.3f}] deg at {s.force_r:.4g} N from this '
                              f'grasp; beyond it {failure}', (low, high))
        angles += a
        states += st
        keep = [0] + [k for k in range(1, len(angles))            # drop steps that do not move
                      if np.abs(angles[k] - angles[k - 1]).max() > self.min_motion]
        if len(keep) == 1:                  # no motion: the start is the end
            return Plan(np.array(angles[:1]), (states[-1],), goal, s.force_r)
        keep[-1] = len(angles) - 1          # the end is the solved one (within min_motion)
        return Plan(np.array([angles[k] for k in keep]), tuple(states[k] for k in keep), goal,
                    s.force_r)

    def reachable_orientations(self, theta_r: float, theta_l: float,
                               normal_force: float | None = None,
                               max_step: float = DEFAULT_MAX_STEP,
                               theta_obj_seed: float | None = None) -> tuple[float, float]:
        """
        Return (low, high) theta_obj [rad] reachable from the current grasp at ``normal_force``.

        ``normal_force`` [N] (None: the current force); along the tracked branch with the model
        valid and an energy well; the ends are found to :attr:`boundary_tolerance` and lie inside.
        PlanRefused if the force itself cannot be reached.
        """
        angles, states = self._grasp(theta_r, theta_l, normal_force, max_step, theta_obj_seed)
        return self._sweep(angles[-1], states[-1], max_step)

    def _sweep(self, q, s: GraspState, max_step: float) -> tuple[float, float]:
        ends = []
        start = (s.theta_obj, math.log(s.force_r))
        steps = math.ceil(self.sweep_limit / self.theta_substep)
        for direction in (-1.0, 1.0):
            end = (s.theta_obj + direction * self.sweep_limit, start[1])
            _, _, t, failure = self._follow(q, s, start, end, steps, max_step)
            if failure is not None:
                t = self._boundary(q, s, start, end, steps, t, max_step)
            ends.append(s.theta_obj + direction * self.sweep_limit * t)
        return ends[0], ends[1]
