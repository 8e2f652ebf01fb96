# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The message schemas and the hand-written CDR against their references.

msg_schemas/ against the interface files installed with the ROS 2 Jazzy wheels, and the
hand-written CDR against mcap-ros2-support's generic codec and rclpy's serialisation.
"""
import io
import json
import math
from pathlib import Path
import sys

from mcap.reader import make_reader
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as Ros2Writer
import pytest
from softfinger_ros.io import cdr, msg_schemas


SHARE = Path(sys.prefix) / 'share'


@pytest.mark.parametrize('type_name', msg_schemas.KNOWN_TYPES)
def test_bundled_schema_is_rosbag2s_concatenation_of_the_installed_msg_files(type_name):
    bundled = (msg_schemas.schema_dir() / msg_schemas.schema_file_name(type_name)).read_text()
    assert bundled == msg_schemas.complete_definition(type_name, SHARE)
    package, _, name = type_name.split('/')
    assert bundled.startswith((SHARE / package / 'msg' / f'{name}.msg').read_text())


def test_joint_state_schema_has_rosbag2s_layout():
    text = msg_schemas.definition(msg_schemas.JOINT_STATE)
    blocks = text.split('\n' + '=' * 80 + '\n')
    assert [b.splitlines()[0] for b in blocks[1:]] == ['MSG: std_msgs/Header',
                                                       'MSG: builtin_interfaces/Time']
    assert 'float64[] position' in blocks[0]


def test_every_dependency_of_the_diagnostic_array_is_embedded_once():
    text = msg_schemas.definition(msg_schemas.DIAGNOSTIC_ARRAY)
    heads = [line for line in text.splitlines() if line.startswith('MSG: ')]
    assert heads == ['MSG: diagnostic_msgs/DiagnosticStatus', 'MSG: diagnostic_msgs/KeyValue',
                     'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']


@pytest.mark.parametrize('type_name', msg_schemas.KNOWN_TYPES)
def test_type_hashes_match_the_installed_type_descriptions(type_name):
    package, _, name = type_name.split('/')
    hashes = json.loads((SHARE / package / 'msg' / f'{name}.json').read_text())['type_hashes']
    assert {h['type_name']: h['hash_string']
            for h in hashes}[type_name] == msg_schemas.TYPE_HASHES[type_name]


def _generic(type_name):
    """Return mcap-ros2-support's generic (encode, decode) of ``type_name``, its public API."""
    text = msg_schemas.definition(type_name)

    def encode(message) -> bytes:
        buf = io.BytesIO()
        with Ros2Writer(buf) as writer:
            writer.write_message('/t', writer.register_msgdef(type_name, text), message,
                                 log_time=1, publish_time=1)
        buf.seek(0)
        [(_, _, record)] = list(make_reader(buf).iter_messages())
        return record.data

    schema = Schema(id=1, name=type_name, encoding='ros2msg', data=text.encode())
    return encode, DecoderFactory().decoder_for('cdr', schema)


HEADER = {'stamp': {'sec': 1765000003, 'nanosec': 999_999_999}, 'frame_id': 'gripper_base'}


def test_joint_state_matches_generic_codec():
    encode, decode = _generic(msg_schemas.JOINT_STATE)
    for names, pos, vel, eff in [
            (['right_finger_joint', 'left_finger_joint'], [0.1, -0.2], [], []),
            (['a'], [1.5], [2.5], [3.5]), ([], [], [], [])]:
        ours = cdr.encode_joint_state(cdr.JointState(
            cdr.Header(cdr.Time(1765000003, 999_999_999), 'gripper_base'), names, pos, vel, eff))
        assert ours == encode({'header': HEADER, 'name': names, 'position': pos,
                               'velocity': vel, 'effort': eff})
        for _ in range(2):      # the generic path, then the cached layout
            back = cdr.decode_joint_state(ours)
            assert back == cdr.JointState(
                cdr.Header(cdr.Time(1765000003, 999_999_999), 'gripper_base'),
                tuple(names), tuple(pos), tuple(vel), tuple(eff))
        generic = decode(ours)
        assert list(generic.position) == pos and generic.header.stamp.nanosec == 999_999_999


