# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
solver_node's object on /tf, as RViz, Foxglove and tf2 see it.

The console script in a namespace, fed over DDS; a probe reads /tf, grasp_markers and object_pose:
one transform ``frame_id`` -> ``object_frame_id`` per valid grasp, stamped with the input, equal
to object_pose and to the core's solution, and agreeing with the markers of the same stamp (the
object's cube sits at minus ``object_offset`` in the object's frame, turned as it). The topic is
tf2's: ``/tf`` (global in a namespace), tf2_msgs/msg/TFMessage with the real package's type
hash, reliable and volatile. ``publish_tf`` and ``object_frame_id`` through the parameter service.
"""
from dataclasses import replace
import math
import os
from pathlib import Path

from conftest import ConsoleScript, PROCESS_TIMEOUT
from geometry_msgs.msg import PoseStamped
import pytest
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from softfinger_ros.core.gripper import GraspStatus, QuasiStaticSolver
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.logic import hot_path
from softfinger_ros.logic.message_conversion import stamp_to_ns
from test_nodes_markers import joint_state
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray


YAML = Path(__file__).resolve().parents[1] / 'config' / 'softfinger.yaml'
# tf2_msgs/msg/TFMessage of ROS 2 Jazzy (geometry2's tf2_msgs): the hash rmw and Foxglove match
TF_TYPE_HASH = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'
OFFSET = (0.004, -0.002)     # object_offset [m]: the object point is not the cube's centre
CHILD = 'held_object'
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)          # tf2's TransformListener
LATCHED = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
D = math.radians
# (theta_r, theta_l): open, closing, turning both ways, a squeeze out of the validity domain
ANGLES = [(D(-2), D(-2)), (D(8), D(8)), (D(12), D(6)), (D(18), D(-2)), (D(-4), D(20)),
          (D(45), D(45)), (D(10), D(10)), (D(-3), D(-3)), (D(9), D(9))]


def _gripper():
    paper = paper_gripper()
    return replace(paper, object_offset=(0.5 * paper.object_width + OFFSET[0], OFFSET[1]))


def _yaw(q):
    return 2.0 * math.atan2(q.z, q.w)


def _in_object_frame(transform, point):
    """Return ``point`` (x, y) of the parent frame in the transform's child frame."""
    yaw = _yaw(transform.rotation)
    dx, dy = point[0] - transform.translation.x, point[1] - transform.translation.y
    return (math.cos(yaw) * dx + math.sin(yaw) * dy, -math.sin(yaw) * dx + math.cos(yaw) * dy)


def test_transform_bytes_are_the_message_rclpy_serializes():
    state = QuasiStaticSolver(paper_gripper()).solve(D(12), D(6))
    for frames in (('gripper_base', 'object'), ('a', 'b'), ('', 'x' * 7), ('x' * 5, 'y' * 3)):
        (t,) = deserialize_message(hot_path.transform(*frames, 1234, 567_890_123, state.x,
                                                      state.y, state.theta_obj),
                                   TFMessage).transforms
        assert (t.header.stamp.sec, t.header.stamp.nanosec) == (1234, 567_890_123)
        assert (t.header.frame_id, t.child_frame_id) == frames
        assert (t.transform.translation.x, t.transform.translation.y) == (state.x, state.y)
        assert _yaw(t.transform.rotation) == pytest.approx(state.theta_obj, abs=1e-15)


class Solver(ConsoleScript):
    """solver_node as a console script in a namespace of its own."""

    def __init__(self, tmp_path):
        self.ns = f'/tf_{os.getpid()}'
        super().__init__(tmp_path / 'solver_node.log', 'solver_node', '--ros-args',
                         '--params-file', YAML, '-r', f'__ns:={self.ns}',
                         '-p', f'object_offset:=[{OFFSET[0]}, {OFFSET[1]}]',
                         '-p', f'object_frame_id:={CHILD}')


