# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
solver_node: finger JointState in; object pose, fingertip displacements and energy out.

    ros2 run softfinger_ros solver_node --ros-args --params-file config/softfinger.yaml \
        -r joint_states:=/my_gripper/joint_states

Subscribes ``joint_states`` (best effort, so it matches reliable and sensor-data publishers).
Publishes (reliable, depth 10, every output stamped with the input's header.stamp):
``object_pose`` (geometry_msgs/PoseStamped), ``fingertip_displacements`` (sensor_msgs/JointState:
position = d [m], effort = normal force [N]), ``potential_energy`` (std_msgs/Float64 [J]),
``predicted_effort`` (sensor_msgs/JointState: the driver's finger joints, effort = the torques
they hold [N m] in the driver's convention, only for a valid grasp), ``grasp_state``
(softfinger_msgs/GraspState: the whole solved grasp of every solved input, the one output the
other nodes read), ``gripper_model`` (softfinger_msgs/GripperModel, reliable + transient local,
depth 1: the model and joint mapping, at start and whenever they change),
``solver_status`` (diagnostic_msgs/DiagnosticArray, reliable + transient local: last input case,
counters, model signature; at once when the case changes, otherwise every ``status_period``) and
``grasp_markers`` (visualization_msgs/MarkerArray, reliable + transient local, depth 1: the
latest solved state drawn by :mod:`softfinger_ros.core.grasp_markers`, on a ``marker_rate``
timer and only when the state changed, so the per-input path does no drawing) and, for every
valid grasp while ``publish_tf`` is true, the transform ``frame_id`` -> ``object_frame_id`` on
``/tf`` (tf2_msgs/TFMessage, tf2's broadcaster QoS): the object_pose point and orientation.
Its timers, status periods and the window of the publisher-switch warning run on the node's clock
(with ``use_sim_time``, /clock's time).
All the work is done by :class:`~softfinger_ros.logic.solver_pipeline.SolverPipeline`.

solver_node is the one place the model and the joint mapping are set: ``gripper_model`` carries
them, and stability_node and manipulation_node follow it. It also
tells when the finger joints come from more than one publisher (their angles jump between two
sources, :mod:`~softfinger_ros.logic.publisher_sources`) and says so there (WARN, and a counter).

I/O: the node takes the CDR bytes of ``joint_states`` (a raw subscription), decodes them with
:mod:`softfinger_ros.io.cdr` and publishes CDR bytes encoded by
:mod:`softfinger_ros.logic.hot_path` (the encoders ``softfinger process`` writes with), which
costs a fraction of rclpy's message conversion. A message that does not decode is dropped with a
(throttled) warning.
"""
from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState
from softfinger_msgs.msg import GraspState, GripperModel
from softfinger_ros import contract
from softfinger_ros.core.text_limits import truncate
from softfinger_ros.io import cdr
from softfinger_ros.logic import hot_path, parameter_specs
from softfinger_ros.logic.message_conversion import drawing, grasp_marker_bytes
from softfinger_ros.logic.node_configs import SolverConfig
from softfinger_ros.logic.parameter_specs import Rebuild
from softfinger_ros.logic.publisher_sources import SourceSwitches, SWITCHES_KEY
from softfinger_ros.logic.solver_pipeline import InputCase, SolverPipeline
from softfinger_ros.logic.solver_statuses import solver_status_message, STATUS_MIN_INTERVAL
from softfinger_ros.nodes.rclpy_qos import rclpy_qos
from softfinger_ros.nodes.runtime import node_label, restart_timer, run_node, startup_line
from std_msgs.msg import Float64
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray


OUTPUT_QOS = rclpy_qos(contract.SOLVER_OUTPUT)
EFFORT_QOS = rclpy_qos(contract.PREDICTED_EFFORT_QOS)
STATUS_QOS = rclpy_qos(contract.SOLVER_STATUS_QOS)     # depth 1, latched
MODEL_QOS = rclpy_qos(contract.GRIPPER_MODEL_QOS)      # depth 1, latched
MARKER_QOS = rclpy_qos(contract.GRASP_MARKERS_QOS)
TF_QOS = rclpy_qos(contract.TF_QOS)
LOG_THROTTLE = 1.0  # [s] at most one log line per case and second, even if episodes flap
# (flood guards, the log's throttle and the 20 Hz bound of solver_status, stay on the monotonic
# clock: they bound output per real second, and sim time may stand still)


class SolverNode(Node):
    def __init__(self, node_name: str = contract.SOLVER_NODE, **kwargs):
        super().__init__(node_name, **kwargs)
        parameter_specs.declare(self, SolverConfig.SPECS)
        config = SolverConfig.from_values(    # bad YAML: ValueError
            parameter_specs.values(self, SolverConfig.SPECS))
        self.pipeline = SolverPipeline(config.model.gripper, config.model.mapping,
                                       config.frame_id)
        self.config = config
        self._model = parameter_specs.gripper_model_message(
            config.values, self.get_fully_qualified_name())
        self._sources = SourceSwitches(clock=self._now)
        self._sources_warned = False
        self._status_name = f'{node_label(self)}: solver'
        self._last_log: dict[object, float] = {}
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.pose_pub = self.create_publisher(PoseStamped, contract.OBJECT_POSE, OUTPUT_QOS)
        self.disp_pub = self.create_publisher(JointState, contract.FINGERTIP_DISPLACEMENTS,
                                              OUTPUT_QOS)
        self.energy_pub = self.create_publisher(Float64, contract.POTENTIAL_ENERGY, OUTPUT_QOS)
        self.effort_pub = self.create_publisher(JointState, contract.PREDICTED_EFFORT, EFFORT_QOS)
        self.grasp_pub = self.create_publisher(GraspState, contract.GRASP_STATE,
                                               rclpy_qos(contract.GRASP_STATE_QOS))
        self.tf_pub = self.create_publisher(TFMessage, contract.TF, TF_QOS)
        self.status_pub = self.create_publisher(DiagnosticArray, contract.SOLVER_STATUS,
                                                STATUS_QOS)
        self.model_pub = self.create_publisher(GripperModel, contract.GRIPPER_MODEL, MODEL_QOS)
        self.model_pub.publish(self._model)
        self.joint_sub = self.create_subscription(
            JointState, contract.JOINT_STATES, self._on_serialized_joint_state,
            rclpy_qos(contract.JOINT_STATES_IN, depth=config.input_queue_depth), raw=True)
        self._status_timer = self.create_timer(config.status_period, self.publish_status)
        self._status_pending = False
        self._last_status = -float('inf')
        self.create_timer(STATUS_MIN_INTERVAL, self._flush_status)
        self.marker_pub = self.create_publisher(MarkerArray, contract.GRASP_MARKERS, MARKER_QOS)
        self._drawn = None          # what the last published markers show (_drawing)
        self._marker_timer = self.create_timer(  # a period of 1 s while off: it is canceled
            (config.marker_period_ns or 1_000_000_000) / 1e9, self.publish_markers,
            autostart=bool(config.marker_period_ns))
        self.publish_status()
        self.get_logger().info(startup_line(
            parameter_specs.describe_model(self.pipeline.gripper, self.pipeline.mapping),
            [self.joint_sub], [self.pose_pub, self.disp_pub, self.energy_pub, self.status_pub,
                               self.effort_pub, self.grasp_pub, self.model_pub, self.tf_pub]))

    def _now(self) -> float:
        """Return the node's clock [s]: ROS time, so /clock's under ``use_sim_time``."""
        return self.get_clock().now().nanoseconds * 1e-9

    # -- parameters -------------------------------------------------------------------------
    def _on_set_parameters(self, changes) -> SetParametersResult:
        try:
            config = self.config.with_changes(changes)
        except (ValueError, TypeError) as error:
            return SetParametersResult(successful=False, reason=truncate(str(error)))
        old, self.config = self.config, config
        rebuilds = config.rebuilds(old)
        for line in parameter_specs.changes_text(old.values, config.values):
            self.get_logger().info(line)
        model = parameter_specs.gripper_model_message(config.values,
                                                      self.get_fully_qualified_name())
        followed_changed = model != self._model
        self._model = model
        # single-threaded executor: no input is handled between this swap and the next message
        if Rebuild.MODEL in rebuilds and config.model != (self.pipeline.gripper,
                                                          self.pipeline.mapping):
            self.pipeline.reconfigure(config.model.gripper, config.model.mapping,
                                      config.frame_id)
            self.get_logger().info('parameters changed: model reloaded, tracking restarts')
        else:    # frame_id, hardware_id, status_period, the TF: the tracked minimum stays
            self.pipeline.frame_id = config.frame_id
        if Rebuild.TIMER in rebuilds:
            restart_timer(self._status_timer, round(config.status_period * 1e9))
        self._drawn = None          # redraw: the frame, the model or the sizes may have changed
        if Rebuild.MARKERS in rebuilds:
            self._set_marker_period(config.marker_period_ns)
        if followed_changed:
            self.model_pub.publish(model)   # the followers apply the new model at once
        return SetParametersResult(successful=True)

    # -- markers ----------------------------------------------------------------------------
    def _set_marker_period(self, period_ns: int) -> None:
        """Run the marker timer at ``period_ns`` (0: stop it)."""
        timer = self._marker_timer
        if not period_ns:
            timer.cancel()
            return
        restart_timer(timer, period_ns)

    def _drawing(self) -> tuple:
        """Return what the markers of the latest state show and the model they are drawn with."""
        return drawing(self.pipeline.last_state), self.pipeline.gripper

    def publish_markers(self) -> None:
        """
        Publish the latest solved state as grasp_markers, if it changed since the last ones.

        Equal inputs (a driver at rest) give equal states: nothing is re-sent, and the latched
        topic keeps the last markers for late subscribers.
        """
        pipeline = self.pipeline
        drawn = self._drawing()
        if drawn == self._drawn:
            return
        self._drawn = drawn
        stamp_ns = (pipeline.last_stamp_ns if pipeline.last_state is not None
                    else self.get_clock().now().nanoseconds)
        try:
            data = grasp_marker_bytes(pipeline.gripper, pipeline.last_state, stamp_ns,
                                      pipeline.frame_id, self.config.marker_style)
        except ValueError as error:     # a non-finite marker: never published, never fatal
            self._log('markers', f'grasp_markers not published: {error}')
            return
        self.marker_pub.publish(data)

    # -- input ------------------------------------------------------------------------------
    def _on_serialized_joint_state(self, data: bytes) -> None:
        try:
            msg = cdr.decode_joint_state(data)
        except cdr.CdrError as error:
            self._log('undecodable', truncate(f'dropped a joint_states message: {error}'))
            return
        self._on_joint_state(msg)

    def _on_joint_state(self, msg) -> None:
        """Solve and publish one input (a decoded JointState: :func:`cdr.decode_joint_state`)."""
        result = self.pipeline.handle(msg)
        state = result.state
        if state is not None and self._sources.add(state.theta_r, state.theta_l) and (
                not self._sources_warned):
            self._sources_warned = True         # a second publisher: say so at once
            self._log('publishers', self._sources.warning(self._now()))
            self._status_soon()
        pose, disp, energy = result.outputs
        if pose is not None:
            self.pose_pub.publish(pose)
            child = self.config.tf_child
            if child is not None:      # a valid grasp: the object in the TF tree
                sec, nanosec = divmod(result.stamp_ns, 1_000_000_000)
                self.tf_pub.publish(hot_path.transform(self.pipeline.frame_id, child, sec,
                                                       nanosec, state.x, state.y,
                                                       state.theta_obj))
        if disp is not None:
            self.disp_pub.publish(disp)
        if energy is not None:
            self.energy_pub.publish(energy)
        if result.effort is not None:
            self.effort_pub.publish(result.effort)
        if result.grasp is not None:        # the whole grasp, one stamped message
            self.grasp_pub.publish(result.grasp)
        if result.restarted:
            self._log('restart', 'input stamp went backwards (bag restarted?): tracking restarts')
        if result.new_episode:
            if result.case.problem:
                self._log(result.case, f'{result.case.value}: {result.reason}')
            elif result.case is InputCase.OK and self._last_log:
                self._log('recovered', 'solving again', warn=False)
            self._status_soon()
        elif result.restarted:
            self._status_soon()

    def _status_soon(self) -> None:
        if time.monotonic() - self._last_status >= STATUS_MIN_INTERVAL:
            self.publish_status()
        else:
            self._status_pending = True     # flapping input: _flush_status reports it shortly

    def _flush_status(self) -> None:
        if self._status_pending:
            self.publish_status()

    def _log(self, key, text: str, warn: bool = True) -> None:
        now = time.monotonic()
        if now - self._last_log.get(key, -float('inf')) < LOG_THROTTLE:
            return
        self._last_log[key] = now
        if warn:
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)

    def publish_status(self) -> None:
        """Publish solver_status: the input case, the counters, the model's signature, sources."""
        self._status_pending = False
        self._last_status = time.monotonic()
        now = self._now()
        sources = self._sources
        self._sources_warned = sources.active(now)
        extra = [(SWITCHES_KEY, sources.switches)]
        self.status_pub.publish(solver_status_message(
            self.pipeline, self._status_name, self.config.hardware_id,
            self.get_clock().now().nanoseconds, extra, sources.warning(now)))


def main(args=None) -> None:
    run_node(SolverNode, args)


if __name__ == '__main__':
    main()
