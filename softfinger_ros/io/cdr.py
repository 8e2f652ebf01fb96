# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Hand-written little-endian CDR (XCDR1, ROS 2's 'cdr') for the few fixed message types.

Shared by the bag tools (reading and writing bags) and the nodes' serialized I/O (solver_node and
stability_node take and publish CDR bytes); no ROS import.

Much faster than a generic codec: a message's layout depends only on its strings and sequence
lengths, so each distinct layout is compiled once into a ``struct.Struct``. The tests check every
function against mcap-ros2-support's generic encoder/decoder and rclpy's serialisation.

Encoders take any object with the ROS message attribute layout (rclpy messages, rosbags
messages, or the NamedTuples below: ``msg.header.stamp.sec``, ``msg.pose.position.x`` ...);
decoders return the NamedTuples. Alignment is relative to the byte after the 4-byte
encapsulation header.
"""
from __future__ import annotations

from operator import itemgetter
import re
import struct
from typing import NamedTuple, Sequence

import numpy as np


ENCAPSULATION = b'\x00\x01\x00\x00'   # CDR_LE, no options
_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
FLOAT64_LAYOUT = struct.Struct('<4sd')     # std_msgs/msg/Float64: ENCAPSULATION, data
_CLOCK = struct.Struct('<4siI')
_CACHE_LIMIT = 256


class CdrError(ValueError):
    """A message that does not decode as the expected type."""


class Time(NamedTuple):
    sec: int
    nanosec: int


class Header(NamedTuple):
    stamp: Time
    frame_id: str


class JointState(NamedTuple):
    header: Header
    name: tuple[str, ...]
    position: tuple[float, ...]
    velocity: tuple[float, ...]
    effort: tuple[float, ...]


class Point(NamedTuple):
    x: float
    y: float
    z: float


class Quaternion(NamedTuple):
    x: float
    y: float
    z: float
    w: float


class Pose(NamedTuple):
    position: Point
    orientation: Quaternion


class PoseStamped(NamedTuple):
    header: Header
    pose: Pose


class Vector3(NamedTuple):
    x: float
    y: float
    z: float


class Wrench(NamedTuple):
    force: Vector3
    torque: Vector3


class WrenchStamped(NamedTuple):
    header: Header
    wrench: Wrench


class KeyValue(NamedTuple):
    key: str
    value: str


class DiagnosticStatus(NamedTuple):
    level: int          # OK=0, WARN=1, ERROR=2, STALE=3 (rclpy holds it as a 1-byte bytes)
    name: str
    message: str
    hardware_id: str
    values: tuple[KeyValue, ...]


class DiagnosticArray(NamedTuple):
    header: Header
    status: tuple[DiagnosticStatus, ...]


class _Layout:
    """
    Compiles one JointState shape, in wire order after the stamp, into an encoder and a decoder.

    - an encoder: a struct and a plan of constant byte blocks (``bytes``: strings, counts, zero
      padding) and double runs (``int``: 0 position, 1 velocity, 2 effort);
    - a decoder: a struct that skips the padding (``x``: writers leave it uninitialised, so it
      must not be compared) and the constant fields to check (``(field index, bytes)``).
    """

    def __init__(self) -> None:
        self.fmt = ['<4siI']
        self.plan: list[bytes | int] = []
        self.decode_fmt = ['<4siI']
        self.checks: list[tuple[int, bytes]] = []
        self.runs: list[slice] = [slice(0, 0)] * 3
        self._fields = 3                    # decoded fields so far
        self.size = 8                       # bytes after the encapsulation header
        self._block = bytearray()           # encoder: pending constant bytes and padding
        self._const = bytearray()           # decoder: pending constant bytes

    def _pad(self, size: int) -> None:
        pad = -self.size % size
        if pad:
            self._block += bytes(pad)
            self._flush_const()
            self.decode_fmt.append(f'{pad}x')
            self.size += pad

    def _bytes(self, raw: bytes) -> None:
        self._block += raw
        self._const += raw
        self.size += len(raw)

    def u32(self, value: int) -> None:
        self._pad(4)
        self._bytes(_U32.pack(value))

    def string(self, text: str) -> None:
        raw = text.encode() + b'\x00'
        self.u32(len(raw))
        self._bytes(raw)

    def doubles(self, index: int, count: int) -> None:
        self.u32(count)
        if count:
            self._pad(8)
            self._flush()
            self._flush_const()
            self.fmt.append(f'{count}d')
            self.plan.append(index)
            self.decode_fmt.append(f'{count}d')
            self.runs[index] = slice(self._fields, self._fields + count)
            self._fields += count
            self.size += 8 * count

    def _flush(self) -> None:
        if self._block:
            self.fmt.append(f'{len(self._block)}s')
            self.plan.append(bytes(self._block))
            self._block = bytearray()

    def _flush_const(self) -> None:
        if self._const:
            self.decode_fmt.append(f'{len(self._const)}s')
            self.checks.append((self._fields, bytes(self._const)))
            self._fields += 1
            self._const = bytearray()

    def compiled(self) -> tuple:
        """
        Return the compiled shape.

        (encoder struct, plan, decoder struct, constant fields as a getter and their expected
        value, slices of the three double runs).
        """
        self._flush()
        self._flush_const()
        indices, consts = zip(*self.checks)         # the frame_id at least: never empty
        return (struct.Struct(''.join(self.fmt)), tuple(self.plan),
                struct.Struct(''.join(self.decode_fmt)), itemgetter(*indices),
                consts if len(consts) > 1 else consts[0], tuple(self.runs))


_joint_state_layouts: dict[tuple, tuple] = {}
_pose_layouts: dict[str, tuple[struct.Struct, bytes]] = {}


def _joint_state_layout(frame_id: str, names: tuple[str, ...], counts: tuple[int, int, int]):
    key = (frame_id, names, counts)
    layout = _joint_state_layouts.get(key)
    if layout is None:
        build = _Layout()
        build.string(frame_id)
        build.u32(len(names))
        for name in names:
            build.string(name)
        for index, count in enumerate(counts):
            build.doubles(index, count)
        layout = build.compiled()
        if len(_joint_state_layouts) >= _CACHE_LIMIT:
            _joint_state_layouts.clear()
        _joint_state_layouts[key] = layout
    return layout


def encode_joint_state(msg) -> bytes:
    """sensor_msgs/msg/JointState."""
    header = msg.header
    return joint_state_bytes(header.stamp.sec, header.stamp.nanosec, header.frame_id,
                             tuple(msg.name), msg.position, msg.velocity, msg.effort)


def joint_state_layout(frame_id: str, names: tuple[str, ...], counts: tuple[int, int, int]
                       ) -> tuple[struct.Struct, tuple[bytes | int, ...]]:
    """
    Return the compiled form of one JointState shape (``counts``: of position, velocity, effort).

    The message is ``layout.pack(ENCAPSULATION, sec, nanosec, *args)`` where ``args`` follows
    ``plan``, a ``bytes`` item standing for itself and an ``int`` for the values of position (0),
    velocity (1) or effort (2). For encoders of a fixed shape (:func:`joint_state_bytes` finds
    it per message).
    """
    layout, plan, *_ = _joint_state_layout(frame_id, tuple(names), tuple(counts))
    return layout, plan


def joint_state_rows(sec, nanosec, frame_id: str, names: tuple[str, ...], position=(),
                     velocity=(), effort=()) -> np.ndarray:
    """
    Return many :func:`joint_state_bytes` of one shape as rows (:func:`pack_rows`).

    ``sec``, ``nanosec`` and each item of ``position``, ``velocity``, ``effort`` (one per
    joint) are arrays of one value per message, or scalars.
    """
    layout, args = _joint_state_args(sec, nanosec, frame_id, names, position, velocity, effort)
    return pack_rows(layout, np.broadcast(sec, nanosec, *position, *velocity, *effort).size,
                     *args)


def joint_state_bytes(sec: int, nanosec: int, frame_id: str, names: tuple[str, ...],
                      position, velocity=(), effort=()) -> bytes:
    """sensor_msgs/msg/JointState from its fields (``names`` a tuple)."""
    layout, args = _joint_state_args(sec, nanosec, frame_id, names, position, velocity, effort)
    return layout.pack(*args)


def _joint_state_args(sec, nanosec, frame_id, names, position, velocity, effort) -> tuple:
    """Return a JointState shape's struct and the arguments of its ``pack``."""
    values = (position, velocity, effort)
    layout, plan, *_ = _joint_state_layout(frame_id, names,
                                           (len(position), len(velocity), len(effort)))
    args = [ENCAPSULATION, sec, nanosec]
    for item in plan:
        if item.__class__ is int:
            args.extend(values[item])
        else:
            args.append(item)
    return layout, args