def test_tf_agrees_with_object_pose_markers_and_the_core(ros, tmp_path):
    solver = Solver(tmp_path)
    try:
        probe = ros.node('tf_probe')
        tfs, markers, poses = [], [], []
        subs = [probe.create_subscription(TFMessage, '/tf', tfs.append, TF_QOS),
                probe.create_subscription(MarkerArray, f'{solver.ns}/grasp_markers',
                                          markers.append, LATCHED),
                probe.create_subscription(PoseStamped, f'{solver.ns}/object_pose', poses.append,
                                          100)]
        pub = probe.create_publisher(JointState, f'{solver.ns}/joint_states', 10)

        def tf_publishers():
            return [i for i in probe.get_publishers_info_by_topic('/tf')
                    if i.node_namespace == solver.ns]
        assert ros.spin_until(lambda: solver.popen.poll() is not None or (
            tf_publishers() and pub.get_subscription_count() and markers), PROCESS_TIMEOUT), (
            solver.log.read_text()[-2000:])
        (info,) = tf_publishers()
        assert (info.node_name, info.topic_type) == ('solver_node', 'tf2_msgs/msg/TFMessage')
        assert f'RIHS0{info.topic_type_hash.version}_{info.topic_type_hash.value.hex()}' == (
            TF_TYPE_HASH)
        assert info.qos_profile.reliability == ReliabilityPolicy.RELIABLE
        assert info.qos_profile.durability == DurabilityPolicy.VOLATILE
        ros.wait_matched(pub, *subs, timeout=PROCESS_TIMEOUT)

        core = QuasiStaticSolver(_gripper())
        expected = {}
        for k, angles in enumerate(ANGLES):
            stamp = 5_000_000_000 + k * 100_000_000
            expected[stamp] = core.solve(*angles)
            pub.publish(joint_state(stamp, *angles))
            assert ros.spin_until(lambda: any(
                stamp_to_ns(m.markers[0].header.stamp) == stamp for m in markers), 60.0), k
        valid = [s for s, state in expected.items() if state.status is GraspStatus.OK]
        assert 0 < len(valid) < len(expected) - 2      # no contact and out of domain too
        assert ros.spin_until(lambda: len(tfs) >= len(valid) and len(poses) >= len(valid), 30.0)

        transforms = [t for msg in tfs for t in msg.transforms]
        assert [stamp_to_ns(t.header.stamp) for t in transforms] == valid      # one per grasp
        by_stamp = {stamp_to_ns(p.header.stamp): p.pose for p in poses}
        for t in transforms:
            stamp = stamp_to_ns(t.header.stamp)
            state, pose, tr = expected[stamp], by_stamp[stamp], t.transform
            assert (t.header.frame_id, t.child_frame_id) == ('gripper_base', CHILD)
            assert (tr.translation.x, tr.translation.y, tr.translation.z) == (
                pose.position.x, pose.position.y, pose.position.z)
            assert tr.rotation == pose.orientation
            assert (tr.translation.x, tr.translation.y) == pytest.approx((state.x, state.y),
                                                                         abs=1e-9)
            assert _yaw(tr.rotation) == pytest.approx(state.theta_obj, abs=1e-9)
            # the markers of the same stamp: the cube at -object_offset in the object's frame
            (array,) = [m for m in markers if stamp_to_ns(m.markers[0].header.stamp) == stamp]
            cube = {(m.ns, m.id): m for m in array.markers}['object', 0]
            assert cube.header.frame_id == t.header.frame_id
            centre = (cube.pose.position.x, cube.pose.position.y)
            assert _in_object_frame(tr, centre) == pytest.approx((-OFFSET[0], -OFFSET[1]),
                                                                 abs=1e-12)
            assert _yaw(cube.pose.orientation) == pytest.approx(_yaw(tr.rotation), abs=1e-12)

        # publish_tf off: object_pose goes on, /tf does not; the child frame is checked
        client = AsyncParameterClient(probe, f'{solver.ns}/solver_node')
        assert client.wait_for_services(timeout_sec=60.0)

        def set_one(name, value):
            future = client.set_parameters([Parameter(name, value=value)])
            assert ros.spin_until(future.done, 30.0)
            return future.result().results[0]
        for bad in ('', 'gripper_base'):
            refused = set_one('object_frame_id', bad)
            assert not refused.successful and 'object_frame_id' in refused.reason, refused
        assert set_one('publish_tf', False).successful
        count = len(tfs)
        quiet, loud = 9_000_000_000, 9_100_000_000
        pub.publish(joint_state(quiet, D(9.5), D(9.5)))
        assert ros.spin_until(lambda: any(stamp_to_ns(p.header.stamp) == quiet for p in poses))
        assert set_one('publish_tf', True).successful
        assert set_one('object_frame_id', 'object').successful
        pub.publish(joint_state(loud, D(10), D(10)))
        assert ros.spin_until(lambda: len(tfs) > count, 30.0)
        # reliable, in order: a transform of the quiet input would have come first
        (t,) = [t for msg in tfs[count:] for t in msg.transforms]
        assert (stamp_to_ns(t.header.stamp), t.child_frame_id) == (loud, 'object')
    finally:
        code, text = solver.stop()
    assert code == 0 and 'Traceback' not in text, text[-3000:]
