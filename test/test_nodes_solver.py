# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
solver_node against the core.

The swing sequence published at its own rate, every output checked.
"""
import math

from geometry_msgs.msg import PoseStamped
import pytest
from sensor_msgs.msg import JointState
from softfinger_ros.core.frames import yaw_from_quaternion
from softfinger_ros.core.gripper import GraspStatus, QuasiStaticSolver
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.core.swing import swing_sequence
from softfinger_ros.logic.message_conversion import ns_to_stamp, stamp_to_ns
from softfinger_ros.nodes.solver_node import SolverNode
from std_msgs.msg import Float64


RATE = 100.0


def joint_state(stamp_ns, theta_r, theta_l, names=('right_finger_joint', 'left_finger_joint')):
    msg = JointState()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.name = list(names)
    msg.position = [float(theta_r), float(theta_l)]
    return msg


class Recorder:
    """Subscribes to solver_node's outputs (default QoS: reliable, depth 10)."""

    def __init__(self, node):
        self.poses, self.disps, self.energies = [], [], []
        self.subs = [
            node.create_subscription(PoseStamped, 'object_pose', self.poses.append, 10),
            node.create_subscription(JointState, 'fingertip_displacements', self.disps.append, 10),
            node.create_subscription(Float64, 'potential_energy', self.energies.append, 10),
        ]


def test_swing_sequence_matches_core(ros):
    seq = swing_sequence(rate_hz=RATE)
    solver = ros.add(SolverNode(context=ros.context))
    driver = ros.node('driver')
    pub = driver.create_publisher(JointState, 'joint_states', 10)   # default QoS: reliable, 10
    rec = Recorder(driver)
    ros.wait_matched(pub, *rec.subs, solver.pose_pub, solver.disp_pub, solver.energy_pub,
                     *solver.subscriptions)

    base_ns = 1_700_000_000_000_000_000
    stamps = [base_ns + int(round(t * 1e9)) for t in seq.t]
    sent = [0]

    def tick():
        if sent[0] < len(seq):
            i = sent[0]
            pub.publish(joint_state(stamps[i], seq.theta_r[i], seq.theta_l[i]))
            sent[0] += 1

    driver.create_timer(1.0 / RATE, tick)
    n = len(seq)
    assert ros.spin_until(lambda: len(rec.disps) >= n and len(rec.energies) >= n,
                          timeout=n / RATE + 20.0), (len(rec.disps), len(rec.energies))

    core = QuasiStaticSolver(paper_gripper())
    expected = [core.solve(float(r), float(l)) for r, l in zip(seq.theta_r, seq.theta_l)]
    n_pose = sum(s.status is GraspStatus.OK for s in expected)
    assert ros.spin_until(lambda: len(rec.poses) >= n_pose, timeout=5.0)
    # the swing has both open fingers (phase 0) and a valid grasp elsewhere
    assert {s.status for s in expected} == {GraspStatus.OK, GraspStatus.NO_CONTACT}
    assert len(rec.disps) == n and len(rec.energies) == n and len(rec.poses) == n_pose
    assert solver.pipeline.counters['inputs received'] == n

    poses = iter(rec.poses)
    for i, (state, disp, energy) in enumerate(zip(expected, rec.disps, rec.energies)):
        assert stamp_to_ns(disp.header.stamp) == stamps[i]
        assert disp.header.frame_id == 'gripper_base'
        assert list(disp.name) == ['right_fingertip', 'left_fingertip']
        assert list(disp.position) == pytest.approx([state.d_r, state.d_l], rel=1e-12, abs=1e-15)
        assert list(disp.effort) == pytest.approx(
            [state.force_r, state.force_l], rel=1e-12, abs=1e-15)
        assert energy.data == pytest.approx(state.energy, rel=1e-12, abs=1e-18)
        if state.status is GraspStatus.NO_CONTACT:
            assert list(disp.position) == [0.0, 0.0] and energy.data == 0.0
            continue
        pose = next(poses)
        assert stamp_to_ns(pose.header.stamp) == stamps[i]
        assert pose.header.frame_id == 'gripper_base'
        p, q = pose.pose.position, pose.pose.orientation
        assert (p.x, p.y, p.z) == pytest.approx((state.x, state.y, 0.0), rel=1e-12, abs=1e-15)
        assert yaw_from_quaternion(q.x, q.y, q.z, q.w) == pytest.approx(state.theta_obj, abs=1e-14)
        assert math.hypot(math.hypot(q.x, q.y), math.hypot(q.z, q.w)) == pytest.approx(1.0)