def test_pose_float_clock_match_generic_codec():
    encode, decode = _generic(msg_schemas.POSE_STAMPED)
    ours = cdr.encode_pose_stamped(cdr.PoseStamped(
        cdr.Header(cdr.Time(5, 6), 'gripper_base'),
        cdr.Pose(cdr.Point(0.035, 0.07, 0.0), cdr.Quaternion(0.0, 0.0, 0.1, 0.995))))
    assert ours == encode({
        'header': {'stamp': {'sec': 5, 'nanosec': 6}, 'frame_id': 'gripper_base'},
        'pose': {'position': {'x': 0.035, 'y': 0.07, 'z': 0.0},
                 'orientation': {'x': 0.0, 'y': 0.0, 'z': 0.1, 'w': 0.995}}})
    back = cdr.decode_pose_stamped(ours)
    assert back.pose.position == (0.035, 0.07, 0.0) and back.pose.orientation.w == 0.995
    assert back.header == cdr.Header(cdr.Time(5, 6), 'gripper_base')
    encode, _ = _generic(msg_schemas.FLOAT64)
    assert cdr.encode_float64(math.pi) == encode({'data': math.pi})
    assert cdr.decode_float64(cdr.encode_float64(math.pi)) == math.pi
    encode, _ = _generic(msg_schemas.CLOCK)
    assert cdr.encode_clock(7, 8) == encode({'clock': {'sec': 7, 'nanosec': 8}})
    assert cdr.decode_clock(cdr.encode_clock(7, 8)) == (7, 8)


def test_diagnostic_array_matches_generic_codec():
    encode, decode = _generic(msg_schemas.DIAGNOSTIC_ARRAY)
    status = (cdr.DiagnosticStatus(1, 'softfinger: energy well', 'shallow', 'gripper',
                                   (cdr.KeyValue('stiffness', '1.5e-3'),
                                    cdr.KeyValue('ünï', 'x'))),
              cdr.DiagnosticStatus(0, 'b', '', '', ()))
    ours = cdr.encode_diagnostic_array(cdr.DiagnosticArray(cdr.Header(cdr.Time(1, 2), ''), status))
    assert ours == encode({'header': {'stamp': {'sec': 1, 'nanosec': 2}, 'frame_id': ''},
                           'status': [{'level': s.level, 'name': s.name, 'message': s.message,
                                       'hardware_id': s.hardware_id,
                                       'values': [{'key': k, 'value': v} for k, v in s.values]}
                                      for s in status]})
    assert cdr.decode_diagnostic_array(ours).status == status


def test_decoders_read_rclpy_serialised_messages_and_rclpy_reads_ours():
    from builtin_interfaces.msg import Time
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header.stamp = Time(sec=12, nanosec=34)
    msg.header.frame_id = 'ab'            # rclpy leaves padding bytes uninitialised: decode anyway
    msg.name = ['right_finger_joint', 'left_finger_joint']
    msg.position = [0.1, 0.2]
    for _ in range(3):      # the generic path, then the cached layout
        decoded = cdr.decode_joint_state(serialize_message(msg))
        assert decoded == cdr.JointState(cdr.Header(cdr.Time(12, 34), 'ab'), tuple(msg.name),
                                         (0.1, 0.2), (), ())
    assert deserialize_message(cdr.encode_joint_state(decoded), JointState) == msg
    assert cdr.encode_joint_state(msg) == cdr.encode_joint_state(decoded)     # rclpy objects too


def test_malformed_cdr_is_a_clear_error():
    data = cdr.encode_joint_state(cdr.JointState(cdr.Header(cdr.Time(1, 2), 'x'), ('a', 'b'),
                                                 (1.0, 2.0), (), ()))
    with pytest.raises(cdr.CdrError, match='malformed sensor_msgs/msg/JointState'):
        cdr.decode_joint_state(data[:30])
    with pytest.raises(cdr.CdrError, match='not a little-endian CDR'):
        cdr.decode_joint_state(b'\x00\x00\x00\x00' + data[4:])
