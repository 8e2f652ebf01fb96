# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
rosbag2-compatible (Jazzy, MCAP storage) bag writer on top of ``mcap``'s Writer.

What rosbag2's MCAP storage plugin writes, and so what ``ros2 bag info/play``, Foxglove and
PlotJuggler expect: profile ``ros2``; one 'ros2msg' schema per type named ``pkg/msg/Type`` holding
the complete definition (``msg_schemas/``); 'cdr' channels whose metadata holds
``offered_qos_profiles`` (Jazzy YAML, see :mod:`.qos_yaml`) and ``topic_type_hash``; messages
with the caller's log and publish times (never the wall clock, so equal inputs give equal bytes);
on close, the ``rosbag2`` metadata record with ``serialized_metadata``, the bag's metadata.yaml
content (version 9). No rclpy.
"""
from __future__ import annotations

from dataclasses import dataclass
import json
from pathlib import Path
import re
import struct

import mcap
from mcap.records import MessageIndex
from mcap.writer import CompressionType, Writer
from softfinger_ros.contract import DEFAULT_OFFER, QosSpec
from softfinger_ros.io import msg_schemas
from softfinger_ros.io.qos_yaml import dump_profiles
import yaml


LIBRARY = f'softfinger_ros; mcap {mcap.__version__}'
COMPRESSIONS = {'none': CompressionType.NONE, 'zstd': CompressionType.ZSTD,
                'lz4': CompressionType.LZ4}
METADATA_VERSION = 9
ROS_DISTRO = 'jazzy'


_MESSAGE_RECORD = struct.Struct('<BQHIQQ')     # opcode, length, channel, sequence, log, publish
LEAN_MCAP_VERSIONS = ('1.6.0',)   # mcap versions whose Writer internals _McapWriter was checked on
_PRIVATE_STATE = ('_Writer__chunk_builder', '_Writer__statistics', '_Writer__chunk_size',
                  '_Writer__finalize_chunk')


class _McapWriter(Writer):
    """
    mcap's Writer with a leaner ``add_message`` for chunked files.

    The stock one costs about 4.5 us per message (a record object and ten small writes), which
    was half of ``process``'s time. This one does exactly the same bookkeeping (statistics, the
    chunk's time range and message index) and appends the record in one write; a test checks
    that both produce the same bytes. It relies on the Writer's private state, so it is used only
    with the mcap versions of :data:`LEAN_MCAP_VERSIONS` (``lean`` is False otherwise, e.g. with
    an apt or rosdep mcap): any other version gets the stock, public ``Writer.add_message``.
    """

    lean = mcap.__version__ in LEAN_MCAP_VERSIONS

    def start(self, *args, **kwargs) -> None:
        super().start(*args, **kwargs)
        builder = getattr(self, '_Writer__chunk_builder', None)
        self.lean = (type(self).lean and all(hasattr(self, name) for name in _PRIVATE_STATE)
                     and hasattr(getattr(builder, 'record_writer', None), '_buffer'))

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int,
                    sequence: int = 0) -> None:
        builder = self._Writer__chunk_builder if self.lean else None
        if builder is None:
            return super().add_message(channel_id, log_time, data, publish_time, sequence)
        stats = self._Writer__statistics
        if stats.message_count == 0 or log_time < stats.message_start_time:
            stats.message_start_time = log_time
        if log_time > stats.message_end_time:
            stats.message_end_time = log_time
        stats.channel_message_counts[channel_id] += 1
        stats.message_count += 1
        if builder.num_messages == 0 or log_time < builder.message_start_time:
            builder.message_start_time = log_time
        if log_time > builder.message_end_time:
            builder.message_end_time = log_time
        index = builder.message_indices.get(channel_id)
        if index is None:
            index = builder.message_indices[channel_id] = MessageIndex(channel_id=channel_id,
                                                                       records=[])
        buffer = builder.record_writer._buffer
        index.records.append((log_time, buffer.tell()))
        builder.num_messages += 1
        buffer.write(_MESSAGE_RECORD.pack(0x05, 22 + len(data), channel_id, sequence, log_time,
                                          publish_time))
        buffer.write(data)
        if buffer.tell() > self._Writer__chunk_size:
            self._Writer__finalize_chunk()


def _scalar(text: str) -> str:
    """
    Return a YAML scalar: plain when unambiguous, else double-quoted.

    The double-quoted form is a JSON string (JSON strings are valid YAML).
    """
    if re.fullmatch(r'[A-Za-z_/][A-Za-z0-9_./-]*', text) and yaml.safe_load(text) == text:
        return text
    return json.dumps(text)


@dataclass
class _Topic:
    name: str
    type_name: str
    channel_id: int
    profiles: tuple[QosSpec, ...]
    type_hash: str
    count: int = 0


class BagWriter:
    """
    Writes one MCAP file; use as a context manager or call :meth:`close`.

    Topics are added with :meth:`add_topic` (any time before their first message). Times are
    integer nanoseconds; ``publish_time`` defaults to ``log_time``. ``file_name`` is the name the
    rosbag2 metadata gives the file (default: ``path``'s; another when writing to a temporary).
    """

    def __init__(self, path: str | Path, compression: str = 'zstd',
                 chunk_size: int = 1 << 20, file_name: str | None = None):
        if compression not in COMPRESSIONS:
            raise ValueError(f'compression must be one of {sorted(COMPRESSIONS)}, '
                             f'got {compression!r}')
        self.path = Path(path)
        self.file_name = self.path.name if file_name is None else file_name
        self._file = open(self.path, 'wb')
        self._mcap = _McapWriter(self._file, chunk_size=chunk_size,
                                 compression=COMPRESSIONS[compression])
        self._mcap.start(profile='ros2', library=LIBRARY)
        self._schema_ids: dict[str, int] = {}
        self._topics: dict[str, _Topic] = {}
        self._start: int | None = None
        self._end = 0
        self._count = 0
        self.closed = False

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def message_count(self) -> int:
        return self._count

    def add_topic(self, topic: str, type_name: str,
                  profiles: tuple[QosSpec, ...] | list[QosSpec] = (DEFAULT_OFFER,),
                  definition: str | None = None, type_hash: str | None = None) -> int:
        """
        Register ``topic`` of ``type_name``; returns the channel id.

        ``definition`` (complete ros2msg text) and ``type_hash`` default to the bundled ones.
        """
        if topic in self._topics:
            raise ValueError(f'topic {topic} already added')
        schema_id = self._schema_ids.get(type_name)
        if schema_id is None:
            text = msg_schemas.definition(type_name) if definition is None else definition
            schema_id = self._mcap.register_schema(type_name, 'ros2msg', text.encode())
            self._schema_ids[type_name] = schema_id
        type_hash = msg_schemas.TYPE_HASHES.get(type_name, '') if type_hash is None else type_hash
        channel_id = self._mcap.register_channel(
            topic, 'cdr', schema_id,
            {'offered_qos_profiles': dump_profiles(list(profiles)), 'topic_type_hash': type_hash})
        self._topics[topic] = _Topic(topic, type_name, channel_id, tuple(profiles), type_hash)
        return channel_id

    def has_topic(self, topic: str) -> bool:
        return topic in self._topics

    def count(self, topic: str) -> int:
        """Messages written on ``topic`` so far."""
        return self._topics[topic].count

    def write(self, topic: str, data: bytes, log_time: int,
              publish_time: int | None = None) -> None:
        """One CDR message on ``topic``."""
        entry = self._topics[topic]
        self._mcap.add_message(entry.channel_id, log_time, data,
                               log_time if publish_time is None else publish_time)
        entry.count += 1
        self._count += 1
        if self._start is None or log_time < self._start:
            self._start = log_time
        if log_time > self._end:
            self._end = log_time

    def flush(self) -> None:
        """Write the chunk in progress to disk (a crash then loses nothing written so far)."""
        self._mcap.flush()

    def close(self) -> None:
        """Write the ``rosbag2`` metadata record and the summary, and close the file."""
        if self.closed:
            return
        self.closed = True
        self._mcap.flush()
        self._mcap.add_metadata('rosbag2', {'serialized_metadata': self.serialized_metadata()})
        self._mcap.finish()
        self._file.close()

    def serialized_metadata(self) -> str:
        """
        Return the bag's metadata.yaml content (rosbag2 ``BagMetadata``, version 9).

        The text is laid out as yaml-cpp emits it.
        """
        start = self._start or 0
        duration = self._end - start if self._count else 0
        name = self.file_name
        lines = [f'version: {METADATA_VERSION}', 'storage_identifier: mcap',
                 'duration:', f'  nanoseconds: {duration}',
                 'starting_time:', f'  nanoseconds_since_epoch: {start}',
                 f'message_count: {self._count}']
        if self._topics:
            lines.append('topics_with_message_count:')
            for entry in self._topics.values():
                lines += ['  - topic_metadata:',
                          f'      name: {_scalar(entry.name)}',
                          f'      type: {_scalar(entry.type_name)}',
                          '      serialization_format: cdr']
                if entry.profiles:
                    lines.append('      offered_qos_profiles:')
                    lines.append(dump_profiles(list(entry.profiles), indent='        '))
                else:
                    lines.append('      offered_qos_profiles: []')
                lines += [f'      type_description_hash: {_scalar(entry.type_hash)}',
                          f'    message_count: {entry.count}']
        else:
            lines.append('topics_with_message_count: []')
        lines += ['compression_format: ""', 'compression_mode: ""',
                  'relative_file_paths:', f'  - {_scalar(name)}',
                  'files:', f'  - path: {_scalar(name)}',
                  '    starting_time:', f'      nanoseconds_since_epoch: {start}',
                  '    duration:', f'      nanoseconds: {duration}',
                  f'    message_count: {self._count}',
                  'custom_data: ~', f'ros_distro: {ROS_DISTRO}']
        return '\n'.join(lines)