def encode_pose_stamped(msg) -> bytes:
    """geometry_msgs/msg/PoseStamped."""
    header = msg.header
    p, q = msg.pose.position, msg.pose.orientation
    return pose_stamped_bytes(header.stamp.sec, header.stamp.nanosec, header.frame_id,
                              p.x, p.y, p.z, q.x, q.y, q.z, q.w)


def pose_stamped_layout(frame_id: str) -> tuple[struct.Struct, bytes]:
    """
    Return the compiled form of a PoseStamped in ``frame_id``.

    The message is ``layout.pack(ENCAPSULATION, sec, nanosec, block, x, y, z, qx, qy, qz, qw)``.
    """
    cached = _pose_layouts.get(frame_id)
    if cached is None:
        raw = frame_id.encode() + b'\x00'
        block = _U32.pack(len(raw)) + raw
        block += bytes(-(8 + len(block)) % 8)
        if len(_pose_layouts) >= _CACHE_LIMIT:
            _pose_layouts.clear()
        cached = _pose_layouts[frame_id] = (struct.Struct(f'<4siI{len(block)}s7d'), block)
    return cached


def pose_stamped_bytes(sec: int, nanosec: int, frame_id: str, x: float, y: float, z: float,
                       qx: float, qy: float, qz: float, qw: float) -> bytes:
    """geometry_msgs/msg/PoseStamped from its fields."""
    layout, block = _pose_layouts.get(frame_id) or pose_stamped_layout(frame_id)
    return layout.pack(ENCAPSULATION, sec, nanosec, block, x, y, z, qx, qy, qz, qw)


