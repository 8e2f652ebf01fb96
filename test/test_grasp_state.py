# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
softfinger_msgs/GraspState: the hand-written CDR, solver_node's grasp_state, process's output.

The bytes are checked against rclpy's own serialisation of the generated message, the values
against the model's numbers in docs/model.md (phase 1's end: 49.1 N, 2.51 N m per joint).
"""
import math
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from softfinger_msgs.msg import GraspState
from softfinger_ros.core.frames import quaternion_about_z
from softfinger_ros.core.gripper import QuasiStaticSolver
from softfinger_ros.core.joint_statics import joint_torques
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.logic.grasp_state_message import grasp_state_bytes, state_from_message
from softfinger_ros.nodes.solver_node import SolverNode
from softfinger_ros.tools.process import GRASP_STATE_TOPIC, process_bag


BAG = Path(__file__).resolve().parents[1] / 'bags' / 'swing_sequence.mcap'
R = math.radians


def _built(gripper, state, stamp_ns, frame_id):
    """Return the same message built field by field with the generated class."""
    msg = GraspState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 10**9)
    msg.header.frame_id = frame_id
    if state.in_contact:
        msg.pose.position.x, msg.pose.position.y = state.x, state.y
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = quaternion_about_z(state.theta_obj)
    else:
        p, o = msg.pose.position, msg.pose.orientation
        p.x = p.y = p.z = o.x = o.y = o.z = o.w = math.nan
    msg.d_r, msg.d_l = state.d_r, state.d_l
    msg.normal_force_r, msg.normal_force_l = state.force_r, state.force_l
    msg.torque_r, msg.torque_l = joint_torques(gripper, state)
    msg.potential_energy = state.energy
    msg.theta_r, msg.theta_l = state.theta_r, state.theta_l
    msg.theta_obj, msg.rotational_stiffness = state.theta_obj, state.rotational_stiffness
    msg.status = {'ok': GraspState.STATUS_OK, 'no_contact': GraspState.STATUS_NO_CONTACT,
                  'out_of_domain': GraspState.STATUS_OUT_OF_DOMAIN,
                  'no_minimum': GraspState.STATUS_NO_MINIMUM}[state.status.value]
    return msg


def _fields(msg):
    """Return every field of a GraspState as a flat tuple, NaN as a string (NaN != NaN)."""
    h, p, o = msg.header, msg.pose.position, msg.pose.orientation
    values = (h.stamp.sec, h.stamp.nanosec, h.frame_id, p.x, p.y, p.z, o.x, o.y, o.z, o.w,
              msg.d_r, msg.d_l, msg.normal_force_r, msg.normal_force_l, msg.torque_r,
              msg.torque_l, msg.potential_energy, msg.theta_r, msg.theta_l, msg.theta_obj,
              msg.rotational_stiffness, msg.status)
    return tuple('nan' if isinstance(v, float) and math.isnan(v) else v for v in values)


def test_hand_written_cdr_is_rclpys_for_every_status():
    gripper = paper_gripper()
    solver = QuasiStaticSolver(gripper)
    seen = set()
    for angles in ((R(-5.0), R(-5.0)), (R(8.0), R(8.0)), (R(28.0), R(-12.0)),
                   (R(20.0), R(20.0)), (0.0, R(56.0))):
        solver.reset()
        state = solver.solve(*angles)
        seen.add(state.status.value)
        for frame in ('gripper_base', 'a_longer_frame_name_1'):
            ours = grasp_state_bytes(state, joint_torques(gripper, state),
                                     1_765_000_003_999_999_999, frame)
            built = _built(gripper, state, 1_765_000_003_999_999_999, frame)
            # rclpy reads our bytes as the message, and its bytes are as long as ours
            assert _fields(deserialize_message(ours, GraspState)) == _fields(built)
            assert len(serialize_message(built)) == len(ours)
    assert seen == {'ok', 'no_contact', 'out_of_domain', 'no_minimum'}


def test_solver_node_publishes_the_grasp_with_the_inputs_stamp(ros):
    ros.add(SolverNode(context=ros.context))
    probe = ros.node('probe')
    got = []
    probe.create_subscription(GraspState, 'grasp_state', got.append, 10)
    pub = probe.create_publisher(JointState, 'joint_states', 10)
    ros.wait_matched(pub, timeout=30.0)
    assert ros.spin_until(lambda: probe.count_publishers('grasp_state') > 0, 30.0)
    msg = JointState(name=['right_finger_joint', 'left_finger_joint'],
                     position=[R(8.0), R(8.0)])
    msg.header.stamp.sec, msg.header.stamp.nanosec = 42, 123
    pub.publish(msg)
    assert ros.spin_until(lambda: got, 30.0)
    grasp = got[-1]
    assert (grasp.header.stamp.sec, grasp.header.stamp.nanosec) == (42, 123)
    assert grasp.header.frame_id == 'gripper_base' and grasp.status == GraspState.STATUS_OK
    # docs/model.md: the end of phase 1 (8 deg), 49.1 N, each joint holds 2.51 N m (closing
    # positive), the object at theta_obj = 0 with d_r = d_l
    assert grasp.normal_force_r == grasp.normal_force_l == pytest.approx(49.1, abs=0.05)
    assert grasp.torque_r == pytest.approx(2.51, abs=0.005) and grasp.torque_l == pytest.approx(
        2.51, abs=0.005)
    assert grasp.d_r == grasp.d_l == pytest.approx(7.098e-3, abs=0.5e-6)
    assert grasp.potential_energy == pytest.approx(0.23217, abs=5e-6)
    assert grasp.pose.orientation.z == pytest.approx(0.0, abs=1e-12)


def test_process_writes_a_grasp_state_for_every_solved_input(tmp_path):
    summary = process_bag(BAG, tmp_path / 'out.mcap')
    assert summary.written[GRASP_STATE_TOPIC] == summary.solved > 0
    with open(tmp_path / 'out.mcap', 'rb') as f:      # decoded from the bag's own schema text
        decoded = list(make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
            topics=[GRASP_STATE_TOPIC]))
    statuses = set()
    for _, _, message, generic in decoded[::50]:
        ours = deserialize_message(message.data, GraspState)
        assert generic.d_r == ours.d_r and generic.torque_l == ours.torque_l
        assert generic.theta_obj == ours.theta_obj or math.isnan(ours.theta_obj)
        assert (generic.theta_r, generic.theta_l) == (ours.theta_r, ours.theta_l)
        statuses.add(ours.status)
        if ours.status == GraspState.STATUS_OK:
            assert ours.normal_force_r == pytest.approx(ours.normal_force_l, abs=1e-9)
            assert ours.torque_r > 0.0 and ours.torque_l > 0.0     # the joints squeeze
    assert statuses == {GraspState.STATUS_OK, GraspState.STATUS_NO_CONTACT}


def test_a_grasp_state_gives_back_the_solvers_state_exactly():
    """Node-free: what stability_node reads of a GraspState is the solved state, bit for bit."""
    g = paper_gripper()
    core = QuasiStaticSolver(g)
    states = []
    for angles in ((R(8.0), R(8.0)), (R(12.0), R(4.0)),       # the second tilted: theta_obj != 0
                   (0.0, R(-3.0)), (R(20.0), R(20.0)), (0.0, R(56.0))):  # open, out, squeezed
        core.reset()
        states.append(core.solve(*angles))
    assert [s.status.value for s in states] == ['ok', 'ok', 'no_contact', 'out_of_domain',
                                                'no_minimum']
    for k, state in enumerate(states):
        data = grasp_state_bytes(state, joint_torques(g, state), 10**9 * k + 7, 'gripper_base')
        back, stamp_ns = state_from_message(deserialize_message(data, GraspState))
        assert stamp_ns == 10**9 * k + 7
        # every field but the iteration count, NaN where the solver has NaN
        assert [('nan' if v != v else v) for v in back[:-1]] == [
            ('nan' if v != v else v) for v in state[:-1]], state.status
    bad = GraspState(status=9)
    with pytest.raises(ValueError, match='9'):
        state_from_message(bad)
