# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
manipulation_node: orientation and grasp-force goals in; a JointTrajectory for the driver out.

    ros2 run softfinger_ros manipulation_node --ros-args --params-file config/softfinger.yaml \
        -r joint_trajectory:=/gripper_controller/joint_trajectory

Goals come as the action ``manipulate`` (softfinger_msgs/action/Manipulate: accepted or rejected,
feedback, result, cancel) or, for scripts, on the topics ``orientation_goal``
(geometry_msgs/QuaternionStamped: the object's yaw about z in ``frame_id``; an empty frame_id
means ``frame_id``) and ``grasp_force_goal`` (std_msgs/Float64, normal force per fingertip [N]).
A goal sets its targets; the others keep the present ones. A goal is refused while the latest
joint state is older than ``joint_state_timeout``, as joint_trajectory_controller refuses one
without a current state. Planning runs in a process of its own, so joint states, timers and the
status go on while a plan is computed; goals that arrive meanwhile are coalesced (the latest
wins). All the logic is :class:`~softfinger_ros.logic.manipulation_loop.ManipulationLoop`: a
refusal changes nothing that runs, and a goal that pre-empts a running trajectory is sent joined
to it, starting where the driver is commanded now.

Publishes ``joint_trajectory`` (trajectory_msgs/JointTrajectory, reliable) in the driver's joint
names and positions (``position = offset + sign * theta``, the inverse of solver_node's mapping),
``header.stamp`` zero (start on arrival), timed so that no joint is faster than
``max_joint_velocity``; on ``/diagnostics`` (REP-107) the status ``<node>: manipulation``.

The model and the joint mapping follow solver_node's ``gripper_model`` (:mod:`.model_follower`).
"""
from __future__ import annotations

from collections import deque
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
import gc
import math
import multiprocessing
import multiprocessing.util
import os
import signal
import sys

from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import QuaternionStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.node import Node
from rclpy.task import Future
from rclpy.utilities import get_default_context
from sensor_msgs.msg import JointState
from softfinger_msgs.action import Manipulate
from softfinger_ros import contract
from softfinger_ros.core.text_limits import truncate
from softfinger_ros.logic import parameter_specs
from softfinger_ros.logic.manipulation_loop import (action_targets, check_frame, EndKind, Goal,
                                                    GoalEnd, GoalKind, GoalRefused,
                                                    ManipulationLoop, plan_goal, PlanJob,
                                                    Trajectory, yaw_of_quaternion)
from softfinger_ros.logic.message_conversion import ns_to_stamp, stamp_to_ns
from softfinger_ros.logic.node_configs import ManipulationConfig
from softfinger_ros.logic.parameter_specs import Rebuild
from softfinger_ros.logic.solver_pipeline import InputError, JointMapping
from softfinger_ros.logic.solver_statuses import STATUS_MIN_INTERVAL
from softfinger_ros.logic.status_reporting import make_status
from softfinger_ros.nodes.model_follower import ModelFollower
from softfinger_ros.nodes.rclpy_qos import rclpy_qos
from softfinger_ros.nodes.runtime import node_label, restart_timer, run_node, startup_line
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint


MANIPULATION_STATUS_NAME = 'manipulation'
FEEDBACK_PERIOD = 0.1     # [s] of the action's feedback
LOG_THROTTLE = 1.0        # [s] at most one log line per kind of goal end


def trajectory_message(trajectory: Trajectory, mapping: JointMapping) -> JointTrajectory:
    """
    Return the trajectory in the driver's joint names and positions.

    Each position is offset + sign * theta.
    """
    msg = JointTrajectory()
    msg.joint_names = [mapping.right_joint, mapping.left_joint]
    for (theta_r, theta_l), t in zip(trajectory.angles, trajectory.times):
        point = JointTrajectoryPoint()
        point.positions = mapping.positions(theta_r, theta_l)
        sec, nanosec = divmod(int(round(t * 1e9)), 1_000_000_000)
        point.time_from_start = Duration(sec=sec, nanosec=nanosec)
        msg.points.append(point)
    return msg


def _ignore_interrupts() -> None:
    """Let the planner process leave SIGINT (a Ctrl-C of the terminal's group) to the node."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class PlanWorker:
    """
    A process of its own that plans, one job at a time; finished jobs wait in ``finished``.

    A process, not a thread: a plan is pure Python, and in a thread it would hold Python's global
    lock for most of its time, holding up the joint states, timers and statuses of the node.
    The node takes the finished jobs on its timer. If the process dies, the job is refused with
    the reason and a new process is started.
    """

    def __init__(self):
        self.finished: deque[tuple[PlanJob, object]] = deque()
        self._pool = self._start()

    @staticmethod
    def _start() -> ProcessPoolExecutor:
        pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context('spawn'),
                                   initializer=_ignore_interrupts)
        pool.submit(int)            # start it now: the first goal does not wait for its imports
        return pool

    def put(self, job: PlanJob) -> None:
        try:
            future = self._pool.submit(plan_goal, *job.arguments())
        except BrokenProcessPool:
            self._pool = self._start()
            future = self._pool.submit(plan_goal, *job.arguments())
        future.add_done_callback(lambda done: self.finished.append((job, done)))

    def take(self) -> PlanJob | None:
        """Return a finished job with its outcome, or None."""
        if not self.finished:
            return None
        job, future = self.finished.popleft()
        try:
            return job.take(future.result())
        except Exception as error:         # the process died (killed, out of memory)
            if isinstance(error, BrokenProcessPool):
                self._pool = self._start()
            return job.take((None, None, f'planning failed: {error!r}', 0.0))

    def stop(self) -> None:
        """
        Stop at once: the planner process is ended, not waited for.

        A plan or the process's own start-up (its imports) can take seconds on a loaded machine;
        the node's exit does not wait for either.
        """
        self._pool.shutdown(wait=False, cancel_futures=True)
        children = multiprocessing.active_children()
        for child in children:
            child.terminate()
        for child in children:
            child.join(timeout=0.5)
            if child.is_alive():
                child.kill()
                child.join(timeout=0.5)
        self._pool.shutdown(wait=True)     # quick now: its queues' semaphores are released
        self._pool = None
        gc.collect()


def _goal_key(handle: ServerGoalHandle) -> bytes:
    """Return the goal's UUID as bytes: how rclpy keys its goals, and the loop's token."""
    return bytes(handle.goal_id.uuid)


class ManipulationNode(Node):
    def __init__(self, node_name: str = contract.MANIPULATION_NODE, **kwargs):
        super().__init__(node_name, **kwargs)
        parameter_specs.refuse_renamed(self, contract.MANIPULATION_NODE)
        parameter_specs.declare(self, ManipulationConfig.SPECS)
        self.config = ManipulationConfig.from_values(   # a bad YAML fails loudly here
            parameter_specs.values(self, ManipulationConfig.SPECS))
        self.loop = ManipulationLoop(self.config.model.gripper, self.config.angle_limits,
                                     self.config.settings)
        self.follower = ModelFollower(self)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._status_name = f'{node_label(self)}: {MANIPULATION_STATUS_NAME}'
        # by the goal's UUID (bytes), as rclpy keys them: the loop's Goal.token
        self._handles: dict[bytes, ServerGoalHandle] = {}
        self._results: dict[bytes, Future] = {}     # the future of each goal's GoalEnd
        self._cancels: list[bytes] = []
        self._last_status = -math.inf
        self._last_feedback = -math.inf
        self._last_log: dict[tuple[EndKind, GoalKind], tuple[float, int]] = {}

        self.traj_pub = self.create_publisher(JointTrajectory, contract.JOINT_TRAJECTORY,
                                              rclpy_qos(contract.TRAJECTORY_QOS))
        self.diag_pub = self.create_publisher(DiagnosticArray, contract.DIAGNOSTICS,
                                              rclpy_qos(contract.DIAGNOSTICS_QOS))
        subs = [self.create_subscription(JointState, contract.JOINT_STATES, self._on_joint_state,
                                         rclpy_qos(contract.JOINT_STATES_IN.with_depth(100))),
                self.create_subscription(QuaternionStamped, contract.ORIENTATION_GOAL,
                                         self._on_orientation_goal, rclpy_qos(contract.GOAL_QOS)),
                self.create_subscription(Float64, contract.GRASP_FORCE_GOAL, self._on_force_goal,
                                         rclpy_qos(contract.GOAL_QOS)),
                self.follower.subscription]
        self._worker = PlanWorker()
        # rcl_action of Jazzy applies no remap rules to action names: the name is resolved with
        # the node's rules here, so that -r manipulate:=... works as for topics
        self.action_name = self.resolve_topic_name(contract.MANIPULATE)
        self.action_server = ActionServer(
            self, Manipulate, self.action_name, self._execute,
            goal_callback=self._on_action_goal, handle_accepted_callback=self._on_action_accepted,
            cancel_callback=self._on_cancel)
        self._diag_timer = self.create_timer(self.config.diagnostics_period, self.publish_status)
        self._watchdog = self.create_timer(self.config.watchdog_period, self._tick)
        self.publish_status()
        self.get_logger().info(startup_line(
            parameter_specs.describe_model(*self.config.model), subs,
            [self.traj_pub, self.diag_pub])
            + f'; serves the action {self.action_name}')

    def _now(self) -> float:
        """Return the node's clock [s] (with ``use_sim_time``, /clock's): the loop's ``now``."""
        return self.get_clock().now().nanoseconds * 1e-9

    def destroy_node(self) -> None:
        self._worker.stop()
        self.action_server.destroy()
        super().destroy_node()

    def _on_set_parameters(self, changes) -> SetParametersResult:
        refusal = self.follower.refusal(changes)
        if refusal:
            return SetParametersResult(successful=False, reason=refusal)
        try:
            config = self.config.with_changes(changes)
        except (ValueError, TypeError) as error:
            return SetParametersResult(successful=False, reason=truncate(str(error)))
        old, self.config = self.config, config
        self.follower.log_changes(old.values, config.values)
        rebuilds = config.rebuilds(old)
        self.loop.reconfigure(config.model.gripper, config.angle_limits, config.settings,
                              mapping_changed=config.model.mapping != old.model.mapping)
        for flag, timer, period in ((Rebuild.TIMER, self._diag_timer, config.diagnostics_period),
                                    (Rebuild.WATCHDOG, self._watchdog, config.watchdog_period)):
            if flag in rebuilds:
                restart_timer(timer, round(period * 1e9))
        return SetParametersResult(successful=True)

    @property
    def mapping(self) -> JointMapping:
        """Return the joint mapping in use (solver_node's, once heard)."""
        return self.config.model.mapping

    # -- input ------------------------------------------------------------------------------
    def _on_joint_state(self, msg: JointState) -> None:
        # silence is timed from here, never from planning (another process); every callback is
        # short, so a flood of goals does not hold the joint states up (rclpy's EventsExecutor
        # cannot give a callback the message's arrival time)
        now = arrival = self._now()
        try:
            angles = self.mapping.angles(msg)
        except InputError as error:
            if not error.case.skipped:          # names a finger joint but cannot be used
                self.loop.bad_joint_state(str(error), arrival)
            return
        self.loop.joint_state(angles, arrival, stamp_to_ns(msg.header.stamp))
        self._flush(now)

    def _on_orientation_goal(self, msg: QuaternionStamped) -> None:
        now = self._now()
        q = msg.quaternion
        goal = Goal(kind=GoalKind.ORIENTATION)
        try:
            check_frame(msg.header.frame_id, self.config.frame_id)
            goal.theta_obj = yaw_of_quaternion(q.x, q.y, q.z, q.w)
        except GoalRefused as refused:
            self.loop.refuse(goal, str(refused))
        else:
            self.loop.submit(goal, now)
        self._flush(now)

    def _on_force_goal(self, msg: Float64) -> None:
        now = self._now()
        force = float(msg.data)
        goal = Goal(normal_force=force, kind=GoalKind.FORCE)
        if math.isfinite(force) and force > 0.0:
            self.loop.submit(goal, now)
        else:
            self.loop.refuse(goal, f'force goal must be a finite force > 0 N, got {force!r}')
        self._flush(now)

    # -- the action -------------------------------------------------------------------------
    def _action_goal(self, request) -> Goal:
        theta, force = action_targets(request.yaw, request.normal_force, request.frame_id,
                                      self.config.frame_id)
        return Goal(theta, force, GoalKind.ACTION)

    def _on_action_goal(self, request) -> GoalResponse:
        """Accept a goal that parses while the joint states are recent; reject with a reason."""
        now = self._now()
        try:
            self._action_goal(request)
            reason = self.loop.stale_reason(now)
        except GoalRefused as refused:
            reason = str(refused)
        if not reason:
            return GoalResponse.ACCEPT
        self.loop.refuse(Goal(kind=GoalKind.ACTION), reason)        # logged as it ends
        self._flush(now)
        return GoalResponse.REJECT

    def _on_action_accepted(self, handle: ServerGoalHandle) -> None:
        now = self._now()
        key = _goal_key(handle)
        self._handles[key] = handle
        self._results[key] = Future()
        handle.execute()
        try:
            goal = self._action_goal(handle.request)
        except GoalRefused as refused:         # accepted just before: cannot happen
            self.loop.refuse(Goal(kind=GoalKind.ACTION, token=key), str(refused))
        else:
            goal.token = key
            self.loop.submit(goal, now)
        self._flush(now)

    def _on_cancel(self, handle: ServerGoalHandle) -> CancelResponse:
        self._cancels.append(_goal_key(handle))   # acted on by the next tick, once CANCELING
        return CancelResponse.ACCEPT

    async def _execute(self, handle: ServerGoalHandle):
        key = _goal_key(handle)
        end = await self._results[key]
        del self._results[key], self._handles[key]
        if end.kind is EndKind.SUCCEEDED:
            handle.succeed()
        elif handle.is_cancel_requested:
            handle.canceled()
        else:
            handle.abort()
        return Manipulate.Result(reached=end.reached, reason=end.reason, yaw=end.theta_obj,
                                 normal_force=end.normal_force, stamp=ns_to_stamp(end.stamp))

    # -- planning ---------------------------------------------------------------------------
    def _take_plans(self, now: float) -> None:
        while (job := self._worker.take()) is not None:
            self._send(self.loop.finish_job(job, now))
            if job.plan is not None and job.goal is self.loop.active:
                self.get_logger().info(
                    f'{job.goal.kind} goal {job.goal.number}: theta_obj '
                    f'{math.degrees(job.plan.theta_obj_goal):+.3f} deg, force '
                    f'{job.plan.normal_force_goal:.4g} N; '
                    f'{len(self.loop.execution.angles) - 1} points over '
                    f'{self.loop.execution.duration:.3f} s (planned in {job.duration:.3f} s)')

    def _send(self, trajectory: Trajectory | None) -> None:
        if trajectory is not None:
            self.traj_pub.publish(trajectory_message(trajectory, self.mapping))

    def _flush(self, now: float) -> None:
        """Start the next plan, end the goals that ended, publish the status if it changed."""
        job = self.loop.take_job(now)
        if job is not None:
            self._worker.put(job)
        for end in self.loop.take_ended():
            if not end.reached:
                self._log_end(end, now)
            future = self._results.get(end.goal.token)
            if future is not None and not future.done():
                future.set_result(end)
        if self.loop.has_news and now - self._last_status >= STATUS_MIN_INTERVAL:
            self.publish_status()

    def _log_end(self, end: GoalEnd, now: float) -> None:
        """
        Log a goal that ended without reaching it.

        At most once a second for each kind of end and of goal.
        """
        kind = (end.kind, end.goal.kind)
        last, suppressed = self._last_log.get(kind, (-math.inf, 0))
        if now - last < LOG_THROTTLE:
            self._last_log[kind] = (last, suppressed + 1)
            return
        self._last_log[kind] = (now, 0)
        more = f' ({suppressed} more like it in the last second)' if suppressed else ''
        verb = 'refused' if end.refused else 'ended'     # refused: it never started
        self.get_logger().warning(f'{end.goal.kind} goal {end.goal.number} {verb}: '
                                  f'{end.reason}{more}')

    def _tick(self) -> None:
        now = self._now()
        self._take_plans(now)
        while self._cancels:
            self._send(self.loop.cancel(self._cancels.pop(0), now))
        self.loop.tick(now)
        active = self.loop.active
        handle = self._handles.get(active.token) if active is not None else None
        if handle is not None and now - self._last_feedback >= FEEDBACK_PERIOD:
            self._last_feedback = now
            yaw, force = self.loop.tracked()
            handle.publish_feedback(Manipulate.Feedback(
                yaw=yaw, normal_force=force, progress=self.loop.progress(now)))
        self._flush(now)

    # -- diagnostics ------------------------------------------------------------------------
    def publish_status(self) -> None:
        now = self._now()
        self._last_status = now
        self.loop.mark_reported()
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [make_status(self._status_name, self.config.hardware_id,
                                  self.loop.report(now))]
        self.diag_pub.publish(msg)


def main(args=None) -> None:
    """
    Run the node; after a clean stop, leave at once.

    The node, its planner process and rclpy are shut down by then, and the context is
    destroyed (so that other nodes see this one leave at once); the interpreter's own
    teardown of numpy, scipy and rclpy would add about 0.5 s, several seconds on a loaded
    machine, so the process ends without it (streams flushed): it exits within 2 s of SIGINT.
    """
    run_node(ManipulationNode, args)
    get_default_context().destroy()     # the DDS participant leaves the graph now, not by lease
    # what the interpreter's exit runs for multiprocessing: the planner pool's queue semaphores
    # are unlinked now, whether or not its manager thread has let go of them yet (else the
    # resource tracker reports them leaked)
    multiprocessing.util._exit_function()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


if __name__ == '__main__':
    main()
