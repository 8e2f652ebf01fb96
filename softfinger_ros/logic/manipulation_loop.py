# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
manipulation_node without the middleware: goals and joint states in, trajectories and status out.

:class:`ManipulationLoop` is driven by explicit times (``now`` [s], a monotonic clock), so the node
and the tests run the same code:

- :meth:`~ManipulationLoop.joint_state` with each usable JointState's angles and its arrival
  time, :meth:`~ManipulationLoop.bad_joint_state` with the reason for one that names the finger
  joints but cannot be used;
- :meth:`~ManipulationLoop.submit` a goal (a target that is None keeps the present one), or
  :meth:`~ManipulationLoop.refuse` one the caller could not parse. A goal is refused while the
  latest joint state is older than ``joint_state_timeout``; goals that arrive while another is
  planned are coalesced (the latest wins, its None targets filled from the earlier ones);
- :meth:`~ManipulationLoop.take_job` hands out the next :class:`PlanJob`, which the caller runs
  where it likes (manipulation_node: in a process of its own, so planning never holds up the
  joint states and timers, not even through Python's global lock) and gives back to
  :meth:`~ManipulationLoop.finish_job`, which returns the trajectory to send, if any;
- :meth:`~ManipulationLoop.tick` on a timer: silence and divergence are judged there too.

A refusal changes nothing that runs: the running trajectory, its targets and its monitoring go
on. Every trajectory starts where the driver is: while the measured joints follow the running
(or finished) trajectory, a new plan starts where that trajectory will command the driver when
planning is expected to end and is sent joined to it
(:func:`~softfinger_ros.core.orientation_planner.continued_path`); when they are more than
``joint_tolerance`` off it (a restarted driver, fingers moved by hand, a fault), the plan starts at
the measured joints; the first point is always timed from the measured joints too. A plan whose
start the joints have left while it was computed is planned again.

A goal succeeds only when the state solved from the measured joints is within
``goal_tolerance_force`` and ``goal_tolerance_yaw`` of its targets once its trajectory's time is
over; otherwise it is aborted ``goal_time`` later with the numbers. Every goal ends in a
:class:`GoalEnd` (succeeded, refused, superseded, pre-empted, canceled, aborted) in
:attr:`~ManipulationLoop.ended`, with the state achieved when it ended.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import re
import time

import numpy as np
from softfinger_ros.core.frames import yaw_from_quaternion
from softfinger_ros.core.gripper import (GraspState, GraspStatus, QuasiStaticSolver,
                                         TwoFingerGripper)
from softfinger_ros.core.orientation_planner import (continued_path, DELIVERY_ALLOWANCE, DIVERGED,
                                                     EXECUTING, OrientationPlanner, Plan,
                                                     PlanExecution, PlanRefused,
                                                     trajectory_times)
from softfinger_ros.core.text_limits import truncate
from softfinger_ros.logic.status_reporting import CheckReport, ERROR, OK, WARN


IDLE = 'idle'
SUCCEEDED, ABORTED, CANCELED = 'succeeded', 'aborted', 'canceled'   # the action's terminal states
LEVELS = {IDLE: OK, EXECUTING: OK, SUCCEEDED: OK, ABORTED: ERROR, CANCELED: OK}
MAX_FRAME_ID = 256     # [characters] of a goal's frame_id
_FRAME_NAME = re.compile(r'[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*')
GOAL_NONE, GOAL_PLANNING, GOAL_ACCEPTED, GOAL_REFUSED = 'none', 'planning', 'accepted', 'refused'
MAX_HORIZON = 1.0      # [s] a pre-empting plan starts at most this far ahead on the running one


class GoalRefused(ValueError):
    """A goal that cannot be parsed; the message is the one-line reason."""


def yaw_of_quaternion(x: float, y: float, z: float, w: float) -> float:
    """
    Return the yaw [rad, in (-pi, pi]] of a quaternion that rotates about z only.

    Any scale is accepted (the norm is computed without overflow or underflow); GoalRefused if it
    is not a rotation or rotates about another axis.
    """
    values = (x, y, z, w)
    if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
        raise GoalRefused(f'orientation goal is not a rotation (quaternion {values!r})')
    norm = math.hypot(*values)         # scaled: no overflow at 1e160, no underflow at 1e-170
    if not norm > 0.0:
        raise GoalRefused('orientation goal is not a rotation (quaternion norm 0.0)')
    if math.hypot(x, y) > 1e-6 * norm:
        raise GoalRefused('orientation goal rotates about an axis other than z '
                          f'(x={x / norm:.3g}, y={y / norm:.3g} normalised)')
    return yaw_from_quaternion(x, y, z, w)


def frame_name_problem(frame_id: str) -> str:
    """
    Return why ``frame_id`` is not a valid frame name, or ''.

    Valid, as tf2 takes them: at most :data:`MAX_FRAME_ID` characters, names of letters, digits
    and underscores (not starting with a digit) joined by single slashes, no leading slash.
    """
    if len(frame_id) > MAX_FRAME_ID:
        return (f'frame_id of {len(frame_id)} characters is not a valid frame name (at most '
                f'{MAX_FRAME_ID})')
    if not _FRAME_NAME.fullmatch(frame_id):
        return truncate(f'frame_id {frame_id!r} is not a valid frame name (names of letters, '
                        "digits and '_' joined by single '/', no leading '/')")
    return ''


def check_frame(frame_id: str, node_frame: str) -> None:
    """
    Raise GoalRefused unless ``frame_id`` is empty (the node's frame) or ``node_frame``.

    A frame_id that is not a valid frame name is refused as such.
    """
    problem = frame_name_problem(frame_id) if frame_id else ''
    if problem:
        raise GoalRefused(f'orientation goal {problem}')
    if frame_id and frame_id != node_frame:
        raise GoalRefused(truncate(f'orientation goal in frame {frame_id!r}, expected '
                                   f'{node_frame!r}'))


def action_targets(yaw: float, normal_force: float, frame_id: str,
                   node_frame: str) -> tuple[float | None, float | None]:
    """
    Return the (theta_obj [rad], force [N]) targets of a Manipulate goal; None keeps.

    NaN keeps the present target; GoalRefused for another frame, an infinite yaw or a force that
    is infinite or not > 0.
    """
    check_frame(frame_id, node_frame)
    theta = None if math.isnan(yaw) else float(yaw)
    force = None if math.isnan(normal_force) else float(normal_force)
    if theta is not None and not math.isfinite(theta):
        raise GoalRefused(f'orientation goal must be a finite angle or NaN, got {yaw!r}')
    if force is not None and not (math.isfinite(force) and force > 0.0):
        raise GoalRefused(f'force goal must be a finite force > 0 N or NaN, got {normal_force!r}')
    if theta is not None and not -math.pi < theta <= math.pi:
        theta = math.atan2(math.sin(theta), math.cos(theta))
    return theta, force


@dataclass(frozen=True)
class LoopSettings:
    """The node's parameters the loop uses (units in the parameters' descriptions)."""

    max_joint_velocity: float = 0.5
    max_step: float = math.radians(0.5)
    joint_tolerance: float = 0.02
    divergence_timeout: float = 1.0
    joint_state_timeout: float = 0.5
    goal_tolerance_force: float = 0.5
    goal_tolerance_yaw: float = math.radians(0.1)
    goal_time: float = 1.0


@dataclass
class Goal:
    """
    One goal: targets (None keeps the present one), where it came from, the caller's handle.

    ``number`` is set by the loop: the count of goals received when it arrived.
    """

    theta_obj: float | None = None
    normal_force: float | None = None
    kind: str = 'goal'
    token: object = None
    number: int = 0


@dataclass(frozen=True)
class GoalEnd:
    """
    How a goal ended: ``reached`` (succeeded), else ``reason`` (one line).

    ``theta_obj`` [rad] and ``normal_force`` [N] are the state solved from the joints measured
    last when it ended (as :meth:`ManipulationLoop.tracked`), ``stamp`` [ns] that joint state's
    stamp.
    """

    goal: Goal
    reached: bool
    reason: str = ''
    theta_obj: float = math.nan
    normal_force: float = math.nan
    stamp: int = 0
    refused: bool = False     # refused before it started (never planned or sent)


@dataclass(frozen=True)
class Trajectory:
    """Points to send: model angles (K x 2 [rad]) and their time_from_start (K [s])."""

    angles: np.ndarray
    times: np.ndarray


_planners: dict = {}      # of this process, by (gripper, angle limits)


def plan_goal(gripper: TwoFingerGripper, angle_limits: tuple[float, float], start, seed,
              theta_obj: float | None, normal_force: float | None, max_step: float
              ) -> tuple[Plan | None, tuple[float, float] | None, str, float]:
    """
    Return (plan, reachable range at its end, refusal, duration [s]) of one goal.

    A module-level function of plain arguments, so that it runs in another process as well as
    here; a refusal is ('' if planned) the planner's one-line reason.
    """
    began = time.monotonic()
    key = (gripper, tuple(angle_limits))
    planner = _planners.get(key)
    if planner is None:
        if len(_planners) >= 8:
            _planners.clear()
        planner = _planners[key] = OrientationPlanner(gripper, angle_limits)
    plan = reachable = None
    refusal = ''
    try:
        plan = planner.plan(*start, theta_obj, normal_force, max_step=max_step,
                            theta_obj_seed=seed)
        reachable = planner.reachable_orientations(*plan.angles[-1], None, max_step=max_step,
                                                   theta_obj_seed=plan.final.theta_obj)
    except PlanRefused as refused:
        plan, refusal, reachable = None, refused.reason, refused.reachable
    except Exception as error:       # never die on input
        plan, refusal = None, f'planning failed: {error!r}'
    return plan, reachable, refusal, time.monotonic() - began


@dataclass
class PlanJob:
    """
    One planning task: :func:`plan_goal` of :meth:`arguments`, anywhere, then :meth:`take`.

    ``start`` and ``seed`` are where the plan starts; ``previous`` is the trajectory it
    pre-empts, whose commanded position at ``plan_start`` [s] is ``start``.
    """

    gripper: TwoFingerGripper
    angle_limits: tuple[float, float]
    goal: Goal
    theta_obj: float | None
    normal_force: float | None
    start: np.ndarray
    seed: float | None
    plan_start: float
    previous: PlanExecution | None
    max_step: float
    generation: int
    plan: Plan | None = None
    reachable: tuple[float, float] | None = None
    refusal: str = ''
    duration: float = 0.0       # [s] wall time of run()
    canceled: bool = False      # its plan is not used

    def arguments(self) -> tuple:
        """Return the arguments of :func:`plan_goal` for this job."""
        return (self.gripper, self.angle_limits, tuple(float(v) for v in self.start), self.seed,
                self.theta_obj, self.normal_force, self.max_step)

    def take(self, outcome) -> PlanJob:
        """Keep the outcome of :func:`plan_goal`."""
        self.plan, self.reachable, self.refusal, self.duration = outcome
        return self

    def run(self) -> PlanJob:
        """Plan here and now."""
        return self.take(plan_goal(*self.arguments()))


class ManipulationLoop:
    """manipulation_node's goals, plans, execution monitor and status (see the module doc)."""

    def __init__(self, gripper: TwoFingerGripper, angle_limits: tuple[float, float],
                 settings: LoopSettings):
        self.settings = settings
        self.generation = 0
        self._set_model(gripper, angle_limits)
        self.state = IDLE
        self.goal_state = GOAL_NONE
        self.goals_received = 0
        self.reason = ''                  # why the latest goal was refused
        self.end_reason = ''              # why the latest trajectory's goal was aborted
        self.diverged_reason = ''         # set while the latest trajectory has diverged
        self.theta_goal: float | None = None    # targets of the running plan
        self.force_goal: float | None = None
        self.plan: Plan | None = None
        self.reachable: tuple[float, float] | None = None
        self.execution: PlanExecution | None = None
        self.angles: tuple[float, float] | None = None
        self.current: GraspState | None = None
        self.stamp = 0                    # [ns] of the latest usable joint state
        self.last_arrival = -math.inf     # of the latest usable joint state
        self.bad_input = ''               # why the latest unusable one was not used
        self.last_bad_arrival = -math.inf
        self.pending: Goal | None = None
        self.job: PlanJob | None = None
        self.active: Goal | None = None   # the goal whose trajectory runs
        self.plan_goal = 0                # the number of the goal ``state`` is about
        self.ended: list[GoalEnd] = []
        self.planning_time = 0.0          # [s] of the latest plan
        self._expected_planning = 0.05    # [s] a running estimate
        self._final_progress = 0.0        # of a trajectory whose goal ended before its end
        self.changed = True               # the status has news

    def _set_model(self, gripper: TwoFingerGripper, angle_limits) -> None:
        OrientationPlanner(gripper, angle_limits)           # ValueError for bad limits
        self.gripper, self.angle_limits = gripper, tuple(float(v) for v in angle_limits)
        self.tracker = QuasiStaticSolver(gripper)

    def reconfigure(self, gripper: TwoFingerGripper, angle_limits, settings: LoopSettings,
                    mapping_changed: bool = False) -> None:
        """
        Take new parameters; a new model or joint mapping restarts tracking.

        A plan being computed for the old model or mapping is planned again for the new one.
        """
        if mapping_changed or (gripper, tuple(angle_limits)) != (self.gripper,
                                                                 self.angle_limits):
            self._set_model(gripper, angle_limits)
            self.generation += 1
            self.angles = self.current = None
            self.last_arrival = -math.inf
        self.settings = settings

    # -- joint states -------------------------------------------------------------------------
    def joint_state(self, angles: tuple[float, float], now: float, stamp: int = 0) -> None:
        """Take the model angles of a JointState that arrived at ``now`` (its ``stamp`` [ns])."""
        self.angles = (float(angles[0]), float(angles[1]))
        self.current = self.tracker.solve(*self.angles)
        self.stamp = int(stamp)
        self.last_arrival = now
        self.bad_input = ''
        if self.state == EXECUTING:
            self._judge(self.execution.update(self.angles, now), now)

    def bad_joint_state(self, reason: str, now: float) -> None:
        """Take a JointState that names the finger joints but cannot be used, and why."""
        self.bad_input, self.last_bad_arrival = truncate(reason), now

    def stale_reason(self, now: float) -> str:
        """Return why no goal can be planned now (no recent usable joint state), or ''."""
        limit = self.settings.joint_state_timeout
        if self.angles is not None and now - self.last_arrival <= limit:
            return ''
        if self.bad_input and now - self.last_bad_arrival <= limit:
            return truncate(f'the joint states cannot be used: {self.bad_input}')
        if self.angles is None:
            return 'no joint state yet: is the driver running?'
        return (f'the latest joint state is {now - self.last_arrival:.2f} s old '
                f'(joint_state_timeout {limit:g} s): is the driver running?')

    # -- goals --------------------------------------------------------------------------------
    def _count(self, goal: Goal) -> Goal:
        self.goals_received += 1
        goal.number = self.goals_received
        return goal

    def _close(self, goal: Goal, reached: bool, reason: str = '', refused: bool = False) -> None:
        """End ``goal``, with the state solved from the latest measured joints."""
        theta, force = self.tracked()
        self.ended.append(GoalEnd(goal, reached, reason, theta, force, self.stamp, refused))

    def refuse(self, goal: Goal, reason: str, reachable=None, counted: bool = False) -> None:
        """Refuse ``goal`` with ``reason``: nothing that runs changes."""
        if not counted:
            self._count(goal)
        self.reason = truncate(reason)
        if reachable is not None:
            self.reachable = reachable
        if self.pending is None and self.job is None:
            self.goal_state = GOAL_REFUSED
        self._close(goal, False, self.reason, refused=True)
        self.changed = True

    def submit(self, goal: Goal, now: float) -> str:
        """
        Queue ``goal`` for planning; return '' or the reason it was refused.

        A goal queued before and not yet planned is superseded: the latest wins, its None
        targets filled from the one it replaces.
        """
        self._count(goal)
        reason = self.stale_reason(now)
        if reason:
            self.refuse(goal, reason, counted=True)
            return self.reason
        earlier = self.pending
        if earlier is not None:
            if goal.theta_obj is None:
                goal.theta_obj = earlier.theta_obj
            if goal.normal_force is None:
                goal.normal_force = earlier.normal_force
            self._close(earlier, False, f'superseded by goal {goal.number} before it was planned')
        self.pending = goal
        self.goal_state = GOAL_PLANNING
        self.changed = True
        return ''

    def cancel(self, token, now: float) -> Trajectory | None:
        """
        Cancel the goal of ``token``; return the trajectory that stops the driver, if one runs.

        A driver that follows the running trajectory stops on it, where it is commanded
        ``DELIVERY_ALLOWANCE`` from now; one that does not is held where it was measured.
        """
        if self.pending is not None and self.pending.token is token:
            self._close(self.pending, False, 'canceled')
            self.pending = None
        elif self.job is not None and self.job.goal.token is token and not self.job.canceled:
            self.job.canceled = True
            self._close(self.job.goal, False, 'canceled')
        elif self.active is not None and self.active.token is token:
            self._end(CANCELED, 'canceled', now)
            self.theta_goal = self.force_goal = self.plan = None
            execution = self.execution
            if now < execution.end:
                if self.angles is not None and not execution.following(self.angles,
                                                                       self.last_arrival):
                    return self._start(np.array([self.angles, self.angles]),
                                       np.array([execution.seed(now)] * 2), now, state=CANCELED)
                angles, seeds = execution.stretch(now, now + DELIVERY_ALLOWANCE)
                return self._start(np.array(angles), np.array(seeds), now,
                                   self._measured_also(), state=CANCELED)
        self.changed = True
        return None

    # -- planning -----------------------------------------------------------------------------
    def _follows(self, execution: PlanExecution | None) -> bool:
        """Return whether the latest measured joints follow ``execution`` (never once diverged)."""
        return (execution is not None and self.angles is not None and not self.diverged_reason
                and execution.following(self.angles, self.last_arrival))

    def take_job(self, now: float) -> PlanJob | None:
        """
        Return the next planning job (the latest queued goal), or None.

        It starts on the latest trajectory while the measured joints follow it, else at them.
        """
        if self.job is not None or self.pending is None:
            return None
        goal, self.pending = self.pending, None
        reason = self.stale_reason(now)
        if reason:
            self.refuse(goal, reason, counted=True)
            return None
        theta = goal.theta_obj if goal.theta_obj is not None else self.theta_goal
        force = goal.normal_force if goal.normal_force is not None else self.force_goal
        execution = self.execution
        if self._follows(execution):
            plan_start = min(now + self._horizon(), max(now, execution.end))
            start, seed, previous = (execution.commanded(plan_start), execution.seed(plan_start),
                                     execution)
        else:
            current = self.current
            plan_start, previous = now, None
            start = np.array(self.angles, float)
            seed = current.theta_obj if current is not None and current.converged else None
        self.job = PlanJob(self.gripper, self.angle_limits, goal, theta, force, start, seed,
                           plan_start, previous, self.settings.max_step, self.generation)
        return self.job

    def _horizon(self) -> float:
        return min(MAX_HORIZON, 1.5 * self._expected_planning)

    def _left_start(self, job: PlanJob) -> bool:
        """Return whether the driver is no longer where ``job``'s plan starts."""
        if job.previous is not None:
            return (self.execution is not job.previous or bool(self.diverged_reason)
                    or not self._follows(job.previous))
        return (self.angles is None or float(np.abs(np.asarray(self.angles) - job.start).max())
                > self.settings.joint_tolerance)

    def _measured_also(self) -> list:
        return [np.array(self.angles, float)] if self.angles is not None else []

    def finish_job(self, job: PlanJob, now: float) -> Trajectory | None:
        """Take a job's result; return the trajectory to send (None: nothing to send)."""
        if job is not self.job:
            return None
        self.job = None
        self.planning_time = job.duration
        self._expected_planning = 0.5 * (self._expected_planning + job.duration)
        goal = job.goal
        if job.canceled:
            self._settle_goal_state()
            return None
        stale = self.stale_reason(now)
        if job.generation != self.generation or (not stale and self._left_start(job)):
            if self.pending is None:      # plan it again, from where the driver is now
                self.pending = goal
            else:
                self._close(goal, False, f'superseded by goal {self.pending.number}')
            return None
        if job.plan is None or stale:
            self.refuse(goal, f'{stale} (while the goal was planned)' if stale else job.refusal,
                        job.reachable, counted=True)
            self._settle_goal_state()
            return None
        angles, seeds = continued_path(job.plan, job.previous, now, job.plan_start,
                                       OrientationPlanner.min_motion)
        # the first point is timed from every position the driver may be at: where it was
        # measured last, and where a trajectory it may still run commands it now
        also_from = self._measured_also()
        old = self.execution
        if job.previous is None and old is not None and (self.diverged_reason
                                                         or now < old.end + old.settle):
            also_from += [old.commanded(now), *old.commanded_also(now)]
        elif job.previous is not None:
            also_from += job.previous.commanded_also(now)
        if self.active is not None:
            self._close(self.active, False, f'pre-empted by goal {goal.number}')
        self.active, self.plan, self.reachable = goal, job.plan, job.reachable
        self.plan_goal = goal.number
        self.theta_goal, self.force_goal = job.plan.theta_obj_goal, job.plan.normal_force_goal
        self.reason = ''
        self._settle_goal_state(GOAL_ACCEPTED)
        return self._start(angles, seeds, now, also_from)

    def _settle_goal_state(self, done: str | None = None) -> None:
        if self.pending is not None or self.job is not None:
            self.goal_state = GOAL_PLANNING
        elif done is not None:
            self.goal_state = done
        elif self.goal_state == GOAL_PLANNING:
            self.goal_state = GOAL_REFUSED if self.reason else GOAL_NONE
        self.changed = True

    def _start(self, angles: np.ndarray, seeds: np.ndarray, now: float, also_from=(),
               state: str = EXECUTING) -> Trajectory | None:
        s = self.settings
        also_from = np.array(also_from) if len(also_from) else None
        times = trajectory_times(angles, s.max_joint_velocity, also_from=also_from)
        previous = self.execution if self.state == EXECUTING else None
        self.execution = PlanExecution(angles, times, seeds, now, s.joint_tolerance,
                                       s.divergence_timeout, also_from=also_from)
        if previous is not None:
            self.execution.watch_on(previous)
        else:
            self.execution.from_rest()
        self.diverged_reason = self.end_reason = ''
        self.state = state
        self.changed = True
        if self.angles is not None and state == EXECUTING:
            self._judge(self.execution.update(self.angles, now), now)
        if len(angles) < 2:
            return None
        return Trajectory(angles[1:], times[1:])

    # -- monitoring ---------------------------------------------------------------------------
    def tick(self, now: float) -> None:
        """
        Judge silence, divergence and the goal at ``now`` (call it on a timer).

        Between joint states the latest one stands for the joints: one that stopped moving and
        then fell silent is reported by whichever comes first.
        """
        if self.state != EXECUTING:
            return
        state = self.execution.silent(self.last_arrival, now)
        if state == DIVERGED and self.bad_input and now - self.last_bad_arrival < \
                self.settings.divergence_timeout:
            self.execution.reason = truncate(f'joint states arrive but cannot be used for '
                                             f'{now - self.last_arrival:.2f} s: {self.bad_input}')
        if state == EXECUTING and self.angles is not None:
            state = self.execution.update(self.angles, now, self.last_arrival)
        self._judge(state, now)

    def _judge(self, monitored: str, now: float) -> None:
        """End the goal: aborted if diverged; once the time is over, by the achieved state."""
        execution = self.execution
        if monitored == DIVERGED:
            self.diverged_reason = execution.reason
            self._end(ABORTED, f'diverged: {execution.reason}', now)
            return
        over = now - (execution.end + execution.settle)
        if over < 0.0:
            return
        miss = self.miss()
        if not miss:
            self._end(SUCCEEDED, '', now)
        elif over >= self.settings.goal_time:
            self._end(ABORTED, f'not reached: {miss}', now)

    def miss(self) -> str:
        """Return how the achieved state misses the targets (beyond the tolerances), or ''."""
        s, current = self.settings, self.current
        if current is None or not current.valid:
            status = current.status.value if current is not None else 'no joint state'
            return f'no valid grasp at the measured joints ({status})'
        misses = []
        if self.force_goal is not None and not abs(current.force_r - self.force_goal) <= \
                s.goal_tolerance_force:
            digits = _digits(s.goal_tolerance_force)
            misses.append(f'normal force {current.force_r:.{digits}f} N, goal '
                          f'{self.force_goal:.{digits}f} ± {s.goal_tolerance_force:.{digits}f} N')
        if self.theta_goal is not None and not abs(current.theta_obj - self.theta_goal) <= \
                s.goal_tolerance_yaw:
            digits = _digits(math.degrees(s.goal_tolerance_yaw)) + 1
            misses.append(f'yaw {math.degrees(current.theta_obj):+.{digits}f} deg, goal '
                          f'{math.degrees(self.theta_goal):+.{digits}f} ± '
                          f'{math.degrees(s.goal_tolerance_yaw):.{digits}f} deg')
        return ', '.join(misses)

    def _end(self, state: str, reason: str, now: float) -> None:
        """End the running trajectory's goal as ``state`` (the action's terminal state)."""
        self._final_progress = self.progress(now)
        self.state, self.end_reason = state, reason
        self.changed = True
        if self.active is not None:
            goal, self.active = self.active, None
            self._close(goal, state == SUCCEEDED, reason)

    # -- what is reported ---------------------------------------------------------------------
    def tracked(self) -> tuple[float, float]:
        """
        Return (theta_obj [rad], force [N]) tracked from the joint states.

        As solver_node's GraspState: without contact the force is 0 and theta_obj NaN; NaN both
        without a minimum or a joint state.
        """
        current = self.current
        if current is not None and current.status is GraspStatus.NO_CONTACT:
            return math.nan, 0.0
        if current is None or not current.valid:
            return math.nan, math.nan
        return float(current.theta_obj), float(current.force_r)

    def progress(self, now: float) -> float:
        """
        Return the fraction [0, 1] of the latest goal's trajectory time that is over.

        1 once succeeded; a goal aborted or canceled keeps the fraction it ended at.
        """
        execution = self.execution
        if execution is None:
            return 0.0
        if self.state == SUCCEEDED:
            return 1.0
        if self.state != EXECUTING:
            return self._final_progress
        if execution.duration == 0.0:
            return 1.0
        return round(min(1.0, max(0.0, (now - execution.start) / execution.duration)), 3)

    def report(self, now: float) -> CheckReport:
        """Return the status ``<node>: manipulation`` (REP-107) at ``now``."""
        report = CheckReport()
        report.summary(*self._summary(now))
        plan = self.plan
        theta, force = self.tracked()
        execution = self.execution
        low, high = self.reachable if self.reachable else (math.nan, math.nan)
        for key, value in (
                ('state', self.state),
                ('goal', self.goal_state),
                ('goals received', self.goals_received),
                ('goal number', self.plan_goal),
                ('goal theta_obj [rad]', _or_nan(self.theta_goal)),
                ('goal force [N]', _or_nan(self.force_goal)),
                ('predicted theta_obj [rad]', plan.final.theta_obj if plan else math.nan),
                ('predicted force [N]', plan.final.force_r if plan else math.nan),
                ('theta_obj [rad]', theta),
                ('force [N]', force),
                ('error theta_obj [rad]', theta - self.theta_goal
                 if self.theta_goal is not None else math.nan),
                ('joint error [rad]', execution.joint_error if execution else math.nan),
                ('progress [1]', self.progress(now)),
                ('reachable theta_obj min [rad]', low),
                ('reachable theta_obj max [rad]', high),
                ('trajectory duration [s]', execution.duration if execution else 0.0),
                ('joint state age [s]', round(now - self.last_arrival, 3)
                 if math.isfinite(self.last_arrival) else math.inf),
                ('planning time [s]', round(self.planning_time, 4)),
                ('reason', self.reason or 'none')):
            report.add(key, value)
        return report

    def _summary(self, now: float) -> tuple[bytes, str]:
        """Return the status's level and message: the execution's, a refusal, stale joints."""
        state = self.state
        text = {IDLE: 'idle: no goal yet', EXECUTING: 'executing the plan',
                SUCCEEDED: 'succeeded: goal reached',
                ABORTED: f'aborted: {self.end_reason}',
                CANCELED: 'canceled: the driver was stopped'}[state]
        level = LEVELS[state]
        if self.goal_state == GOAL_REFUSED:
            refused = f'goal refused: {self.reason}'
            if level == ERROR:
                return level, f'{text}; {refused}'
            return WARN, refused + ('; the previous plan goes on' if state == EXECUTING else '')
        if self.goal_state == GOAL_PLANNING:
            text += '; planning a new goal'
        stale = self.stale_reason(now) if state != EXECUTING else ''
        if stale and level == OK:
            return WARN, f'{text}; {stale}'
        return level, text


def _digits(tolerance: float) -> int:
    """Return the decimals that show ``tolerance`` (at least 1, at most 9)."""
    if not tolerance > 0.0:
        return 3
    return min(9, max(1, math.ceil(-math.log10(tolerance) - 1e-9)))


def _or_nan(value: float | None) -> float:
    return math.nan if value is None else float(value)
