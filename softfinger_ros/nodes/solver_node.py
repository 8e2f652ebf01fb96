"""solver_node: finger JointState in; object pose, fingertip displacements and energy out.

    ros2 run softfinger_ros solver_node --ros-args --params-file config/softfinger.yaml \
        -r joint_states:=/my_gripper/joint_states

Subscribes ``joint_states`` (best effort, so it matches reliable and sensor-data publishers).
Publishes (reliable, depth 10, every output stamped with the input's header.stamp):
``object_pose`` (geometry_msgs/PoseStamped), ``fingertip_displacements`` (sensor_msgs/JointState:
position = d [m], effort = normal force [N]), ``potential_energy`` (std_msgs/Float64 [J]) and
``solver_status`` (diagnostic_msgs/DiagnosticArray, reliable + transient local: last input case,
counters, model signature; at once when the case changes, otherwise every ``status_period``).
All the work is done by :class:`~softfinger_ros.nodes.pipeline.SolverPipeline`.
"""
from __future__ import annotations

import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from . import parameters
from .pipeline import InputCase, SolverPipeline
from .tasks import solver_status_message

OUTPUT_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
STATUS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
LOG_THROTTLE = 1.0  # [s] at most one log line per case and second, even if episodes flap
STATUS_MIN_INTERVAL = 0.05  # [s] case changes are reported at once, but at most at 20 Hz


def _model(values) -> tuple:
    """(gripper, mapping, frame_id) for the parameter values; ValueError with a reason."""
    gripper, mapping = parameters.model_from_values(values)
    if not values["frame_id"]:
        raise ValueError("frame_id must not be empty")
    return gripper, mapping, values["frame_id"]


def input_qos(depth: int) -> QoSProfile:
    """Best effort: matches both reliable (joint_state_broadcaster) and best-effort publishers."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)


class SolverNode(Node):
    def __init__(self, node_name: str = "solver_node", **kwargs):
        super().__init__(node_name, **kwargs)
        parameters.declare(self, parameters.SOLVER)
        values = parameters.values(self, parameters.SOLVER)
        self.pipeline = SolverPipeline(*_model(values))   # a bad YAML fails loudly here
        self._hardware_id = values["hardware_id"]
        self._status_name = f"{self.get_name()}: solver"
        self._last_log: dict[object, float] = {}
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.pose_pub = self.create_publisher(PoseStamped, "object_pose", OUTPUT_QOS)
        self.disp_pub = self.create_publisher(JointState, "fingertip_displacements", OUTPUT_QOS)
        self.energy_pub = self.create_publisher(Float64, "potential_energy", OUTPUT_QOS)
        self.status_pub = self.create_publisher(DiagnosticArray, "solver_status", STATUS_QOS)
        self.create_subscription(JointState, "joint_states", self._on_joint_state,
                                 input_qos(values["input_queue_depth"]))
        self._status_timer = self.create_timer(values["status_period"], self.publish_status)
        self._status_pending = False
        self._last_status = -float("inf")
        self.create_timer(STATUS_MIN_INTERVAL, self._flush_status)
        self.publish_status()

    # -- parameters -------------------------------------------------------------------------
    def _on_set_parameters(self, changes) -> SetParametersResult:
        values = parameters.merged(self, parameters.SOLVER, changes)
        try:
            gripper, mapping, frame_id = _model(values)
        except (ValueError, TypeError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        # single-threaded executor: no input is handled between this swap and the next message
        if (gripper, mapping) != (self.pipeline.gripper, self.pipeline.mapping):
            self.pipeline.reconfigure(gripper, mapping, frame_id)
            self.get_logger().info("parameters changed: model reloaded, tracking restarts")
        else:    # frame_id, hardware_id, status_period: the tracked minimum stays
            self.pipeline.frame_id = frame_id
        self._hardware_id = values["hardware_id"]
        if any(p.name == "status_period" for p in changes):
            self._status_timer.cancel()
            self.destroy_timer(self._status_timer)
            self._status_timer = self.create_timer(values["status_period"], self.publish_status)
        return SetParametersResult(successful=True)

    # -- input ------------------------------------------------------------------------------
    def _on_joint_state(self, msg: JointState) -> None:
        result = self.pipeline.handle(msg)
        pose, disp, energy = result.outputs
        if pose is not None:
            self.pose_pub.publish(pose)
        if disp is not None:
            self.disp_pub.publish(disp)
        if energy is not None:
            self.energy_pub.publish(energy)
        if result.restarted:
            self._log("restart", "input stamp went backwards (bag restarted?): tracking restarts")
        if result.new_episode:
            if result.case.problem:
                self._log(result.case, f"{result.case.value}: {result.reason}")
            elif result.case is InputCase.OK and self._last_log:
                self._log("recovered", "solving again", warn=False)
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
        if now - self._last_log.get(key, -float("inf")) < LOG_THROTTLE:
            return
        self._last_log[key] = now
        if warn:
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)

    def publish_status(self) -> None:
        self._status_pending = False
        self._last_status = time.monotonic()
        self.status_pub.publish(solver_status_message(
            self.pipeline, self._status_name, self._hardware_id,
            self.get_clock().now().nanoseconds))


def spin(node: Node, executor_name: str = "events") -> None:
    """Spin ``node`` until shutdown (SIGINT) with the chosen executor."""
    if executor_name == "events":
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor(context=node.context)
    else:
        executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        if executor_name == "events":
            # EventsExecutor.spin() of rclpy 7.1 does not return when the context shuts down
            while node.context.ok():
                executor.spin_once(timeout_sec=0.1)
        else:
            executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=node.context)


def executor_from_args(argv) -> str:
    """``--executor events|single`` among the non-ROS arguments.

    Default ``events`` (rclpy.experimental.EventsExecutor): bench/bench_nodes.py measured it
    lossless at 1 kHz with a latency close to a trivial relay, where SingleThreadedExecutor
    falls behind and drops input (docs/benchmarks.md, bench_nodes.py).
    """
    args = rclpy.utilities.remove_ros_args(argv)
    if "--executor" in args:
        i = args.index("--executor")
        if i + 1 < len(args) and args[i + 1] in ("single", "events"):
            return args[i + 1]
        raise SystemExit("--executor must be 'single' or 'events'")
    return "events"


def run_node(node_class, args=None) -> None:
    """Console-script body: init rclpy, build ``node_class()``, spin until shutdown or SIGINT."""
    argv = sys.argv if args is None else args
    executor_name = executor_from_args(argv)
    rclpy.init(args=argv)
    try:
        node = node_class()
    except Exception:
        rclpy.try_shutdown()
        raise
    spin(node, executor_name)


def main(args=None) -> None:
    run_node(SolverNode, args)


if __name__ == "__main__":
    main()
