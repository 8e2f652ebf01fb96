"""solver_node: finger JointState in; object pose, fingertip displacements and energy out.

    ros2 run softfinger_ros solver_node --ros-args --params-file config/softfinger.yaml \
        -r joint_states:=/my_gripper/joint_states

Subscribes ``joint_states`` (best effort, so it matches reliable and sensor-data publishers).
Publishes (reliable, depth 10, every output stamped with the input's header.stamp):
``object_pose`` (geometry_msgs/PoseStamped), ``fingertip_displacements`` (sensor_msgs/JointState:
position = d [m], effort = normal force [N]), ``potential_energy`` (std_msgs/Float64 [J]) and
``solver_status`` (diagnostic_msgs/DiagnosticArray, reliable + transient local: last input case,
counters, model signature; at once when the case changes, otherwise every ``status_period``) and
``grasp_markers`` (visualization_msgs/MarkerArray, reliable + transient local, depth 1: the
latest solved state drawn by :mod:`softfinger_ros.grasp_markers`, on a ``marker_rate`` timer and
only when the state changed, so the per-input path does no drawing).
All the work is done by :class:`~softfinger_ros.nodes.pipeline.SolverPipeline`.

I/O (``--io serialized|messages``, default ``serialized``): on ``serialized`` the node takes the
CDR bytes of ``joint_states`` (a raw subscription), decodes them with :mod:`softfinger_ros.cdr`
and publishes the three outputs as CDR bytes
(:class:`~softfinger_ros.nodes.pipeline.SerializedPipeline`), which costs a fraction of rclpy's
message conversion; ``messages`` uses rclpy message objects. Both
run the same ``SolverPipeline.handle`` and publish byte-identical outputs (tested). A message that
does not decode is dropped with a (throttled) warning, as the middleware drops it silently on
``messages``.
"""
from __future__ import annotations

import argparse
import contextlib
import os
import re
import signal
import sys
import tempfile
import time
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy._rclpy_pybind11 import RCLError
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from visualization_msgs.msg import MarkerArray

from .. import cdr
from ..bag.live import rclpy_qos
from ..bag.qos import SOLVER_STATUS
from . import parameters
from .messages import grasp_marker_bytes
from .pipeline import InputCase, SerializedPipeline, SolverPipeline, bounded
from .tasks import solver_status_message

OUTPUT_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
STATUS_QOS = rclpy_qos(SOLVER_STATUS)     # depth 1, latched; shared with the bags process writes
MARKER_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
LOG_THROTTLE = 1.0  # [s] at most one log line per case and second, even if episodes flap
STATUS_MIN_INTERVAL = 0.05  # [s] case changes are reported at once, but at most at 20 Hz
IO_MODES = ("serialized", "messages")   # --io; the first is the default


def check_io(io: str) -> None:
    """ValueError unless ``io`` is one of IO_MODES (run_node's ``--io``, given to every node)."""
    if io not in IO_MODES:
        raise ValueError(f"io must be one of {IO_MODES}, got {io!r}")


def node_label(node: Node) -> str:
    """The node's fully qualified name without the leading slash, the first part of its status
    names: ``solver_node`` in the root namespace, ``gripper/solver_node`` in ``/gripper``, so the
    statuses of several grippers differ."""
    return node.get_fully_qualified_name().lstrip("/")


