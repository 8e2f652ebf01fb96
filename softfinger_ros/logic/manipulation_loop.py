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

The loop never takes its caller's hold-ups for the driver's: a call (a joint state, a goal, a
cancel, a finished job or a tick) that comes more than half a ``divergence_timeout`` after the
loop's previous one finds the caller held up (a loaded machine, a stopped process), and the joint
states that arrived meanwhile may still wait in its queue. So nothing is judged until a tick
later than that call, which judges whatever it finds; at most one tick is passed over in a row,
so a node that is always late still judges. A caller busy with other input (a goal flood) is not
held up: it reads its queue in order.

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
:class:`GoalEnd` whose ``kind`` (:class:`EndKind`: succeeded, refused, superseded, pre-empted,
canceled, diverged, not reached) the caller reads with :meth:`~ManipulationLoop.take_ended`, with
the state achieved when it ended. The loop keeps its state private: the caller reads it through
properties, :meth:`~ManipulationLoop.report` and :attr:`~ManipulationLoop.has_news`. Goals carry
the caller's key (``token``: manipulation_node's action goal UUID), never a ROS object.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum, StrEnum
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


class LoopState(StrEnum):
    """The status's ``state``: idle, executing, or the action's terminal state of the last goal."""

    IDLE = 'idle'
    EXECUTING = EXECUTING
    SUCCEEDED = 'succeeded'
    ABORTED = 'aborted'
    CANCELED = 'canceled'


IDLE, SUCCEEDED, ABORTED, CANCELED = (LoopState.IDLE, LoopState.SUCCEEDED, LoopState.ABORTED,
                                      LoopState.CANCELED)
EXECUTING = LoopState.EXECUTING
LEVELS = {IDLE: OK, EXECUTING: OK, SUCCEEDED: OK, ABORTED: ERROR, CANCELED: OK}
MAX_FRAME_ID = 256     # [characters] of a goal's frame_id
_FRAME_NAME = re.compile(r'[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*')


class GoalState(StrEnum):
    """The status's ``goal``: what became of the latest goal received."""

    NONE = 'none'
    PLANNING = 'planning'
    ACCEPTED = 'accepted'
    REFUSED = 'refused'


class GoalKind(StrEnum):
    """Where a goal came from (the logs name it: ``orientation goal 3 ...``)."""

    GOAL = 'goal'
    ORIENTATION = 'orientation'     # the orientation_goal topic
    FORCE = 'force'                 # the grasp_force_goal topic
    ACTION = 'action'               # the manipulate action