def test_whole_robot_joint_states_sign_and_offset(ros):
    """Other joints are ignored; a mirrored, offset driver joint maps to the same model angle."""
    from rclpy.parameter import Parameter
    solver = ros.add(SolverNode(context=ros.context, parameter_overrides=[
        Parameter('left_joint', value='gripper_mimic_joint'),
        Parameter('left_sign', value=-1),
        Parameter('left_offset', value=0.3),
        Parameter('frame_id', value='my_gripper_base'),
    ]))
    driver = ros.node('driver')
    pub = driver.create_publisher(JointState, 'joint_states', 10)
    rec = Recorder(driver)
    ros.wait_matched(pub, *rec.subs, solver.pose_pub, *solver.subscriptions)
    theta_r, theta_l = math.radians(10.0), math.radians(6.0)
    msg = JointState()
    msg.header.stamp = ns_to_stamp(5_000_000_123)
    msg.name = ['arm_joint_1', 'right_finger_joint', 'arm_joint_2', 'gripper_mimic_joint']
    msg.position = [1.0, theta_r, -2.0, 0.3 - theta_l]    # left = -1 * (p - 0.3)
    pub.publish(msg)
    assert ros.spin_until(lambda: rec.poses and rec.disps and rec.energies)
    state = QuasiStaticSolver(paper_gripper()).solve(theta_r, theta_l)
    assert state.status is GraspStatus.OK
    pose = rec.poses[0]
    assert pose.header.frame_id == 'my_gripper_base'
    assert stamp_to_ns(pose.header.stamp) == 5_000_000_123
    assert (pose.pose.position.x, pose.pose.position.y) == pytest.approx(
        (state.x, state.y), rel=1e-9)
    assert list(rec.disps[0].position) == pytest.approx([state.d_r, state.d_l], rel=1e-9)


def test_best_effort_sensor_data_publisher_is_heard(ros):
    """joint_states QoS matches a sensor-data (best effort) driver as well as a reliable one."""
    from rclpy.qos import qos_profile_sensor_data
    solver = ros.add(SolverNode(context=ros.context))
    driver = ros.node('driver')
    pub = driver.create_publisher(JointState, 'joint_states', qos_profile_sensor_data)
    rec = Recorder(driver)
    ros.wait_matched(pub, *rec.subs, solver.pose_pub, *solver.subscriptions)
    stamps = []
    # best effort may drop the very first samples while the match settles: publish until heard
    assert ros.spin_until(lambda: rec.poses or (stamps.append(len(stamps) + 1) or
                                                pub.publish(joint_state(stamps[-1], R10, R10))),
                          timeout=10.0)
    assert stamp_to_ns(rec.poses[0].header.stamp) in stamps


R10 = math.radians(10.0)


def test_namespace_and_remapping(ros):
    from softfinger_ros.nodes.stability_node import StabilityNode
    solver = ros.add(SolverNode(context=ros.context, namespace='/gripper', cli_args=[
        '--ros-args', '-r', 'joint_states:=/robot/joint_states']))
    stability = ros.add(StabilityNode(context=ros.context, namespace='/gripper'))
    assert {s.topic_name for s in solver.subscriptions} == {'/robot/joint_states'}
    assert solver.pose_pub.topic_name == '/gripper/object_pose'
    assert solver.disp_pub.topic_name == '/gripper/fingertip_displacements'
    assert solver.energy_pub.topic_name == '/gripper/potential_energy'
    assert solver.status_pub.topic_name == '/gripper/solver_status'
    assert solver.grasp_pub.topic_name == '/gripper/grasp_state'
    assert solver.model_pub.topic_name == '/gripper/gripper_model'
    assert {s.topic_name for s in stability.subscriptions} == {
        '/gripper/grasp_state', '/gripper/gripper_model', '/gripper/solver_status',
        '/gripper/joint_states'}
    assert stability.diag_pub.topic_name == '/diagnostics'           # REP-107: absolute


def test_solver_status_is_the_solvers_own_and_the_model_a_latched_message(ros):
    """Through DDS: no ``model <parameter>`` text on solver_status; GripperModel is latched."""
    from diagnostic_msgs.msg import DiagnosticArray
    from softfinger_msgs.msg import GripperModel
    from softfinger_ros import contract
    from softfinger_ros.logic import parameter_specs
    from softfinger_ros.nodes.rclpy_qos import rclpy_qos
    from test_bag_live import BIN, Proc

    node = Proc(BIN / 'solver_node', '--ros-args', '-r', '__ns:=/typed', '-p',
                'young_modulus:=512000.0', '-p', 'right_sign:=-1', '-p', 'left_offset:=0.25')
    try:
        probe = ros.node('probe')
        statuses, models = [], []
        probe.create_subscription(DiagnosticArray, '/typed/solver_status', statuses.append,
                                  rclpy_qos(contract.SOLVER_STATUS_QOS))
        assert ros.spin_until(lambda: statuses, 60.0)
        # subscribed after the solver published it: the latched model arrives all the same
        assert ros.spin_until(lambda: probe.get_publishers_info_by_topic(
            '/typed/gripper_model'), 30.0)
        probe.create_subscription(GripperModel, '/typed/gripper_model', models.append,
                                  rclpy_qos(contract.GRIPPER_MODEL_QOS))
        assert ros.spin_until(lambda: models, 30.0)
        keys = [kv.key for kv in statuses[-1].status[0].values]
        assert 'inputs received' in keys and 'last input case' in keys
        assert not [k for k in keys if k.startswith('model ')], keys
        [info] = probe.get_publishers_info_by_topic('/typed/gripper_model')
        assert info.qos_profile.durability.name == 'TRANSIENT_LOCAL'
        assert info.qos_profile.reliability.name == 'RELIABLE'
        model = models[-1]
        assert model.solver_node == '/typed/solver_node'
        assert (model.young_modulus, model.right_sign, model.left_offset) == (512000.0, -1, 0.25)
        defaults = {spec.name: spec.default for spec in parameter_specs.FOLLOWED_PARAMETERS}
        defaults.update(young_modulus=512000.0, right_sign=-1, left_offset=0.25)
        assert parameter_specs.followed_from_model(model) == defaults
    finally:
        assert node.stop() == 0
