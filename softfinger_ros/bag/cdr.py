"""Hand-written little-endian CDR (XCDR1, ROS 2's 'cdr') for the few fixed message types.

Much faster than a generic decoder; the tests check every function against mcap-ros2-support's
generic encoder/decoder and against rclpy's serialisation. Alignment is relative to the byte after
the 4-byte encapsulation header. Stamps are (sec: int32, nanosec: uint32) pairs.
"""
from __future__ import annotations

import struct
from typing import NamedTuple, Sequence

ENCAPSULATION = b"\x00\x01\x00\x00"   # CDR_LE, no options
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_F64 = struct.Struct("<d")
_POSE = struct.Struct("<7d")


class CdrError(ValueError):
    """A message that does not decode as the expected type."""


class JointState(NamedTuple):
    sec: int
    nanosec: int
    frame_id: str
    name: tuple[str, ...]
    position: tuple[float, ...]
    velocity: tuple[float, ...]
    effort: tuple[float, ...]


class PoseStamped(NamedTuple):
    sec: int
    nanosec: int
    frame_id: str
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]   # x, y, z, w


class KeyValue(NamedTuple):
    key: str
    value: str


class DiagnosticStatus(NamedTuple):
    level: int          # OK=0, WARN=1, ERROR=2, STALE=3
    name: str
    message: str
    hardware_id: str
    values: tuple[KeyValue, ...]


class DiagnosticArray(NamedTuple):
    sec: int
    nanosec: int
    frame_id: str
    status: tuple[DiagnosticStatus, ...]


class _Out:
    """Append-only CDR buffer (``pos`` counts from after the encapsulation header)."""

    __slots__ = ("buf",)

    def __init__(self) -> None:
        self.buf = bytearray(ENCAPSULATION)

    def align(self, size: int) -> None:
        pad = -(len(self.buf) - 4) % size
        if pad:
            self.buf += bytes(pad)

    def u32(self, value: int) -> None:
        self.align(4)
        self.buf += _U32.pack(value)

    def string(self, text: str) -> None:
        raw = text.encode()
        self.u32(len(raw) + 1)
        self.buf += raw
        self.buf.append(0)

    def header(self, sec: int, nanosec: int, frame_id: str) -> None:
        self.buf += _STAMP.pack(sec, nanosec)
        self.string(frame_id)

    def doubles(self, values: Sequence[float]) -> None:
        self.u32(len(values))
        if values:
            self.align(8)
            self.buf += struct.pack(f"<{len(values)}d", *values)


def encode_joint_state(sec: int, nanosec: int, frame_id: str, name: Sequence[str],
                       position: Sequence[float], velocity: Sequence[float] = (),
                       effort: Sequence[float] = ()) -> bytes:
    """sensor_msgs/msg/JointState."""
    out = _Out()
    out.header(sec, nanosec, frame_id)
    out.u32(len(name))
    for item in name:
        out.string(item)
    out.doubles(position)
    out.doubles(velocity)
    out.doubles(effort)
    return bytes(out.buf)


def encode_pose_stamped(sec: int, nanosec: int, frame_id: str,
                        position: Sequence[float], orientation: Sequence[float]) -> bytes:
    """geometry_msgs/msg/PoseStamped; ``orientation`` is (x, y, z, w)."""
    out = _Out()
    out.header(sec, nanosec, frame_id)
    out.align(8)
    out.buf += _POSE.pack(*position, *orientation)
    return bytes(out.buf)


def encode_float64(value: float) -> bytes:
    """std_msgs/msg/Float64."""
    return ENCAPSULATION + _F64.pack(value)


def encode_clock(sec: int, nanosec: int) -> bytes:
    """rosgraph_msgs/msg/Clock."""
    return ENCAPSULATION + _STAMP.pack(sec, nanosec)


def encode_diagnostic_array(sec: int, nanosec: int, frame_id: str,
                            status: Sequence[DiagnosticStatus]) -> bytes:
    """diagnostic_msgs/msg/DiagnosticArray."""
    out = _Out()
    out.header(sec, nanosec, frame_id)
    out.u32(len(status))
    for item in status:
        out.buf.append(item.level)          # byte: no alignment
        out.string(item.name)
        out.string(item.message)
        out.string(item.hardware_id)
        out.u32(len(item.values))
        for key, value in item.values:
            out.string(key)
            out.string(value)
    return bytes(out.buf)


class _In:
    """Cursor over a CDR message (positions are absolute; alignment is relative to byte 4)."""

    __slots__ = ("data", "pos")

    def __init__(self, data: bytes | memoryview, type_name: str) -> None:
        if len(data) < 4 or data[1] != 1:
            raise CdrError(f"not a little-endian CDR {type_name} (encapsulation {bytes(data[:4])!r})")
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
        size = self.u32()
        start = self.pos
        self.pos += size
        if size == 0 or self.pos > len(self.data):
            raise CdrError("string runs past the end of the message")
        return bytes(self.data[start:self.pos - 1]).decode()

    def header(self) -> tuple[int, int, str]:
        sec, nanosec = _STAMP.unpack_from(self.data, self.pos)
        self.pos += 8
        return sec, nanosec, self.string()

    def doubles(self) -> tuple[float, ...]:
        count = self.u32()
        if not count:
            return ()
        self.align(8)
        values = struct.unpack_from(f"<{count}d", self.data, self.pos)
        self.pos += 8 * count
        return values


def _decoding(type_name: str):
    def wrap(function):
        def decode(data: bytes | memoryview):
            try:
                return function(_In(data, type_name))
            except (struct.error, UnicodeDecodeError, IndexError) as exc:
                raise CdrError(f"malformed {type_name}: {exc}") from None
        decode.__name__ = function.__name__
        decode.__doc__ = f"{type_name} from CDR bytes."
        return decode
    return wrap


@_decoding("sensor_msgs/msg/JointState")
def decode_joint_state(cur: _In) -> JointState:
    sec, nanosec, frame_id = cur.header()
    name = tuple(cur.string() for _ in range(cur.u32()))
    return JointState(sec, nanosec, frame_id, name, cur.doubles(), cur.doubles(), cur.doubles())


@_decoding("geometry_msgs/msg/PoseStamped")
def decode_pose_stamped(cur: _In) -> PoseStamped:
    sec, nanosec, frame_id = cur.header()
    cur.align(8)
    values = _POSE.unpack_from(cur.data, cur.pos)
    return PoseStamped(sec, nanosec, frame_id, values[:3], values[3:])


@_decoding("std_msgs/msg/Float64")
def decode_float64(cur: _In) -> float:
    return _F64.unpack_from(cur.data, 4)[0]


@_decoding("rosgraph_msgs/msg/Clock")
def decode_clock(cur: _In) -> tuple[int, int]:
    return _STAMP.unpack_from(cur.data, 4)


@_decoding("diagnostic_msgs/msg/DiagnosticArray")
def decode_diagnostic_array(cur: _In) -> DiagnosticArray:
    sec, nanosec, frame_id = cur.header()
    status = []
    for _ in range(cur.u32()):
        level = cur.data[cur.pos]
        cur.pos += 1
        name, message, hardware_id = cur.string(), cur.string(), cur.string()
        values = tuple(KeyValue(cur.string(), cur.string()) for _ in range(cur.u32()))
        status.append(DiagnosticStatus(level, name, message, hardware_id, values))
    return DiagnosticArray(sec, nanosec, frame_id, tuple(status))