class EndKind(Enum):
    """How a goal ended (:class:`GoalEnd`); ``terminal`` is the action's terminal state."""

    SUCCEEDED = 'succeeded'
    REFUSED = 'refused'             # before it started: never planned or sent
    SUPERSEDED = 'superseded'       # by a later goal before it was planned, or while planned
    PREEMPTED = 'pre-empted'        # by a later goal's trajectory
    CANCELED = 'canceled'
    DIVERGED = 'diverged'           # aborted: the joints left the plan or fell silent
    NOT_REACHED = 'not reached'     # aborted: not within the tolerances in time

    @property
    def terminal(self) -> LoopState:
        """Return the action's terminal state of a goal that ended so."""
        return {EndKind.SUCCEEDED: SUCCEEDED, EndKind.CANCELED: CANCELED}.get(self, ABORTED)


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
    One goal: targets (None keeps the present one), where it came from, the caller's key.

    ``token``: the caller's key of the goal (manipulation_node: the action goal's UUID bytes),
    never a ROS object. ``number`` is set by the loop: the count of goals received when it
    arrived.
    """

    theta_obj: float | None = None
    normal_force: float | None = None
    kind: GoalKind = GoalKind.GOAL
    token: object = None
    number: int = 0


@dataclass(frozen=True)
class GoalEnd:
    """
    How a goal ended: ``kind``, and unless it succeeded the ``reason`` (one line).

    ``theta_obj`` [rad] and ``normal_force`` [N] are the state solved from the joints measured
    last when it ended (as :meth:`ManipulationLoop.tracked`), ``stamp`` [ns] that joint state's
    stamp.
    """

    goal: Goal
    kind: EndKind
    reason: str = ''
    theta_obj: float = math.nan
    normal_force: float = math.nan
    stamp: int = 0

    @property
    def reached(self) -> bool:
        """Return whether the goal succeeded."""
        return self.kind is EndKind.SUCCEEDED

    @property
    def refused(self) -> bool:
        """Return whether it was refused before it started (never planned or sent)."""
        return self.kind is EndKind.REFUSED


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


def _read_only(attribute: str, doc: str) -> property:
    """Return a property that reads ``attribute`` (the loop's state stays its own)."""
    return property(lambda self: getattr(self, attribute), doc=doc)


class ManipulationLoop:
    """manipulation_node's goals, plans, execution monitor and status (see the module doc)."""

    def __init__(self, gripper: TwoFingerGripper, angle_limits: tuple[float, float],
                 settings: LoopSettings):
        self._settings = settings
        self._generation = 0
        self._set_model(gripper, angle_limits)
        self._state = IDLE
        self._goal_state = GoalState.NONE
        self._goals_received = 0
        self._reason = ''                  # why the latest goal was refused
        self._end_reason = ''              # why the latest trajectory's goal was aborted
        self._diverged_reason = ''         # set while the latest trajectory has diverged
        self._theta_goal: float | None = None    # targets of the running plan
        self._force_goal: float | None = None
        self._plan: Plan | None = None
        self._reachable: tuple[float, float] | None = None
        self._execution: PlanExecution | None = None
        self._angles: tuple[float, float] | None = None
        self._current: GraspState | None = None
        self._stamp = 0                    # [ns] of the latest usable joint state
        self._last_arrival = -math.inf     # of the latest usable joint state
        self._bad_input = ''               # why the latest unusable one was not used
        self._last_bad_arrival = -math.inf
        self._last_call: float | None = None     # of any input, finish_job or tick
        self._held_at: float | None = None       # the call that found a hold-up of the caller
        self._passed_over = False          # the latest tick judged nothing (a hold-up)
        self._pending: Goal | None = None
        self._job: PlanJob | None = None
        self._active: Goal | None = None   # the goal whose trajectory runs
        self._plan_goal = 0                # the number of the goal ``state`` is about
        self._ended: list[GoalEnd] = []
        self._planning_time = 0.0          # [s] of the latest plan
        self._expected_planning = 0.05    # [s] on the loop's clock: a running estimate
        self._job_taken = 0.0              # [s] when the latest job was handed out (loop's clock)
        self._final_progress = 0.0        # of a trajectory whose goal ended before its end
        self._changed = True               # the status has news

    def _set_model(self, gripper: TwoFingerGripper, angle_limits) -> None:
        OrientationPlanner(gripper, angle_limits)           # ValueError for bad limits
        self._gripper, self._angle_limits = gripper, tuple(float(v) for v in angle_limits)
        self._tracker = QuasiStaticSolver(gripper)

    # -- what the caller reads (read-only) --------------------------------------------------
    state = _read_only('_state', 'The execution: idle, executing, or how the last one ended.')
    goal_state = _read_only('_goal_state', 'The latest goal: none, planning, accepted, refused.')
    gripper = _read_only('_gripper', 'The gripper model planned with.')
    angle_limits = _read_only('_angle_limits', "The planner's (min, max) closing angles [rad].")
    settings = _read_only('_settings', 'The settings in use.')
    active = _read_only('_active', 'The goal whose trajectory runs, or None.')
    pending = _read_only('_pending', 'The goal queued for planning, or None.')
    job = _read_only('_job', 'The planning job handed out and not yet finished, or None.')
    plan = _read_only('_plan', 'The plan of the latest trajectory, None once canceled.')
    execution = _read_only('_execution', 'The monitor of the latest trajectory sent, or None.')
    angles = _read_only('_angles', 'The model angles of the latest usable joint state, or None.')
    theta_goal = _read_only('_theta_goal', "The running plan's yaw target [rad], or None.")
    diverged_reason = _read_only('_diverged_reason', "Why the latest trajectory diverged, or ''.")
    end_reason = _read_only('_end_reason', "Why the latest trajectory's goal was aborted, or ''.")

    @property
    def has_news(self) -> bool:
        """Return whether the status changed since :meth:`mark_reported`."""
        return self._changed

    def mark_reported(self) -> None:
        """Take note that the status was published."""
        self._changed = False

    def take_ended(self) -> list[GoalEnd]:
        """Return the goals that ended since the last call, oldest first, and forget them."""
        ended, self._ended = self._ended, []
        return ended

    def reconfigure(self, gripper: TwoFingerGripper, angle_limits, settings: LoopSettings,
                    mapping_changed: bool = False) -> None:
        """
        Take new parameters; a new model or joint mapping restarts tracking.

        A plan being computed for the old model or mapping is planned again for the new one.
        """
        if mapping_changed or (gripper, tuple(angle_limits)) != (self._gripper,
                                                                 self._angle_limits):
            self._set_model(gripper, angle_limits)
            self._generation += 1
            self._angles = self._current = None
            self._last_arrival = -math.inf
        self._settings = settings

    # -- joint states -------------------------------------------------------------------------
    def joint_state(self, angles: tuple[float, float], now: float, stamp: int = 0) -> None:
        """Take the model angles of a JointState that arrived at ``now`` (its ``stamp`` [ns])."""
        self._angles = (float(angles[0]), float(angles[1]))
        self._current = self._tracker.solve(*self._angles)
        self._stamp = int(stamp)
        self._last_arrival = now
        self._bad_input = ''
        self._note_call(now)
        if self._state == EXECUTING:
            state = self._execution.update(self._angles, now)
            if self._held_at is None:
                self._judge(state, now)

    def _note_call(self, now: float) -> None:
        """Note a call at ``now``; one long after the one before finds a hold-up (module doc)."""
        if self._last_call is not None and \
                now - self._last_call > 0.5 * self._settings.divergence_timeout:
            self._held_at = now
        self._last_call = now

    def bad_joint_state(self, reason: str, now: float) -> None:
        """Take a JointState that names the finger joints but cannot be used, and why."""
        self._note_call(now)
        self._bad_input, self._last_bad_arrival = truncate(reason), now

    def stale_reason(self, now: float) -> str:
        """Return why no goal can be planned now (no recent usable joint state), or ''."""
        limit = self._settings.joint_state_timeout
        if self._angles is not None and now - self._last_arrival <= limit:
            return ''
        if self._bad_input and now - self._last_bad_arrival <= limit:
            return truncate(f'the joint states cannot be used: {self._bad_input}')
        if self._angles is None:
            return 'no joint state yet: is the driver running?'
        return (f'the latest joint state is {now - self._last_arrival:.2f} s old '
                f'(joint_state_timeout {limit:g} s): is the driver running?')

    # -- goals --------------------------------------------------------------------------------
    def _count(self, goal: Goal) -> Goal:
        self._goals_received += 1
        goal.number = self._goals_received
        return goal

    def _close(self, goal: Goal, kind: EndKind, reason: str = '') -> None:
        """End ``goal``, with the state solved from the latest measured joints."""
        theta, force = self.tracked()
        self._ended.append(GoalEnd(goal, kind, reason, theta, force, self._stamp))

    def refuse(self, goal: Goal, reason: str, reachable=None, counted: bool = False) -> None:
        """Refuse ``goal`` with ``reason``: nothing that runs changes."""
        if not counted:
            self._count(goal)
        self._reason = truncate(reason)
        if reachable is not None:
            self._reachable = reachable
        if self._pending is None and self._job is None:
            self._goal_state = GoalState.REFUSED
        self._close(goal, EndKind.REFUSED, self._reason)
        self._changed = True

    def submit(self, goal: Goal, now: float) -> str:
        """
        Queue ``goal`` for planning; return '' or the reason it was refused.

        A goal queued before and not yet planned is superseded: the latest wins, its None
        targets filled from the one it replaces.
        """
        self._note_call(now)
        self._count(goal)
        reason = self.stale_reason(now)
        if reason:
            self.refuse(goal, reason, counted=True)
            return self._reason
        earlier = self._pending
        if earlier is not None:
            if goal.theta_obj is None:
                goal.theta_obj = earlier.theta_obj
            if goal.normal_force is None:
                goal.normal_force = earlier.normal_force
            self._close(earlier, EndKind.SUPERSEDED,
                        f'superseded by goal {goal.number} before it was planned')
        self._pending = goal
        self._goal_state = GoalState.PLANNING
        self._changed = True
        return ''

    def cancel(self, token, now: float) -> Trajectory | None:
        """
        Cancel the goal of ``token``; return the trajectory that stops the driver, if one runs.

        A driver that follows the running trajectory stops on it, where it is commanded
        ``DELIVERY_ALLOWANCE`` from now; one that does not is held where it was measured, also
        after the trajectory's time is over (a stalled driver would push on to its end).
        """
        self._note_call(now)
        if self._pending is not None and self._pending.token == token:
            self._close(self._pending, EndKind.CANCELED, 'canceled')
            self._pending = None
        elif self._job is not None and self._job.goal.token == token and not self._job.canceled:
            self._job.canceled = True
            self._close(self._job.goal, EndKind.CANCELED, 'canceled')
        elif self._active is not None and self._active.token == token:
            self._end(EndKind.CANCELED, 'canceled', now)
            self._theta_goal = self._force_goal = self._plan = None
            execution = self._execution
            if self._angles is not None and not execution.following(
                    self._angles, self._last_arrival):
                return self._start(np.array([self._angles, self._angles]),
                                   np.array([execution.seed(now)] * 2), now,
                                   [execution.commanded(now), *execution.commanded_also(now)],
                                   state=CANCELED)
            if now < execution.end:
                angles, seeds = execution.stretch(now, now + DELIVERY_ALLOWANCE)
                return self._start(np.array(angles), np.array(seeds), now,
                                   self._measured_also() + execution.commanded_also(now),
                                   state=CANCELED)
        self._changed = True
        return None

    # -- planning -----------------------------------------------------------------------------
    def _follows(self, execution: PlanExecution | None) -> bool:
        """Return whether the latest measured joints follow ``execution`` (never once diverged)."""
        return (execution is not None and self._angles is not None and not self._diverged_reason
                and execution.following(self._angles, self._last_arrival))

    def take_job(self, now: float) -> PlanJob | None:
        """
        Return the next planning job (the latest queued goal), or None.

        It starts on the latest trajectory while the measured joints follow it, else at them.
        """
        if self._job is not None or self._pending is None:
            return None
        goal, self._pending = self._pending, None
        reason = self.stale_reason(now)
        if reason:
            self.refuse(goal, reason, counted=True)
            return None
        theta = goal.theta_obj if goal.theta_obj is not None else self._theta_goal
        force = goal.normal_force if goal.normal_force is not None else self._force_goal
        execution = self._execution
        if self._follows(execution):
            plan_start = min(now + self._horizon(), max(now, execution.end))
            start, seed, previous = (execution.commanded(plan_start), execution.seed(plan_start),
                                     execution)
        else:
            current = self._current
            plan_start, previous = now, None
            start = np.array(self._angles, float)
            seed = current.theta_obj if current is not None and current.converged else None
        self._job = PlanJob(self._gripper, self._angle_limits, goal, theta, force, start, seed,
                            plan_start, previous, self._settings.max_step, self._generation)
        self._job_taken = now
        return self._job

    def _horizon(self) -> float:
        return min(MAX_HORIZON, 1.5 * self._expected_planning)

    def _left_start(self, job: PlanJob) -> bool:
        """Return whether the driver is no longer where ``job``'s plan starts."""
        if job.previous is not None:
            return (self._execution is not job.previous or bool(self._diverged_reason)
                    or not self._follows(job.previous))
        return (self._angles is None or float(np.abs(np.asarray(self._angles) - job.start).max())
                > self._settings.joint_tolerance)

    def _measured_also(self) -> list:
        return [np.array(self._angles, float)] if self._angles is not None else []

    def finish_job(self, job: PlanJob, now: float) -> Trajectory | None:
        """Take a job's result; return the trajectory to send (None: nothing to send)."""
        self._note_call(now)
        if job is not self._job:
            return None
        self._job = None
        self._planning_time = job.duration
        # the horizon is on the loop's clock (with use_sim_time, /clock's): how long a plan took
        # from its hand-out to its result, not the planner's wall time
        self._expected_planning = 0.5 * (self._expected_planning + now - self._job_taken)
        goal = job.goal
        if job.canceled:
            self._settle_goal_state()
            return None
        stale = self.stale_reason(now)
        if job.generation != self._generation or (not stale and self._left_start(job)):
            if self._pending is None:      # plan it again, from where the driver is now
                self._pending = goal
            else:
                self._close(goal, EndKind.SUPERSEDED, f'superseded by goal {self._pending.number}')
            return None
        if job.plan is None or stale:
            self.refuse(goal, f'{stale} (while the goal was planned)' if stale else job.refusal,
                        job.reachable, counted=True)
            self._settle_goal_state()
            return None
        angles, seeds = continued_path(job.plan, job.previous, now, job.plan_start,
                                       OrientationPlanner.min_motion)
        # the first point is timed from every position the driver may be at: where it was
        # measured last, and where the latest trajectory commands it until this one arrives (a
        # driver that stalled or lags is still commanded there once the trajectory is over: it
        # holds its last point; one that gets this trajectory late went on along the latest)
        also_from = self._measured_also()
        old = self._execution
        if old is not None:
            also_from += [*old.stretch(now, now + DELIVERY_ALLOWANCE)[0],
                          *old.commanded_also(now)]
        if self._active is not None:
            self._close(self._active, EndKind.PREEMPTED, f'pre-empted by goal {goal.number}')
        self._active, self._plan, self._reachable = goal, job.plan, job.reachable
        self._plan_goal = goal.number
        self._theta_goal, self._force_goal = job.plan.theta_obj_goal, job.plan.normal_force_goal
        self._reason = ''
        self._settle_goal_state(GoalState.ACCEPTED)
        return self._start(angles, seeds, now, also_from)

    def _settle_goal_state(self, done: GoalState | None = None) -> None:
        if self._pending is not None or self._job is not None:
            self._goal_state = GoalState.PLANNING
        elif done is not None:
            self._goal_state = done
        elif self._goal_state == GoalState.PLANNING:
            self._goal_state = GoalState.REFUSED if self._reason else GoalState.NONE
        self._changed = True

    def _start(self, angles: np.ndarray, seeds: np.ndarray, now: float, also_from=(),
               state: LoopState = EXECUTING) -> Trajectory | None:
        s = self._settings
        also_from = np.array(also_from) if len(also_from) else None
        times = trajectory_times(angles, s.max_joint_velocity, also_from=also_from)
        previous = self._execution if self._state == EXECUTING else None
        self._execution = PlanExecution(angles, times, seeds, now, s.joint_tolerance,
                                        s.divergence_timeout, also_from=also_from)
        if previous is not None:
            self._execution.watch_on(previous)
        else:
            self._execution.from_rest()
        self._diverged_reason = self._end_reason = ''
        self._state = state
        self._changed = True
        if self._angles is not None and state == EXECUTING:
            monitored = self._execution.update(self._angles, now)
            if self._held_at is None:
                self._judge(monitored, now)
        if len(angles) < 2:
            return None
        return Trajectory(angles[1:], times[1:])

    # -- monitoring ---------------------------------------------------------------------------
    def tick(self, now: float) -> None:
        """
        Judge silence, divergence and the goal at ``now`` (call it on a timer).

        Between joint states the latest one stands for the joints: one that stopped moving and
        then fell silent is reported by whichever comes first. After a hold-up of the caller,
        the first tick judges nothing (module doc).
        """
        self._note_call(now)
        if self._held_at is not None:
            if now <= self._held_at and not self._passed_over:
                self._passed_over = True
                return
            self._held_at = None
        self._passed_over = False
        if self._state != EXECUTING:
            return
        state = self._execution.silent(self._last_arrival, now)
        if state == DIVERGED and self._bad_input and now - self._last_bad_arrival < \
                self._settings.divergence_timeout:
            self._execution.reason = truncate(
                f'joint states arrive but cannot be used for '
                f'{now - self._last_arrival:.2f} s: {self._bad_input}')
        if state == EXECUTING and self._angles is not None:
            state = self._execution.update(self._angles, now, self._last_arrival)
        self._judge(state, now)

    def _judge(self, monitored: str, now: float) -> None:
        """End the goal: aborted if diverged; once the time is over, by the achieved state."""
        execution = self._execution
        if monitored == DIVERGED:
            self._diverged_reason = execution.reason
            self._end(EndKind.DIVERGED, f'diverged: {execution.reason}', now)
            return
        over = now - (execution.end + execution.settle)
        if over < 0.0:
            return
        miss = self.miss()
        if not miss:
            self._end(EndKind.SUCCEEDED, '', now)
        elif over >= self._settings.goal_time:
            self._end(EndKind.NOT_REACHED, f'not reached: {miss}', now)

    def miss(self) -> str:
        """Return how the achieved state misses the targets (beyond the tolerances), or ''."""
        s, current = self._settings, self._current
        if current is None or not current.valid:
            status = current.status.value if current is not None else 'no joint state'
            return f'no valid grasp at the measured joints ({status})'
        misses = []
        if self._force_goal is not None and not abs(current.force_r - self._force_goal) <= \
                s.goal_tolerance_force:
            digits = _digits(s.goal_tolerance_force)
            misses.append(f'normal force {current.force_r:.{digits}f} N, goal '
                          f'{self._force_goal:.{digits}f} ± {s.goal_tolerance_force:.{digits}f} N')
        if self._theta_goal is not None and not abs(current.theta_obj - self._theta_goal) <= \
                s.goal_tolerance_yaw:
            digits = _digits(math.degrees(s.goal_tolerance_yaw)) + 1
            misses.append(f'yaw {math.degrees(current.theta_obj):+.{digits}f} deg, goal '
                          f'{math.degrees(self._theta_goal):+.{digits}f} ± '
                          f'{math.degrees(s.goal_tolerance_yaw):.{digits}f} deg')
        return ', '.join(misses)

    def _end(self, kind: EndKind, reason: str, now: float) -> None:
        """End the running trajectory's goal so (``state``: the action's terminal state)."""
        self._final_progress = self.progress(now)
        self._state, self._end_reason = kind.terminal, reason
        self._changed = True
        if self._active is not None:
            goal, self._active = self._active, None
            self._close(goal, kind, reason)

    # -- what is reported ---------------------------------------------------------------------
    def tracked(self) -> tuple[float, float]:
        """
        Return (theta_obj [rad], force [N]) tracked from the joint states.

        As solver_node's GraspState: without contact the force is 0 and theta_obj NaN; NaN both
        without a minimum or a joint state.
        """
        current = self._current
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
        execution = self._execution
        if execution is None:
            return 0.0
        if self._state == SUCCEEDED:
            return 1.0
        if self._state != EXECUTING:
            return self._final_progress
        if execution.duration == 0.0:
            return 1.0
        return round(min(1.0, max(0.0, (now - execution.start) / execution.duration)), 3)

    def report(self, now: float) -> CheckReport:
        """Return the status ``<node>: manipulation`` (REP-107) at ``now``."""
        report = CheckReport()
        report.summary(*self._summary(now))
        plan = self._plan
        theta, force = self.tracked()
        execution = self._execution
        low, high = self._reachable if self._reachable else (math.nan, math.nan)
        for key, value in (
                ('state', self._state),
                ('goal', self._goal_state),
                ('goals received', self._goals_received),
                ('goal number', self._plan_goal),
                ('goal theta_obj [rad]', _or_nan(self._theta_goal)),
                ('goal force [N]', _or_nan(self._force_goal)),
                ('predicted theta_obj [rad]', plan.final.theta_obj if plan else math.nan),
                ('predicted force [N]', plan.final.force_r if plan else math.nan),
                ('theta_obj [rad]', theta),
                ('force [N]', force),
                ('error theta_obj [rad]', theta - self._theta_goal
                 if self._theta_goal is not None else math.nan),
                ('joint error [rad]', execution.joint_error if execution else math.nan),
                ('progress [1]', self.progress(now)),
                ('reachable theta_obj min [rad]', low),
                ('reachable theta_obj max [rad]', high),
                ('trajectory duration [s]', execution.duration if execution else 0.0),
                ('joint state age [s]', round(now - self._last_arrival, 3)
                 if math.isfinite(self._last_arrival) else math.inf),
                ('planning time [s]', round(self._planning_time, 4)),
                ('reason', self._reason or 'none')):
            report.add(key, value)
        return report

    def _summary(self, now: float) -> tuple[bytes, str]:
        """Return the status's level and message: the execution's, a refusal, stale joints."""
        state = self._state
        text = {IDLE: 'idle: no goal yet', EXECUTING: 'executing the plan',
                SUCCEEDED: 'succeeded: goal reached',
                ABORTED: f'aborted: {self._end_reason}',
                CANCELED: 'canceled: the driver was stopped'}[state]
        level = LEVELS[state]
        if self._goal_state == GoalState.REFUSED:
            refused = f'goal refused: {self._reason}'
            if level == ERROR:
                return level, f'{text}; {refused}'
            return WARN, refused + ('; the previous plan goes on' if state == EXECUTING else '')
        if self._goal_state == GoalState.PLANNING:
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