_grasp_layouts: dict[str, tuple[struct.Struct, bytes]] = {}


def grasp_state_layout(frame_id: str) -> tuple[struct.Struct, bytes]:
    """
    Return the compiled form of a softfinger_msgs/GraspState in ``frame_id``.

    The message is ``layout.pack(ENCAPSULATION, sec, nanosec, block, *values, status)`` (see
    :func:`grasp_state_bytes`).
    """
    cached = _grasp_layouts.get(frame_id)
    if cached is None:
        _, block = pose_stamped_layout(frame_id)      # the same header, padded to the doubles
        if len(_grasp_layouts) >= _CACHE_LIMIT:
            _grasp_layouts.clear()
        cached = _grasp_layouts[frame_id] = (struct.Struct(f'<4siI{len(block)}s18dB'), block)
    return cached


def grasp_state_bytes(sec: int, nanosec: int, frame_id: str, values, status: int) -> bytes:
    """
    softfinger_msgs/msg/GraspState from its fields.

    ``values``: the pose (x, y, z, qx, qy, qz, qw), then d_r, d_l, normal_force_r,
    normal_force_l, torque_r, torque_l, potential_energy, theta_r, theta_l, theta_obj and
    rotational_stiffness, 18 floats; ``status`` a uint8.
    """
    layout, block = _grasp_layouts.get(frame_id) or grasp_state_layout(frame_id)
    return layout.pack(ENCAPSULATION, sec, nanosec, block, *values, status)


def encode_wrench_stamped(msg) -> bytes:
    """geometry_msgs/msg/WrenchStamped."""
    header, f, t = msg.header, msg.wrench.force, msg.wrench.torque
    raw = header.frame_id.encode() + b'\x00'
    block = _U32.pack(len(raw)) + raw
    block += bytes(-(8 + len(block)) % 8)
    return struct.pack(f'<4siI{len(block)}s6d', ENCAPSULATION, header.stamp.sec,
                       header.stamp.nanosec, block, f.x, f.y, f.z, t.x, t.y, t.z)