def input_qos(depth: int) -> QoSProfile:
    """Best effort: matches both reliable (joint_state_broadcaster) and best-effort publishers."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)


class SolverNode(Node):
    def __init__(self, node_name: str = "solver_node", *, io: str = "serialized", **kwargs):
        super().__init__(node_name, **kwargs)
        check_io(io)
        parameters.declare(self, parameters.SOLVER)
        values = parameters.values(self, parameters.SOLVER)
        serialized = io == "serialized"
        pipeline_class = SerializedPipeline if serialized else SolverPipeline
        self.pipeline = pipeline_class(*parameters.solver_config(values))  # bad YAML: ValueError
        self._hardware_id = values["hardware_id"]
        self._status_name = f"{node_label(self)}: solver"
        self._last_log: dict[object, float] = {}
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.pose_pub = self.create_publisher(PoseStamped, "object_pose", OUTPUT_QOS)
        self.disp_pub = self.create_publisher(JointState, "fingertip_displacements", OUTPUT_QOS)
        self.energy_pub = self.create_publisher(Float64, "potential_energy", OUTPUT_QOS)
        self.status_pub = self.create_publisher(DiagnosticArray, "solver_status", STATUS_QOS)
        self.joint_sub = self.create_subscription(
            JointState, "joint_states",
            self._on_serialized_joint_state if serialized else self._on_joint_state,
            input_qos(values["input_queue_depth"]), raw=serialized)
        self._status_timer = self.create_timer(values["status_period"], self.publish_status)
        self._status_pending = False
        self._last_status = -float("inf")
        self.create_timer(STATUS_MIN_INTERVAL, self._flush_status)
        self.marker_pub = self.create_publisher(MarkerArray, "grasp_markers", MARKER_QOS)
        self._marker_style = parameters.marker_style_from_values(values)
        self._marker_timer = None
        self._start_marker_timer(values)
        self.publish_status()
        self.get_logger().info(startup_line(
            parameters.describe_model(self.pipeline.gripper, self.pipeline.mapping),
            [self.joint_sub], [self.pose_pub, self.disp_pub, self.energy_pub, self.status_pub]))

    # -- parameters -------------------------------------------------------------------------
    def _on_set_parameters(self, changes) -> SetParametersResult:
        values = parameters.merged(self, parameters.SOLVER, changes)
        try:
            gripper, mapping, frame_id = parameters.solver_config(values)
        except (ValueError, TypeError) as error:
            return SetParametersResult(successful=False, reason=bounded(str(error)))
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
        self._marker_style = parameters.marker_style_from_values(values)
        self._drawn = None          # redraw: the frame, the model or the sizes may have changed
        if any(p.name == "marker_rate" for p in changes):
            self._start_marker_timer(values)
        return SetParametersResult(successful=True)

    # -- markers ----------------------------------------------------------------------------
    def _start_marker_timer(self, values) -> None:
        if self._marker_timer is not None:
            self._marker_timer.cancel()
            self.destroy_timer(self._marker_timer)
            self._marker_timer = None
        self._drawn = None          # (state, gripper) of the last published markers
        period_ns = parameters.marker_period_ns(values)
        if period_ns:
            self._marker_timer = self.create_timer(period_ns / 1e9, self.publish_markers)

    def publish_markers(self) -> None:
        """The latest solved state as grasp_markers, if it changed since the last ones."""
        pipeline = self.pipeline
        drawn = (pipeline.last_state, pipeline.gripper)
        if self._drawn is not None and drawn[0] is self._drawn[0] and drawn[1] is self._drawn[1]:
            return
        self._drawn = drawn
        stamp_ns = (pipeline.last_stamp_ns if pipeline.last_state is not None
                    else self.get_clock().now().nanoseconds)
        try:
            data = grasp_marker_bytes(pipeline.gripper, pipeline.last_state, stamp_ns,
                                      pipeline.frame_id, self._marker_style)
        except ValueError as error:     # a non-finite marker: never published, never fatal
            self._log("markers", f"grasp_markers not published: {error}")
            return
        self.marker_pub.publish(data)

    # -- input ------------------------------------------------------------------------------
    def _on_serialized_joint_state(self, data: bytes) -> None:
        try:
            msg = cdr.decode_joint_state(data)
        except cdr.CdrError as error:
            self._log("undecodable", bounded(f"dropped a joint_states message: {error}"))
            return
        self._on_joint_state(msg)

    def _on_joint_state(self, msg: JointState) -> None:
        """One input (a JointState, or its decoded form on serialized I/O): solve and publish."""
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


def startup_line(model: str, subscriptions, publishers) -> str:
    """The one start-up log line: the model, the joint mapping and the resolved topics."""
    return (f"{model}; subscribes {', '.join(s.topic_name for s in subscriptions)}; "
            f"publishes {', '.join(p.topic_name for p in publishers)}")


class _StopRequest:
    """SIGINT and SIGTERM only set a flag that the spin loop checks between callbacks, so no
    callback is interrupted (no KeyboardInterrupt inside rclpy, no publish on a shut-down
    context) and the node exits with status 0."""

    def __init__(self) -> None:
        self.requested = False
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._request)

    def _request(self, signum, frame) -> None:
        self.requested = True


def spin(node: Node, executor_name: str = "events", stop: _StopRequest | None = None) -> None:
    """Spin ``node`` with the chosen executor until ``stop`` is requested or the context shuts
    down, then destroy it and shut the context down."""
    if executor_name == "events":
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor(context=node.context)
    else:
        executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        # spin_once in a loop: EventsExecutor.spin() of rclpy 7.1 does not return when the
        # context shuts down, and the loop checks the stop flag every 0.1 s at most
        while node.context.ok() and not (stop is not None and stop.requested):
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=node.context)


def _argument_parser(prog: str, description: str) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=prog, description=description,
        usage=f"{prog} [-h] [--executor {{events,single}}] [--io {{serialized,messages}}] "
              "[--ros-args ...]",
        epilog="ROS arguments follow --ros-args, e.g. --ros-args --params-file "
               "config/softfinger.yaml -p frame_id:=my_base -r __ns:=/gripper")
    parser.add_argument("--executor", choices=("events", "single"), default="events",
                        help="events (default: rclpy.experimental.EventsExecutor, lossless at "
                             "1 kHz in bench/bench_nodes.py, see docs/benchmarks.md) or single "
                             "(SingleThreadedExecutor)")
    parser.add_argument("--io", choices=IO_MODES, default=IO_MODES[0],
                        help="serialized (default: CDR bytes in and out, decoded and encoded by "
                             "softfinger_ros.cdr) or messages (rclpy message objects); both "
                             "publish the same bytes")
    return parser


def arguments_from_argv(argv, prog: str = "solver_node", description: str = ""
                        ) -> argparse.Namespace:
    """``--executor events|single`` and ``--io serialized|messages`` among the non-ROS arguments;
    ``-h`` prints the usage and exits 0, an unknown argument prints it and exits 2."""
    try:
        with _rcl_stderr_held():
            args = rclpy.utilities.remove_ros_args(argv)[1:]
    except RCLError:     # bad ROS arguments: rclpy.init reports them below, in one line
        args = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    return _argument_parser(prog, description).parse_args(args)


def one_line(error: BaseException) -> str:
    """An exception as one line, without rcl's source locations (``, at /src/x.c:12``)."""
    text = re.sub(r",? at \S+\.(?:c|cpp):\d+", "", str(error))
    return " ".join(text.split()) or type(error).__name__


