# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
manipulation_node: orientation and grasp-force goals in; a JointTrajectory for the driver out.

    ros2 run softfinger_ros manipulation_node --ros-args --params-file config/softfinger.yaml \
        -r joint_trajectory:=/gripper_controller/joint_trajectory

Subscribes ``joint_states`` (best effort; the joint mapping of solver_node), ``orientation_goal``
(geometry_msgs/QuaternionStamped: the object's yaw about z in ``frame_id``; an empty frame_id
means ``frame_id``) and ``grasp_force_goal`` (std_msgs/Float64, normal force per fingertip [N]).
A goal sets one of the two targets; the other keeps its last goal (or, if none was given, the
current orientation -- 0 from open fingers -- or the current force). The plan
(:class:`~softfinger_ros.core.orientation_planner.OrientationPlanner`) starts at the latest
joint state and the minimum tracked from the joint states, as solver_node tracks it; a new goal
pre-empts the running plan. A refused goal changes nothing that runs.

Publishes ``joint_trajectory`` (trajectory_msgs/JointTrajectory, reliable) in the driver's joint
names and positions (``position = offset + sign * theta``, the inverse of solver_node's mapping),
``header.stamp`` zero (start on arrival), each point timed so that no joint is faster than
``max_joint_velocity``. On ``/diagnostics`` (REP-107) the status ``<node>: manipulation``: idle,
executing, reached (OK), refused (WARN, with the reason and the reachable range) or diverged
(ERROR: the joints were further than ``joint_tolerance`` from the plan for ``divergence_timeout``).

The model and the joint mapping follow solver_node's ``solver_status`` (:mod:`.model_follower`).
"""
from __future__ import annotations

import math
import time

from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import QuaternionStamped
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState
from softfinger_ros import contract
from softfinger_ros.core.gripper import QuasiStaticSolver
from softfinger_ros.core.orientation_planner import (DIVERGED, EXECUTING, OrientationPlanner, Plan,
                                                     PlanExecution, PlanRefused, REACHED)
from softfinger_ros.logic import parameter_specs
from softfinger_ros.logic.solver_pipeline import InputError, JointMapping
from softfinger_ros.logic.status_reporting import CheckReport, ERROR, make_status, OK, WARN
from softfinger_ros.logic.text_limits import truncate
from softfinger_ros.nodes.model_follower import ModelFollower
from softfinger_ros.nodes.rclpy_qos import rclpy_qos
from softfinger_ros.nodes.runtime import check_io, node_label, run_node, startup_line
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint


MANIPULATION_STATUS_NAME = 'manipulation'


IDLE, REFUSED = 'idle', 'refused'
_LEVELS = {IDLE: OK, EXECUTING: OK, REACHED: OK, REFUSED: WARN, DIVERGED: ERROR}


def trajectory_message(plan: Plan, times: np.ndarray, mapping: JointMapping) -> JointTrajectory:
    """
    Return the plan in the driver's joint names and positions.

    Each position is offset + sign * theta.
    """
    msg = JointTrajectory()
    msg.joint_names = [mapping.right_joint, mapping.left_joint]
    for (theta_r, theta_l), t in zip(plan.angles[1:], times[1:]):
        point = JointTrajectoryPoint()
        point.positions = mapping.positions(theta_r, theta_l)
        sec, nanosec = divmod(int(round(t * 1e9)), 1_000_000_000)
        point.time_from_start = Duration(sec=sec, nanosec=nanosec)
        msg.points.append(point)
    return msg


def _model(values):
    """Return (gripper, mapping), checked as solver_node checks its parameters; ValueError."""
    gripper, mapping, _ = parameter_specs.framed_model_config(
        values, parameter_specs.MANIPULATION_PARAMETERS)
    return gripper, mapping


class ManipulationNode(Node):
    def __init__(self, node_name: str = 'manipulation_node', *, io: str = 'messages', **kwargs):
        check_io(io)       # run_node's --io is accepted; this node's light traffic uses messages
        super().__init__(node_name, **kwargs)
        parameter_specs.refuse_renamed(self, contract.MANIPULATION_NODE)
        parameter_specs.declare(self, parameter_specs.MANIPULATION_PARAMETERS)
        self._values = parameter_specs.values(self, parameter_specs.MANIPULATION_PARAMETERS)
        gripper, self.mapping = _model(self._values)    # a bad YAML fails loudly here
        self._set_model(gripper)
        self.follower = ModelFollower(self, self.resolve_topic_name(contract.SOLVER_STATUS))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._status_name = f'{node_label(self)}: {MANIPULATION_STATUS_NAME}'
        self.state = IDLE
        self.goals_received = 0
        self.reason = ''
        self.theta_goal: float | None = None
        self.force_goal: float | None = None
        self.plan: Plan | None = None
        self.reachable: tuple[float, float] | None = None
        self.angles: tuple[float, float] | None = None
        self.current = None
        self.execution: PlanExecution | None = None
        self._last_input = -math.inf

        self.traj_pub = self.create_publisher(JointTrajectory, contract.JOINT_TRAJECTORY,
                                              rclpy_qos(contract.TRAJECTORY_QOS))
        self.diag_pub = self.create_publisher(DiagnosticArray, contract.DIAGNOSTICS,
                                              rclpy_qos(contract.DIAGNOSTICS_QOS))
        subs = [self.create_subscription(JointState, contract.JOINT_STATES, self._on_joint_state,
                                         rclpy_qos(contract.JOINT_STATES_IN.with_depth(100))),
                self.create_subscription(QuaternionStamped, contract.ORIENTATION_GOAL,
                                         self._on_orientation_goal, rclpy_qos(contract.GOAL_QOS)),
                self.create_subscription(Float64, contract.GRASP_FORCE_GOAL, self._on_force_goal,
                                         rclpy_qos(contract.GOAL_QOS))]
        subs.append(self.create_subscription(
            DiagnosticArray, contract.SOLVER_STATUS,
            lambda msg: msg.status and self.follower.on_solver_status(msg.status[0]),
            rclpy_qos(contract.SOLVER_STATUS_QOS)))
        self._diag_timer = self.create_timer(
            1.0 / self._values['diagnostics_rate'], self.publish_status)
        self.create_timer(0.1, self._watchdog)
        self.publish_status()
        self.get_logger().info(startup_line(
            parameter_specs.describe_model(gripper, self.mapping), subs,
            [self.traj_pub, self.diag_pub]))

    def _set_model(self, gripper) -> None:
        self.gripper = gripper
        self.planner = OrientationPlanner(gripper)
        self.tracker = QuasiStaticSolver(gripper)

    def _on_set_parameters(self, changes) -> SetParametersResult:
        refusal = self.follower.refusal(changes)
        if refusal:
            return SetParametersResult(successful=False, reason=refusal)
        values = parameter_specs.merged(self, parameter_specs.MANIPULATION_PARAMETERS, changes)
        try:
            gripper, mapping = _model(values)
        except (ValueError, TypeError) as error:
            return SetParametersResult(successful=False, reason=truncate(str(error)))
        self.follower.log_changes(self._values, values)
        if (gripper, mapping) != (self.gripper, self.mapping):
            self._set_model(gripper)
            self.mapping = mapping
        if values['diagnostics_rate'] != self._values['diagnostics_rate']:
            self.destroy_timer(self._diag_timer)
            self._diag_timer = self.create_timer(1.0 / values['diagnostics_rate'],
                                                 self.publish_status)
        self._values = values
        return SetParametersResult(successful=True)

    # -- input ------------------------------------------------------------------------------
    def _on_joint_state(self, msg: JointState) -> None:
        try:
            self.angles = self.mapping.angles(msg)
        except InputError:
            return                      # solver_node reports malformed input; not ours
        self.current = self.tracker.solve(*self.angles)
        self._last_input = time.monotonic()
        if self.state == EXECUTING:
            self._monitor()

    def _on_orientation_goal(self, msg: QuaternionStamped) -> None:
        self.goals_received += 1
        frame = msg.header.frame_id
        q = msg.quaternion
        norm = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
        if frame and frame != self._values['frame_id']:
            return self._refuse(f'orientation goal in frame {frame!r}, expected '
                                f"{self._values['frame_id']!r}")
        if not (math.isfinite(norm) and norm > 0.0):
            return self._refuse(f'orientation goal is not a rotation (quaternion norm {norm!r})')
        if math.hypot(q.x, q.y) > 1e-6 * norm:
            return self._refuse('orientation goal rotates about an axis other than z '
                                f'(x={q.x:.3g}, y={q.y:.3g})')
        yaw = 2.0 * math.atan2(q.z, q.w)
        yaw = math.atan2(math.sin(yaw), math.cos(yaw))
        self._new_goal(yaw, self.force_goal, 'orientation')

    def _on_force_goal(self, msg: Float64) -> None:
        self.goals_received += 1
        self._new_goal(self.theta_goal, float(msg.data), 'force')

    # -- planning ---------------------------------------------------------------------------
    def _refuse(self, reason: str, reachable=None) -> None:
        reason = truncate(reason)
        self.reason = reason
        self.reachable = reachable
        self.get_logger().warning(f'goal refused: {reason}')
        self._set_state(REFUSED)

    def _new_goal(self, theta_goal, force_goal, kind: str) -> None:
        if self.angles is None:
            return self._refuse(f'{kind} goal before any joint state')
        seed = (self.current.theta_obj if self.current is not None and self.current.converged
                else None)
        try:
            plan = self.planner.plan(*self.angles, theta_goal, force_goal,
                                     max_step=self._values['max_step'], theta_obj_seed=seed)
            reachable = self.planner.reachable_orientations(
                *plan.angles[-1], None, max_step=self._values['max_step'],
                theta_obj_seed=plan.final.theta_obj)
        except PlanRefused as refused:
            return self._refuse(refused.reason, refused.reachable)
        except Exception as error:       # never die on input
            return self._refuse(f'planning failed: {error!r}')
        self.theta_goal, self.force_goal = plan.theta_obj_goal, plan.normal_force_goal
        self.plan, self.reachable, self.reason = plan, reachable, ''
        self.execution = PlanExecution(
            plan, PlanExecution.timing(plan, self._values['max_joint_velocity']), time.monotonic(),
            self._values['joint_tolerance'], self._values['divergence_timeout'])
        if len(plan.angles) > 1:
            self.traj_pub.publish(trajectory_message(plan, self.execution.times, self.mapping))
        self.get_logger().info(
            f'{kind} goal: theta_obj {math.degrees(plan.theta_obj_goal):+.3f} deg, force '
            f'{plan.normal_force_goal:.4g} N; {len(plan.angles) - 1} points over '
            f'{self.execution.duration:.3f} s')
        self._set_state(EXECUTING)
        self._monitor()

    def _monitor(self) -> None:
        if self.angles is not None:
            self._follow(self.execution.update(self.angles, time.monotonic()))

    def _watchdog(self) -> None:
        if self.state != EXECUTING:
            return
        state = self.execution.silent(self._last_input, time.monotonic())
        if state == EXECUTING:
            self._monitor()
        else:
            self._follow(state)

    def _follow(self, state: str) -> None:
        if state == DIVERGED:
            self.reason = self.execution.reason
            self.get_logger().error(self.reason)
        self._set_state(state)

    # -- diagnostics ------------------------------------------------------------------------
    def _set_state(self, state: str) -> None:
        changed = state != self.state
        self.state = state
        if changed or state == REFUSED:
            self.publish_status()

    def report(self) -> CheckReport:
        report = CheckReport()
        plan = self.plan
        message = {IDLE: 'idle: no goal yet', EXECUTING: 'executing the plan',
                   REACHED: 'goal reached', REFUSED: f'goal refused: {self.reason}',
                   DIVERGED: f'diverged: {self.reason}'}[self.state]
        report.summary(_LEVELS[self.state], message)
        report.add('state', self.state)
        report.add('goals received', self.goals_received)
        report.add('goal theta_obj [rad]',
                   self.theta_goal if self.theta_goal is not None else math.nan)
        report.add('goal force [N]', self.force_goal if self.force_goal is not None else math.nan)
        report.add('predicted theta_obj [rad]', plan.final.theta_obj if plan else math.nan)
        report.add('predicted force [N]', plan.final.force_r if plan else math.nan)
        current = self.current
        ok = current is not None and current.valid
        report.add('theta_obj [rad]', float(current.theta_obj) if ok else math.nan)
        report.add('force [N]', float(current.force_r) if ok else math.nan)
        report.add('error theta_obj [rad]', float(current.theta_obj - self.theta_goal)
                   if ok and self.theta_goal is not None else math.nan)
        execution = self.execution
        report.add('joint error [rad]', execution.joint_error if execution else math.nan)
        duration = execution.duration if execution else 0.0
        elapsed = time.monotonic() - execution.start if execution else 0.0
        report.add('progress [1]', 1.0 if self.state == REACHED or duration == 0.0
                   else round(min(1.0, elapsed / duration), 3))
        low, high = self.reachable if self.reachable else (math.nan, math.nan)
        report.add('reachable theta_obj min [rad]', low)
        report.add('reachable theta_obj max [rad]', high)
        report.add('trajectory duration [s]', duration)
        report.add('reason', self.reason or 'none')
        return report

    def publish_status(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [make_status(self._status_name, self._values['hardware_id'], self.report())]
        self.diag_pub.publish(msg)


def main(args=None) -> None:
    run_node(ManipulationNode, args)


if __name__ == '__main__':
    main()