def encode_float64(value: float) -> bytes:
    """std_msgs/msg/Float64 of ``value``."""
    return FLOAT64_LAYOUT.pack(ENCAPSULATION, value)


def encode_clock(sec: int, nanosec: int) -> bytes:
    """rosgraph_msgs/msg/Clock."""
    return _CLOCK.pack(ENCAPSULATION, sec, nanosec)


class _Out:
    """Append-only CDR buffer for the variable-layout DiagnosticArray and MarkerArray."""

    __slots__ = ('buf',)

    def __init__(self) -> None:
        self.buf = bytearray(ENCAPSULATION)

    def align(self, size: int) -> None:
        pad = -(len(self.buf) - 4) % size
        if pad:
            self.buf += bytes(pad)

    def u32(self, value: int) -> None:
        self.align(4)
        self.buf += _U32.pack(value)

    def pack(self, layout: struct.Struct, alignment: int, *values) -> None:
        self.align(alignment)
        self.buf += layout.pack(*values)

    def string(self, text: str) -> None:
        raw = text.encode()
        self.u32(len(raw) + 1)
        self.buf += raw
        self.buf.append(0)


def encode_diagnostic_array(msg) -> bytes:
    """diagnostic_msgs/msg/DiagnosticArray (``level`` may be an int or rclpy's 1-byte bytes)."""
    out = _Out()
    out.buf += _STAMP.pack(msg.header.stamp.sec, msg.header.stamp.nanosec)
    out.string(msg.header.frame_id)
    out.u32(len(msg.status))
    for item in msg.status:
        level = item.level
        out.buf.append(level[0] if isinstance(level, bytes) else level)   # byte: no alignment
        out.string(item.name)
        out.string(item.message)
        out.string(item.hardware_id)
        out.u32(len(item.values))
        for kv in item.values:
            out.string(kv.key)
            out.string(kv.value)
    return bytes(out.buf)


_MARKER_HEAD = struct.Struct('<3i')          # id, type, action
_MARKER_BODY = struct.Struct('<10d4fiIB')     # pose, scale, color, lifetime, frame_locked
_EMPTY_TEXTURE = struct.Struct('<2I')         # texture header stamp (frame_id, format follow)


def _marker_middle() -> bytes:
    """
    Return a Marker's fields from ``colors`` to ``uv_coordinates``, all empty.

    They are the same bytes for every marker, as they always start 4-aligned (after a u32 count
    or 8-aligned points).
    """
    out = _Out()
    out.u32(0)                                  # colors
    out.string('')                              # texture_resource
    out.pack(_EMPTY_TEXTURE, 4, 0, 0)           # texture: header stamp, frame_id, format, data
    out.string('')
    out.string('')
    out.u32(0)
    out.u32(0)                                  # uv_coordinates
    return bytes(out.buf[len(ENCAPSULATION):])


_MARKER_MIDDLE = _marker_middle()


_PADS = tuple(bytes(n) for n in range(8))
_MARKER_PREFIXES: dict[tuple, bytes] = {}   # (ns, id, type, action, phase) -> bytes


def _marker_prefix(ns: str, marker_id: int, marker_type: int, action: int, phase: int) -> bytes:
    """
    Return a Marker's bytes from its ``ns`` to the 8-alignment of its pose.

    They depend only on these fields and on where they start modulo 8 (``phase``).
    """
    out = _Out()
    out.buf += bytes(8 + phase)                 # a start at that phase (from byte 4)
    start = len(out.buf)
    out.string(ns)
    out.pack(_MARKER_HEAD, 4, marker_id, marker_type, action)
    out.align(8)
    return bytes(out.buf[start:])


def _text_tail(phase: int) -> bytes:
    """Return the bytes after a Marker's text whose string ends at ``phase`` modulo 4."""
    out = _Out()
    out.buf += bytes(4 + phase)
    start = len(out.buf)
    out.string('')                              # mesh_resource
    out.string('')                              # mesh_file: filename, data
    out.u32(0)
    out.buf.append(0)                           # mesh_use_embedded_materials
    return bytes(out.buf[start:])