START_UP_ERRORS = (RCLError, ParameterException, NameValidationException, ValueError, TypeError)


@contextlib.contextmanager
def _rcl_stderr_held():
    """Hold back what rcl writes to stderr (fd 2) inside the block: passed on if the block
    succeeds, dropped if it raises (e.g. a params file rcl cannot parse), so that only our
    one-line error is printed."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        held.seek(0)
        sys.stderr.write(held.read().decode(errors="replace"))


def run_node(node_class, args=None) -> None:
    """Console-script body: parse the arguments, init rclpy, build ``node_class(io=...)``, spin
    until SIGINT or SIGTERM, exit 0. A bad params file or parameter prints one line and exits 1."""
    argv = sys.argv if args is None else list(args)
    prog = Path(argv[0]).name if argv else node_class.__name__
    description = (sys.modules[node_class.__module__].__doc__ or "").strip().splitlines()[0]
    arguments = arguments_from_argv(argv, prog, description)
    stop = _StopRequest()
    try:
        with _rcl_stderr_held():
            rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
        node = node_class(io=arguments.io)
    except START_UP_ERRORS as error:
        rclpy.try_shutdown()
        raise SystemExit(f"{prog}: error: {one_line(error)}") from None
    spin(node, arguments.executor, stop)


def main(args=None) -> None:
    run_node(SolverNode, args)


if __name__ == "__main__":
    main()
