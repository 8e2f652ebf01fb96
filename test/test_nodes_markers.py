# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
solver_node's grasp_markers.

DELETEALL before any input, the latest state drawn on the timer, the marker_rate / object_height
parameters, and the same bytes as the offline process.
"""
import math

from conftest import NodeCounts, timers_calling
import pytest
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from softfinger_ros.core.grasp_markers import MarkerStyle
from softfinger_ros.core.gripper import QuasiStaticSolver
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.logic.message_conversion import grasp_marker_bytes, ns_to_stamp
from softfinger_ros.nodes.solver_node import SolverNode
from visualization_msgs.msg import Marker, MarkerArray


R = math.radians
LATCHED = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def joint_state(stamp_ns, theta_r, theta_l):
    msg = JointState()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.name = ['right_finger_joint', 'left_finger_joint']
    msg.position = [float(theta_r), float(theta_l)]
    return msg


def setup(ros, **overrides):
    solver = ros.add(SolverNode(context=ros.context, parameter_overrides=[
        Parameter(k, value=v) for k, v in overrides.items()]))
    driver = ros.node('driver')
    pub = driver.create_publisher(JointState, 'joint_states', 10)
    got = []
    sub = driver.create_subscription(MarkerArray, 'grasp_markers', got.append, LATCHED)
    ros.wait_matched(pub, sub, solver.marker_pub, *solver.subscriptions)
    return solver, pub, got


def marker_counts(solver):
    return NodeCounts(solver, solver.publish_markers, solver.marker_pub)


def test_markers_of_the_latest_state_equal_the_offline_bytes(ros):
    solver, pub, got = setup(ros, object_height=0.04)
    counts = marker_counts(solver)
    # the first message, before any input, clears whatever a viewer still shows
    assert ros.spin_until(lambda: got)
    assert [m.action for m in got[0].markers] == [Marker.DELETEALL]
    core = QuasiStaticSolver(paper_gripper())
    stamps = [7_000_000_000 + k * 10_000_000 for k in range(10)]
    for k, stamp in enumerate(stamps):
        angle = R(4.0 + k)
        expected = core.solve(angle, angle)
        pub.publish(joint_state(stamp, angle, angle))
    assert ros.spin_until(lambda: solver.pipeline.counters['inputs received'] == 10)
    assert ros.spin_until(lambda: got[-1].markers[0].header.stamp.nanosec == stamps[-1] % 10**9)
    latest = got[-1]
    assert latest == deserialize_message(grasp_marker_bytes(
        paper_gripper(), expected, stamps[-1], 'gripper_base', MarkerStyle(object_height=0.04)),
        MarkerArray)
    cube = {(m.ns, m.id): m for m in latest.markers}['object', 0]
    assert (cube.scale.x, cube.scale.y) == (paper_gripper().object_width, 0.04)
    assert (cube.pose.position.x, cube.pose.position.y) == pytest.approx((expected.x, expected.y),
                                                                         abs=1e-15)
    # nothing new: three more ticks of the timer publish nothing more ...
    published, ticks = len(counts.published), counts.ticks
    assert ros.spin_until(lambda: counts.ticks >= ticks + 3)
    assert len(counts.published) == published
    # ... and the next array the viewer gets is that of the next input
    count = len(got)
    pub.publish(joint_state(stamps[-1] + 10_000_000, R(14.5), R(14.5)))
    assert ros.spin_until(lambda: len(got) > count)
    assert got[count].markers[0].header.stamp.nanosec == (stamps[-1] + 10_000_000) % 10**9
    assert len(got) == count + 1 and len(counts.published) == published + 1


def test_marker_rate_zero_is_off_and_a_range_guards_it(ros):
    solver, pub, got = setup(ros)
    d = solver.describe_parameter('marker_rate')
    assert d.floating_point_range[0].from_value == 0.0 and '[Hz]' in d.description
    assert solver.get_parameter('marker_rate').value == 30.0
    assert not solver.set_parameters([Parameter('marker_rate', value=-1.0)])[0].successful
    assert not solver.set_parameters([Parameter('object_depth', value=0.0)])[0].successful
    (timer,) = timers_calling(solver, solver.publish_markers)
    counts = marker_counts(solver)
    assert ros.spin_until(lambda: got and counts.ticks >= 1)
    assert solver.set_parameters([Parameter('marker_rate', value=0.0)])[0].successful
    assert timer.is_canceled()          # off: the timer that draws is stopped
    count, published = len(got), len(counts.published)
    pub.publish(joint_state(1, R(8), R(8)))
    assert ros.spin_until(lambda: solver.pipeline.counters['inputs received'] == 1)
    assert len(counts.published) == published       # nor does an input draw
    # on again, with another height: the first array after the switch is the latest state's
    assert solver.set_parameters([Parameter('marker_rate', value=50.0),
                                  Parameter('object_height', value=0.061)])[0].successful
    assert timer in solver.timers       # the same timer, its period set
    assert not timer.is_canceled() and timer.timer_period_ns == 20_000_000
    assert ros.spin_until(lambda: len(got) > count)
    cube = {(m.ns, m.id): m for m in got[count].markers}['object', 0]
    assert len(got[count].markers) == 7 and got[count].markers[0].header.stamp.nanosec == 1
    assert cube.scale.y == 0.061 and len(counts.published) == published + 1