_TEXT_TAILS = tuple(_text_tail(phase) for phase in range(4))   # by (len(text) + 1) % 4


def encode_marker_array(sec: int, nanosec: int, frame_id: str, markers) -> bytes:
    """
    Encode ``markers`` as a visualization_msgs/msg/MarkerArray.

    ``markers``: objects with the fields of :class:`softfinger_ros.core.grasp_markers.Marker`.
    Every header is stamped ``sec.nanosec`` in ``frame_id``; lifetime 0 (forever), no per-point
    colours, textures or meshes. What depends only on a marker's ns, id, type and action and on
    its alignment is encoded once.
    """
    frame = frame_id.encode()
    header = _STAMP.pack(sec, nanosec) + _U32.pack(len(frame) + 1) + frame + b'\0'
    buf = bytearray(ENCAPSULATION)
    buf += _U32.pack(len(markers))
    prefixes, pads, body, u32 = _MARKER_PREFIXES, _PADS, _MARKER_BODY.pack, _U32.pack
    for m in markers:
        buf += pads[-len(buf) % 4]              # alignment counts from byte 4: 4-aligned too
        buf += header
        key = (m.ns, m.id, m.type, m.action, (len(buf) - 4) % 8)
        prefix = prefixes.get(key)
        if prefix is None:
            if len(prefixes) >= _CACHE_LIMIT:
                prefixes.clear()
            prefix = prefixes[key] = _marker_prefix(*key)
        buf += prefix
        buf += body(*m.position, *m.orientation, *m.scale, *m.color, 0, 0, 0)
        points = m.points
        buf += pads[-len(buf) % 4]
        buf += u32(len(points))
        if len(points):
            buf += pads[-(len(buf) - 4) % 8]
            buf += memoryview(np.ascontiguousarray(points, dtype='<f8')).cast('B')
        buf += _MARKER_MIDDLE                   # 4-aligned after a count or 8-byte points
        text = m.text.encode()
        buf += u32(len(text) + 1)
        buf += text
        buf.append(0)
        buf += _TEXT_TAILS[(len(text) + 1) % 4]
    return bytes(buf)


class _In:
    """Cursor over a CDR message (positions are absolute; alignment is relative to byte 4)."""

    __slots__ = ('data', 'pos')

    def __init__(self, data, type_name: str) -> None:
        if len(data) < 4 or data[1] != 1:
            raise CdrError(
                f'not a little-endian CDR {type_name} (encapsulation {bytes(data[:4])!r})')
        self.data = data
        self.pos = 4

    def align(self, size: int) -> None:
        self.pos += -(self.pos - 4) % size

    def u32(self) -> int:
        self.align(4)
        (value,) = _U32.unpack_from(self.data, self.pos)
        self.pos += 4
        return value

    def string(self) -> str:
        """
        Read a string as rmw_fastrtps reads it.

        The text up to the first NUL (a length of 0 is ''), invalid UTF-8 replaced as rclpy does,
        so a raw subscriber sees what a message subscriber sees.
        """
        size = self.u32()
        start = self.pos
        self.pos += size
        if self.pos > len(self.data):     # struct.error: _decode names the type
            raise struct.error(f'string of {size} bytes at byte {start - 4} runs past the end '
                               f'of the message ({len(self.data)} bytes)')
        raw = bytes(self.data[start:self.pos])
        end = raw.find(0)
        return (raw if end < 0 else raw[:end]).decode('utf-8', 'replace')

    def header(self) -> Header:
        sec, nanosec = _STAMP.unpack_from(self.data, self.pos)
        self.pos += 8
        return Header(Time(sec, nanosec), self.string())

    def doubles(self) -> tuple[float, ...]:
        count = self.u32()
        if not count:
            return ()
        self.align(8)
        values = struct.unpack_from(f'<{count}d', self.data, self.pos)
        self.pos += 8 * count
        return values


def _decode(type_name: str, parse, data):
    try:
        return parse(_In(data, type_name))
    except (struct.error, IndexError) as exc:
        raise CdrError(f'malformed {type_name}: {exc}') from None


def _parse_joint_state(cur: _In) -> JointState:
    header = cur.header()
    name = tuple(cur.string() for _ in range(cur.u32()))
    return JointState(header, name, cur.doubles(), cur.doubles(), cur.doubles())


