# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The hot-path encoders against rclpy's own serialisation of messages built here.

Every output of solver_node and ``softfinger process`` (object_pose, fingertip_displacements,
potential_energy, predicted_effort, grasp_state, /tf) is encoded by
:mod:`softfinger_ros.logic.hot_path`, for one live input and for a block of many. Here the
messages are built independently, field by field from the solved state as docs/nodes.md
describes them, as rclpy message objects. The encoders' bytes must be mcap-ros2-support's
generic serialisation of those objects byte for byte (``rclpy.serialization.serialize_message``
leaves padding and trailing bytes uninitialised), and rclpy must deserialise them into the very
message built here (every float bit for bit, NaN too). For a valid grasp, no contact, the cases
that publish only grasp_state, and a block of several inputs of both cases.
"""
import math
import struct

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, TransformStamped
from mcap_ros2._dynamic import serialize_dynamic
import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from softfinger_msgs.msg import GraspState
from softfinger_ros.core.gripper import GraspStatus
from softfinger_ros.core.joint_statics import joint_torques
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.io import cdr, msg_schemas
from softfinger_ros.logic import hot_path
from softfinger_ros.logic.solver_pipeline import InputCase, JointMapping, SolverPipeline
from std_msgs.msg import Float64
from tf2_msgs.msg import TFMessage


R = math.radians
CODES = {GraspStatus.OK: GraspState.STATUS_OK,
         GraspStatus.NO_CONTACT: GraspState.STATUS_NO_CONTACT,
         GraspStatus.OUT_OF_DOMAIN: GraspState.STATUS_OUT_OF_DOMAIN,
         GraspStatus.NO_MINIMUM: GraspState.STATUS_NO_MINIMUM}
MAPPING = JointMapping('r_joint', 'l_joint_x', right_sign=-1, left_sign=1, right_offset=0.25,
                       left_offset=-0.5)
FRAMES = ('gripper_base', 'b', '', 'frame_of_seven_')


def _fields(msg):
    """Return every field of ``msg``, recursively, floats as their bits (NaN equals NaN)."""
    if isinstance(msg, float):
        return struct.pack('<d', msg)
    if isinstance(msg, (list, tuple)) or msg.__class__.__module__ == 'array':
        return [_fields(v) for v in msg]
    if hasattr(msg, 'get_fields_and_field_types'):
        return {name: _fields(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    return msg


TYPES = {PoseStamped: msg_schemas.POSE_STAMPED, JointState: msg_schemas.JOINT_STATE,
         Float64: msg_schemas.FLOAT64, GraspState: msg_schemas.GRASP_STATE}
_ENCODERS = {}


def _generic(built) -> bytes:
    """Return mcap-ros2-support's serialisation of ``built`` (its type's Jazzy definition)."""
    name = TYPES[type(built)]
    if name not in _ENCODERS:
        _ENCODERS[name] = serialize_dynamic(name, msg_schemas.definition(name))[name]
    return _ENCODERS[name](built)


def _same(ours, built) -> bool:
    """Whether ``ours`` (CDR bytes) is the serialisation of the message ``built``."""
    if ours is None or built is None:
        return ours is None and built is None
    generic = type(built) not in TYPES or ours == _generic(built)
    return generic and _fields(deserialize_message(ours, type(built))) == _fields(built)


def _stamp(stamp_ns):
    sec, nanosec = divmod(stamp_ns, 10**9)
    return Time(sec=sec, nanosec=nanosec)


def _header(msg, stamp_ns, frame_id):
    msg.header.stamp = _stamp(stamp_ns)
    msg.header.frame_id = frame_id
    return msg


def _orientation(q, theta):
    q.x, q.y, q.z, q.w = 0.0, 0.0, math.sin(theta / 2), math.cos(theta / 2)


def _expected(state, stamp_ns, frame_id, mapping):
    """Return the serialised outputs of one solved ``state`` (None where none is published)."""
    ok, no_contact = state.status is GraspStatus.OK, state.status is GraspStatus.NO_CONTACT
    pose = disp = energy = effort = None
    if ok:
        pose = _header(PoseStamped(), stamp_ns, frame_id)
        pose.pose.position.x, pose.pose.position.y = state.x, state.y
        _orientation(pose.pose.orientation, state.theta_obj)
    if ok or no_contact:
        disp = _header(JointState(), stamp_ns, frame_id)
        disp.name = ['right_fingertip', 'left_fingertip']
        disp.position = [state.d_r, state.d_l]
        disp.effort = [state.force_r, state.force_l]
        energy = Float64(data=state.energy if ok else 0.0)
    tau_r, tau_l = joint_torques(paper_gripper(), state)
    if ok:
        effort = _header(JointState(), stamp_ns, frame_id)
        effort.name = [mapping.right_joint, mapping.left_joint]
        effort.effort = [mapping.right_sign * tau_r, mapping.left_sign * tau_l]
    grasp = _header(GraspState(), stamp_ns, frame_id)
    if no_contact:
        p, q = grasp.pose.position, grasp.pose.orientation
        p.x = p.y = p.z = q.x = q.y = q.z = q.w = math.nan
    else:
        grasp.pose.position.x, grasp.pose.position.y = state.x, state.y
        _orientation(grasp.pose.orientation, state.theta_obj)
    grasp.d_r, grasp.d_l = state.d_r, state.d_l
    grasp.normal_force_r, grasp.normal_force_l = state.force_r, state.force_l
    grasp.torque_r, grasp.torque_l = tau_r, tau_l
    grasp.potential_energy = state.energy
    grasp.theta_r, grasp.theta_l, grasp.theta_obj = state.theta_r, state.theta_l, state.theta_obj
    grasp.rotational_stiffness = state.rotational_stiffness
    grasp.status = CODES[state.status]
    return pose, disp, energy, effort, grasp


def _input(stamp_ns, theta_r, theta_l, mapping=MAPPING):
    """Return the decoded JointState of driver positions giving closing angles theta_r, theta_l."""
    return cdr.decode_joint_state(cdr.joint_state_bytes(
        *divmod(stamp_ns, 10**9), 'driver', ('l_joint_x', 'r_joint'),
        tuple(reversed(mapping.positions(theta_r, theta_l)))))


@pytest.mark.parametrize('frame_id', FRAMES)
@pytest.mark.parametrize('angles, case', [
    ((R(4.0), R(4.0)), InputCase.OK), ((R(12.0), R(6.0)), InputCase.OK),
    ((R(-3.0), R(-3.0)), InputCase.NO_CONTACT), ((R(20.0), R(20.0)), InputCase.OUT_OF_DOMAIN),
    ((0.0, R(56.0)), InputCase.NO_MINIMUM)])
def test_one_input_s_outputs_are_the_messages_rclpy_serializes(frame_id, angles, case):
    pipeline = SolverPipeline(paper_gripper(), MAPPING, frame_id)
    stamp_ns = 1_765_000_001 * 10**9 + 123_456_789
    result = pipeline.handle(_input(stamp_ns, *angles))
    assert result.case is case
    got = (*result.outputs, result.effort, result.grasp)
    expected = _expected(result.state, stamp_ns, frame_id, MAPPING)
    assert [_same(g, e) for g, e in zip(got, expected)] == [True] * 5


@pytest.mark.parametrize('frames', [('gripper_base', 'object'), ('a', 'b'), ('', 'x' * 7),
                                    ('x' * 5, 'y' * 3)])
def test_transform_of_one_and_of_a_block_is_the_message_rclpy_serializes(frames):
    pipeline = SolverPipeline(paper_gripper(), MAPPING)
    states = [pipeline.handle(_input(10**9 + i, R(4.0 + 0.5 * i), R(4.0))).state
              for i in range(4)]
    assert {state.status for state in states} == {GraspStatus.OK}
    expected = []
    for i, state in enumerate(states):
        t = _header(TransformStamped(), 10**9 + i, frames[0])
        t.child_frame_id = frames[1]
        t.transform.translation.x, t.transform.translation.y = state.x, state.y
        _orientation(t.transform.rotation, state.theta_obj)
        expected.append(hot_path.transform(*frames, 1, i, state.x, state.y, state.theta_obj))
        assert _same(expected[-1], TFMessage(transforms=[t]))
    rows = hot_path.transform(*frames, np.ones(4, np.int64), np.arange(4),
                              *(np.array([getattr(s, name) for s in states])
                                for name in ('x', 'y', 'theta_obj')))
    assert [row.tobytes() for row in rows] == expected


@pytest.mark.parametrize('frame_id', FRAMES)
def test_a_block_of_inputs_encodes_as_the_messages_rclpy_serializes(frame_id):
    """A run of valid grasps and open fingers: every row is the serialised message."""
    stamps = [2 * 10**9 + 999_999_000 + 700 * i for i in range(12)]     # across a second
    angles = [(R(2.0 + 0.5 * i), R(3.0)) if i % 4 else (R(-3.0), R(-2.0)) for i in range(12)]
    pipeline = SolverPipeline(paper_gripper(), MAPPING, frame_id)
    first = pipeline.handle(_input(stamps[0], *angles[0]))
    assert first.case is InputCase.NO_CONTACT
    datas = [cdr.encode_joint_state(_input(s, *a)) for s, a in zip(stamps[1:], angles[1:])]
    run = pipeline.handle_run(cdr.decode_joint_state_block(datas))
    assert len(run) == len(datas) and set(run.ok.tolist()) == {True, False}
    rows = {contact: pipeline.encode_run(run, contact) for contact in (True, False)}
    for i, state in enumerate(run.states):
        expected = _expected(state, stamps[i + 1], frame_id, MAPPING)
        got = [None if r is None else r[i].tobytes() for r in rows[bool(run.ok[i])]]
        assert [_same(g, e) for g, e in zip(got, expected)] == [True] * 5
        alone = SolverPipeline(paper_gripper(), MAPPING, frame_id).handle(cdr.decode_joint_state(
            datas[i]))            # a block of one: the same bytes
        if alone.state == state:
            assert got == [*alone.outputs, alone.effort, alone.grasp]
