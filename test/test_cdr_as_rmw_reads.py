# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The CDR codec reads what the middleware reads.

solver_node's serialized I/O must see the same JointState a message subscription gets, for the
odd bytes a raw publisher can send as well.

The reference is rclpy's own deserialisation (``rclpy.serialization.deserialize_message``: the
rmw's type support plus rclpy's conversion), not this codec.
"""
import struct

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from softfinger_ros.io import cdr


JOINTS = ('right_finger_joint', 'left_finger_joint')


def _wire(frame_id=b'f', names=(b'right_finger_joint', b'left_finger_joint'), position=(0.1, 0.2),
          pad=b'\x00'):
    """
    Build a JointState's CDR by hand.

    Raw string bytes as given (no NUL added), ``pad`` as every padding byte.
    """
    out = bytearray(cdr.ENCAPSULATION) + (7).to_bytes(4, 'little') + (9).to_bytes(4, 'little')

    def align(n):
        out.extend(pad * (-(len(out) - 4) % n))

    def u32(v):
        align(4)
        out.extend(int(v).to_bytes(4, 'little'))

    def string(raw):
        u32(len(raw))
        out.extend(raw)

    string(frame_id)
    u32(len(names))
    for name in names:
        string(name)
    u32(len(position))
    align(8)
    for p in position:
        out.extend(struct.pack('<d', p))
    u32(0)
    u32(0)
    return bytes(out)


def _as_rclpy(decoded):
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = decoded.header.stamp
    msg.header.frame_id = decoded.header.frame_id
    msg.name = list(decoded.name)
    msg.position = list(decoded.position)
    return msg


@pytest.mark.parametrize('data', [
    _wire(),
    _wire(pad=b'\xa5'),                                          # padding left uninitialised
    _wire(names=(b'right_finger_joint\x00', b'left_finger_joint\x00')),  # NUL-terminated, as usual
    _wire(frame_id=b'ab'),                                       # no NUL terminator
    _wire(frame_id=b''),                                         # length 0
    _wire(names=(b'right\x00finger_joint', b'left_finger_joint\x00')),   # embedded NUL
    _wire(names=(b'\xff\xfe_joint\x00', b'left_finger_joint\x00')),      # invalid UTF-8
    _wire(frame_id='gr\u00efpper'.encode() + b'\x00'),           # valid UTF-8, non-ASCII
    _wire() + b'\x01\x02\x03',                                   # trailing bytes
], ids=['plain', 'dirty-padding', 'nul', 'no-nul', 'empty', 'embedded-nul', 'bad-utf8',
        'utf8', 'trailing'])
def test_decoded_joint_state_is_what_rclpy_deserialises(data):
    reference = deserialize_message(data, JointState)
    for _ in range(3):                       # the generic parse, then any cached layout
        assert _as_rclpy(cdr.decode_joint_state(data)) == reference


def test_dirty_padding_takes_the_cached_layout_and_a_changed_constant_does_not():
    clean, dirty = _wire(), _wire(pad=b'\x5a')
    cdr.decode_joint_state(clean)
    cdr._joint_state_decoders.clear()
    cdr.decode_joint_state(clean)           # learns the shape
    learned = sum(len(v) for v in cdr._joint_state_decoders.values())
    assert cdr.decode_joint_state(dirty) == cdr.decode_joint_state(clean)
    assert sum(len(v) for v in cdr._joint_state_decoders.values()) == learned   # no relearning
    # same size, a name differing in one letter: must not be read with the cached names
    other = _wire(names=(b'right_finger_joinT\x00', b'left_finger_joint\x00'))
    assert len(other) == len(clean)
    assert cdr.decode_joint_state(other).name == ('right_finger_joinT', 'left_finger_joint')


def test_rclpy_serialised_messages_with_their_padding_decode_exactly():
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 3, 4
    msg.header.frame_id = 'x'
    msg.name = list(JOINTS)
    msg.position = [0.25, -0.5]
    msg.effort = [1.0, 2.0]
    data = serialize_message(msg)
    decoded = cdr.decode_joint_state(data)
    assert decoded == cdr.JointState(cdr.Header(cdr.Time(3, 4), 'x'), JOINTS, (0.25, -0.5), (),
                                     (1.0, 2.0))
    assert deserialize_message(cdr.encode_joint_state(decoded), JointState) == msg


def test_undecodable_joint_state_is_a_cdr_error():
    data = _wire()
    for bad in (data[:-20], b'\x00\x00\x00\x00' + data[4:], data[:20]):
        with pytest.raises(cdr.CdrError):
            cdr.decode_joint_state(bad)