# message size -> [(decoder struct, getter of the constant fields, their value, slices of the three
# runs, frame_id, names)]
_joint_state_decoders: dict[int, list] = {}
_new = tuple.__new__


def decode_joint_state(data) -> JointState:
    """
    Decode a sensor_msgs/msg/JointState from CDR bytes.

    A shape seen before decodes in one unpack, whatever its padding bytes hold.
    """
    for layout, constants, expected, (p, v, e), frame_id, names in _joint_state_decoders.get(
            len(data), ()):
        fields = layout.unpack(data)
        if fields[0][1] == 1 and constants(fields) == expected:
            # JointState(Header(Time(sec, nanosec), frame_id), names, ...) without the
            # NamedTuples' Python-level __new__ (tuple.__new__ is what they call)
            return _new(JointState, (_new(Header, (_new(Time, fields[1:3]), frame_id)), names,
                                     fields[p], fields[v], fields[e]))
    msg = _decode('sensor_msgs/msg/JointState', _parse_joint_state, data)
    _learn_joint_state(msg, data)
    return msg


def _learn_joint_state(msg: JointState, data) -> None:
    """
    Cache the shape of ``msg`` if its decoder reads ``data`` back as ``msg``.

    Not so for a string the generic path had to repair, or trailing bytes.
    """
    counts = (len(msg.position), len(msg.velocity), len(msg.effort))
    *_, layout, constants, expected, slices = _joint_state_layout(msg.header.frame_id, msg.name,
                                                                  counts)
    if layout.size != len(data) or constants(layout.unpack(data)) != expected:
        return
    if sum(len(v) for v in _joint_state_decoders.values()) >= _CACHE_LIMIT:
        _joint_state_decoders.clear()
    _joint_state_decoders.setdefault(len(data), []).append(
        (layout, constants, expected, slices, msg.header.frame_id, msg.name))


class JointStateBlock(NamedTuple):
    """Consecutive JointStates of one shape, decoded as columns (``position``: one row each)."""

    frame_id: str
    names: tuple[str, ...]
    sec: np.ndarray
    nanosec: np.ndarray
    position: np.ndarray


def decode_joint_state_block(datas: Sequence) -> JointStateBlock | None:
    """
    Decode the longest prefix of ``datas`` whose messages have the first one's shape.

    One size, frame_id, names and sequence lengths (the padding may differ), so each decodes as
    :func:`decode_joint_state` decodes it. None when :func:`decode_joint_state` has not learned
    the first one's shape (decode it once first).
    """
    first = datas[0]
    size = len(first)
    for layout, constants, expected, (p, _, _), frame_id, names in _joint_state_decoders.get(
            size, ()):
        fields = layout.unpack(first)
        if fields[0][1] == 1 and constants(fields) == expected:
            break
    else:
        return None
    count = 0
    for data in datas:
        if len(data) != size:
            break
        count += 1
    rows = np.frombuffer(b''.join(datas[:count]), np.uint8).reshape(count, size)
    offsets = _field_offsets(layout.format)
    constant = np.concatenate([[1]] + [np.arange(at, at + n) for at, n, code in offsets[1:]
                                       if code == 's'])
    same = (rows[:, constant] == rows[0, constant]).all(axis=1)
    if not same.all():
        rows = rows[:int(np.argmin(same))]
    start = offsets[p.start][0] if p.stop > p.start else 0
    return JointStateBlock(
        frame_id, names, rows[:, 4:8].copy().view('<i4').ravel().astype(np.int64),
        rows[:, 8:12].copy().view('<u4').ravel().astype(np.int64),
        rows[:, start:start + 8 * (p.stop - p.start)].copy().view('<f8'))


_FORMAT_ITEM = re.compile(r'(\d*)([a-zA-Z?])')
_NUMPY_TYPES = {'b': 'i1', 'B': 'u1', 'h': '<i2', 'H': '<u2', 'i': '<i4', 'I': '<u4',
                'q': '<i8', 'Q': '<u8', 'd': '<f8'}
_row_dtypes: dict[str, np.dtype] = {}


def _field_offsets(fmt: str) -> list[tuple[int, int, str]]:
    """Return (offset, size, code) of each value a little-endian struct of ``fmt`` packs."""
    offsets, at = [], 0
    for count, code in _FORMAT_ITEM.findall(fmt):
        repeat = int(count) if count else 1
        if code == 'x':
            at += repeat
        elif code == 's':
            offsets.append((at, repeat, code))
            at += repeat
        else:
            size = struct.calcsize('<' + code)
            offsets += [(at + i * size, size, code) for i in range(repeat)]
            at += repeat * size
    return offsets


def row_dtype(layout: struct.Struct) -> np.dtype:
    """Return the numpy structured type of one ``layout`` message: fields f0, f1, ... packed."""
    dtype = _row_dtypes.get(layout.format)
    if dtype is None:
        offsets = _field_offsets(layout.format)
        dtype = np.dtype({'names': [f'f{i}' for i in range(len(offsets))],
                          'formats': [f'S{n}' if code == 's' else _NUMPY_TYPES[code]
                                      for _, n, code in offsets],
                          'offsets': [at for at, _, _ in offsets], 'itemsize': layout.size})
        if len(_row_dtypes) >= _CACHE_LIMIT:
            _row_dtypes.clear()
        _row_dtypes[layout.format] = dtype
    return dtype


def pack_rows(layout: struct.Struct, count: int, *args) -> np.ndarray:
    """
    Return ``count`` messages of ``layout`` as a structured array (:func:`row_dtype`).

    Row i holds the bytes of ``layout.pack(*args)`` with each array argument's i-th value in
    place of the array (a scalar argument is the same in every row).
    """
    rows = np.zeros(count, row_dtype(layout))
    for name, arg in zip(rows.dtype.names, args, strict=True):
        rows[name] = arg
    return rows


def _parse_pose_stamped(cur: _In) -> PoseStamped:
    header = cur.header()
    cur.align(8)
    v = struct.unpack_from('<7d', cur.data, cur.pos)
    return PoseStamped(header, Pose(Point(*v[:3]), Quaternion(*v[3:])))


def decode_pose_stamped(data) -> PoseStamped:
    """geometry_msgs/msg/PoseStamped from CDR bytes."""
    return _decode('geometry_msgs/msg/PoseStamped', _parse_pose_stamped, data)


def _parse_wrench_stamped(cur: _In) -> WrenchStamped:
    header = cur.header()
    cur.align(8)
    v = struct.unpack_from('<6d', cur.data, cur.pos)
    return WrenchStamped(header, Wrench(Vector3(*v[:3]), Vector3(*v[3:])))


def decode_wrench_stamped(data) -> WrenchStamped:
    """geometry_msgs/msg/WrenchStamped from CDR bytes."""
    return _decode('geometry_msgs/msg/WrenchStamped', _parse_wrench_stamped, data)


def decode_float64(data) -> float:
    """std_msgs/msg/Float64 from CDR bytes: the value."""
    return _decode('std_msgs/msg/Float64', lambda cur: struct.unpack_from('<d', cur.data, 4)[0],
                   data)


def decode_clock(data) -> Time:
    """rosgraph_msgs/msg/Clock from CDR bytes."""
    return _decode('rosgraph_msgs/msg/Clock', lambda cur: Time(*_STAMP.unpack_from(cur.data, 4)),
                   data)


def _parse_diagnostic_array(cur: _In) -> DiagnosticArray:
    header = cur.header()
    status = []
    for _ in range(cur.u32()):
        level = cur.data[cur.pos]
        cur.pos += 1
        name, message, hardware_id = cur.string(), cur.string(), cur.string()
        values = tuple(KeyValue(cur.string(), cur.string()) for _ in range(cur.u32()))
        status.append(DiagnosticStatus(level, name, message, hardware_id, values))
    return DiagnosticArray(header, tuple(status))


def decode_diagnostic_array(data) -> DiagnosticArray:
    """diagnostic_msgs/msg/DiagnosticArray from CDR bytes."""
    return _decode('diagnostic_msgs/msg/DiagnosticArray', _parse_diagnostic_array, data)
