# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
rosbag2-compatible (Jazzy, MCAP storage) bag writer, with an MCAP chunk writer of its own.

What rosbag2's MCAP storage plugin writes, and so what ``ros2 bag info/play``, Foxglove and
PlotJuggler expect: profile ``ros2``; one 'ros2msg' schema per type named ``pkg/msg/Type`` holding
the complete definition (``msg_schemas/``); 'cdr' channels whose metadata holds
``offered_qos_profiles`` (Jazzy YAML, see :mod:`.qos_yaml`) and ``topic_type_hash``; messages
with the caller's log and publish times (never the wall clock, so equal inputs give equal bytes);
on close, the ``rosbag2`` metadata record with ``serialized_metadata``, the bag's metadata.yaml
content (version 9). No rclpy.

:class:`McapWriter` lays the file out record for record as the public ``mcap.writer.Writer``
(mcap 1.6, its defaults: chunked, every index, summary with repeated schemas and channels,
statistics and summary offsets, chunk and summary CRCs, no data-section CRC) does, which a test
checks byte for byte; it is its own because that Writer costs about 4.5 us per message, half of
``softfinger process``'s time (docs/benchmarks.md). A finished chunk is compressed and written
by one background thread (zstd and lz4 release the GIL) while the next ones fill.
"""
from __future__ import annotations

from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from enum import StrEnum
import math
from pathlib import Path
import struct
import time
from typing import BinaryIO, Sequence
import zlib

import numpy as np

from softfinger_ros.contract import DEFAULT_OFFER, QosSpec
from softfinger_ros.io import msg_schemas
from softfinger_ros.io.bounded_input import check_output
from softfinger_ros.io.qos_yaml import dump_profiles
import yaml


LIBRARY = 'softfinger_ros'


class Compression(StrEnum):
    """The chunk compression of a bag; the value is the option's text (``--compression``)."""

    ZSTD = 'zstd'
    LZ4 = 'lz4'
    NONE = 'none'


COMPRESSIONS = tuple(c.value for c in Compression)
METADATA_VERSION = 9
ROS_DISTRO = 'jazzy'

MAGIC = b'\x89MCAP0\r\n'
(OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_MESSAGE_INDEX,
 OP_CHUNK_INDEX, OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX, OP_SUMMARY_OFFSET,
 OP_DATA_END) = (0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x0B, 0x0C, 0x0D, 0x0E, 0x0F)
ATTACHMENT_INDEX = 0x0A      # an empty group of the summary, as mcap's Writer lists it

PENDING_CHUNKS = 2      # chunks handed to the writing thread before the next one waits
_OP_LEN = struct.Struct('<BQ')
_MESSAGE = struct.Struct('<BQHIQQ')      # opcode, length, channel, sequence, log, publish time
_U16, _U32, _U64 = struct.Struct('<H'), struct.Struct('<I'), struct.Struct('<Q')
_MESSAGE_HEAD = np.dtype([('opcode', 'u1'), ('length', '<u8'), ('channel', '<u2'),
                          ('sequence', '<u4'), ('log', '<u8'), ('publish', '<u8')])


def _record(opcode: int, *parts: bytes) -> bytes:
    body = b''.join(parts)
    return _OP_LEN.pack(opcode, len(body)) + body


def _string(text: str) -> bytes:
    raw = text.encode()
    return _U32.pack(len(raw)) + raw


def _string_map(items: dict[str, str]) -> bytes:
    body = b''.join(_string(k) + _string(v) for k, v in items.items())
    return _U32.pack(len(body)) + body


def _compress(compression: str, data: bytes) -> bytes:
    """Return ``data`` compressed as mcap's Writer compresses a chunk (library defaults)."""
    if compression == 'zstd':
        import zstandard
        return zstandard.compress(data)
    if compression == 'lz4':
        import lz4.frame
        return lz4.frame.compress(data)
    return data


class MessageRows:
    """
    Rows of messages, one on each of ``channel_ids`` per row, as MCAP message records.

    Row i is ``payloads[k][i]`` (structured arrays of fixed-size messages, such as
    ``cdr.pack_rows`` returns) on ``channel_ids[k]``, logged and published at ``log_times[i]``,
    sequence 0, for :meth:`McapWriter.add_rows`.
    """

    def __init__(self, channel_ids: Sequence[int], payloads: Sequence[np.ndarray], log_times):
        self.channel_ids = tuple(channel_ids)
        self.log_times = np.asarray(log_times, dtype=np.int64)
        count = len(self.log_times)
        fields, starts, at = [], [], 0
        for k, payload in enumerate(payloads):
            if len(payload) != count:
                raise ValueError(f'payload {k} has {len(payload)} rows, not {count}')
            fields += [(f'h{k}', _MESSAGE_HEAD), (f'm{k}', f'V{payload.dtype.itemsize}')]
            starts.append(at)
            at += _MESSAGE.size + payload.dtype.itemsize
        self.row_size = at
        self.record_starts = np.asarray(starts, dtype=np.int64)
        self.record_ends = np.append(self.record_starts[1:], at)
        records = np.empty(count, np.dtype(fields))
        for k, (channel_id, payload) in enumerate(zip(self.channel_ids, payloads, strict=True)):
            head = records[f'h{k}']
            head['opcode'], head['length'] = OP_MESSAGE, 22 + payload.dtype.itemsize
            head['channel'], head['sequence'] = channel_id, 0
            head['log'] = head['publish'] = self.log_times
            records[f'm{k}'] = np.ascontiguousarray(payload).view(f'V{payload.dtype.itemsize}')
        self.data = memoryview(records.tobytes())
        # the message index entries (log time, offset in data) of each channel's messages
        self.index_pairs = np.empty((len(self.channel_ids), count, 2), dtype=np.int64)
        self.index_pairs[:, :, 0] = self.log_times
        self.index_pairs[:, :, 1] = (np.arange(count, dtype=np.int64) * self.row_size
                                     + self.record_starts[:, None])

    def __len__(self) -> int:
        return len(self.log_times)

    def message_start(self, message: int) -> int:
        """Return where message ``message`` (row-major: row * channels + k) starts in data."""
        row, k = divmod(message, len(self.channel_ids))
        return row * self.row_size + int(self.record_starts[k])

    def message_end(self, message: int) -> int:
        row, k = divmod(message, len(self.channel_ids))
        return row * self.row_size + int(self.record_ends[k])

    def message_ends(self, first: int, stop: int) -> np.ndarray:
        """Return the ends in data of messages ``first`` to ``stop``."""
        per_row = len(self.channel_ids)
        rows = np.arange(first // per_row, (stop - 1) // per_row + 1, dtype=np.int64)
        ends = (rows[:, None] * self.row_size + self.record_ends).ravel()
        offset = first % per_row
        return ends[offset:offset + stop - first]


class McapWriter:
    """
    A chunked, indexed MCAP file on ``stream``: header, chunks, metadata, summary, footer.

    Schemas and channels go into the chunk in progress (a chunk is written only once it holds a
    message, as mcap's Writer does), every chunk is followed by its message indexes, and
    :meth:`finish` writes the data end, the summary (schemas, channels, statistics, chunk
    indexes, the empty attachment indexes, metadata indexes, summary offsets) and the footer.
    ``compression`` is 'zstd', 'lz4' or 'none'.
    """

    def __init__(self, stream: BinaryIO, chunk_size: int = 1 << 20, compression: str = 'zstd',
                 profile: str = 'ros2', library: str = LIBRARY):
        if compression not in COMPRESSIONS:
            raise ValueError(f'compression must be one of {list(COMPRESSIONS)}, '
                             f'got {compression!r}')
        self._stream = stream
        self._chunk_size = chunk_size
        self._compression = ('' if compression == Compression.NONE
                             else Compression(compression).value)   # the chunks' field
        self._chunk = bytearray()
        self._indexes: dict[int, list[int]] = {}    # channel id -> [log time, offset, ...]
        self._schemas: list[bytes] = []             # records, for the summary
        self._channels: list[bytes] = []
        self._chunk_indexes: list[bytes] = []
        self._metadata_indexes: list[bytes] = []
        self._counts: dict[int, int] = {}           # of written chunks, in first-message order
        self._start = self._end = 0                 # log times of written chunks
        self._chunk_count = self._metadata_count = 0
        self._pending: deque[Future] = deque()      # the chunks being compressed and written
        self._executor: ThreadPoolExecutor | None = None
        stream.write(MAGIC + _record(OP_HEADER, _string(profile), _string(library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Add a schema; return its id (1, 2, ...)."""
        schema_id = len(self._schemas) + 1
        record = _record(OP_SCHEMA, _U16.pack(schema_id), _string(name), _string(encoding),
                         _U32.pack(len(data)), data)
        self._schemas.append(record)
        self._chunk += record
        self._finish_full_chunk()
        return schema_id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str]) -> int:
        """Add a channel; return its id (1, 2, ...)."""
        channel_id = len(self._channels) + 1
        record = _record(OP_CHANNEL, struct.pack('<HH', channel_id, schema_id), _string(topic),
                         _string(message_encoding), _string_map(metadata))
        self._channels.append(record)
        self._chunk += record
        self._finish_full_chunk()
        return channel_id

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int,
                    sequence: int = 0) -> None:
        """Append a message to the chunk in progress (written once the chunk is full)."""
        chunk = self._chunk
        index = self._indexes.get(channel_id)
        if index is None:
            index = self._indexes[channel_id] = []
        index += (log_time, len(chunk))
        chunk += _MESSAGE.pack(OP_MESSAGE, 22 + len(data), channel_id, sequence, log_time,
                               publish_time)
        chunk += data
        if len(chunk) > self._chunk_size:
            self._finish_chunk()

    def add_rows(self, rows: MessageRows, start: int = 0, stop: int | None = None) -> None:
        """
        Append rows ``start`` to ``stop`` of ``rows``: as ``add_message`` in a loop, faster.

        The chunks end where ``add_message`` would end them, after the message that takes one
        past ``chunk_size`` (a test checks the bytes).
        """
        per_row = len(rows.channel_ids)
        first, end = start * per_row, (len(rows) if stop is None else stop) * per_row
        while first < end:                          # messages first .. end - 1 to add
            base = len(self._chunk) - rows.message_start(first)    # chunk offset of data[0]
            room = self._chunk_size - base
            last = end - 1
            if rows.message_end(last) > room:       # add_message would end the chunk earlier
                last = first + int(np.searchsorted(rows.message_ends(first, end), room,
                                                   side='right'))
            self._index_rows(rows, first, last + 1, base)
            self._chunk += rows.data[rows.message_start(first):rows.message_end(last)]
            first = last + 1
            if len(self._chunk) > self._chunk_size:
                self._finish_chunk()

    def _index_rows(self, rows: MessageRows, first: int, stop: int, base: int) -> None:
        """Add messages ``first`` to ``stop`` of ``rows`` to the message indexes."""
        indexes, per_row = self._indexes, len(rows.channel_ids)
        row_first, row_stop = first // per_row, (stop - 1) // per_row + 1
        pairs = rows.index_pairs[:, row_first:row_stop] + (0, base)
        if first % per_row == 0 and stop % per_row == 0:    # whole rows: one list per channel
            entries = zip(rows.channel_ids, pairs.reshape(per_row, -1).tolist())
        else:
            entries = []
            for step in range(min(per_row, stop - first)):
                k = (first + step) % per_row
                # this channel's messages among first .. stop - 1: rows from the one of message
                # first + step, every row up to the one of its last message
                row_start = (first + step) // per_row - row_first
                row_end = (stop - 1 - k) // per_row + 1 - row_first
                entries.append((rows.channel_ids[k], pairs[k, row_start:row_end].ravel().tolist()))
        for channel_id, entry in entries:
            index = indexes.get(channel_id)
            if index is None:
                index = indexes[channel_id] = []
            index += entry

    def message_count(self, channel_id: int | None = None) -> int:
        """Return the messages added so far, on ``channel_id`` or on all channels."""
        if channel_id is not None:
            return (self._counts.get(channel_id, 0)
                    + len(self._indexes.get(channel_id, ())) // 2)
        return sum(self._counts.values()) + sum(map(len, self._indexes.values())) // 2

    def time_range(self) -> tuple[int, int]:
        """Return the smallest and largest log time added so far ((0, 0) without messages)."""
        times = [t for index in self._indexes.values() for t in (min(index[::2]),
                                                                 max(index[::2]))]
        if self._counts:
            times += [self._start, self._end]
        return (min(times), max(times)) if times else (0, 0)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write a Metadata record (the chunk in progress stays open, as with mcap's Writer)."""
        self._wait()
        offset = self._stream.tell()
        record = _record(OP_METADATA, _string(name), _string_map(data))
        self._stream.write(record)
        self._metadata_count += 1
        self._metadata_indexes.append(_record(OP_METADATA_INDEX, _U64.pack(offset),
                                              _U64.pack(len(record)), _string(name)))

    def flush(self) -> None:
        """Write the chunk in progress (if it holds a message) and flush the stream."""
        self._finish_chunk()
        self._wait()
        self._stream.flush()

    def finish(self) -> None:
        """Write the last chunk, the data end record, the summary and the footer."""
        self._finish_chunk()
        self._wait()
        if self._executor is not None:
            self._executor.shutdown()
        stream = self._stream
        stream.write(_record(OP_DATA_END, _U32.pack(0)))
        summary_start = stream.tell()
        counts = self._counts
        start, end = self._start, self._end
        statistics = _record(
            OP_STATISTICS,
            struct.pack('<QHIIIIQQ', sum(counts.values()), len(self._schemas),
                        len(self._channels), 0, self._metadata_count, self._chunk_count,
                        start, end),
            _U32.pack(10 * len(counts)),
            b''.join(struct.pack('<HQ', channel_id, n) for channel_id, n in counts.items()))
        groups = [(OP_SCHEMA, self._schemas), (OP_CHANNEL, self._channels),
                  (OP_STATISTICS, [statistics]), (OP_CHUNK_INDEX, self._chunk_indexes),
                  (ATTACHMENT_INDEX, []), (OP_METADATA_INDEX, self._metadata_indexes)]
        summary, offsets = bytearray(), bytearray()
        for opcode, records in groups:
            group_start = len(summary)
            for record in records:
                summary += record
            offsets += _record(OP_SUMMARY_OFFSET, struct.pack(
                '<BQQ', opcode, summary_start + group_start, len(summary) - group_start))
        offsets_start = summary_start + len(summary)
        summary += offsets
        footer_head = struct.pack('<BQQQ', OP_FOOTER, 20, summary_start, offsets_start)
        crc = zlib.crc32(footer_head, zlib.crc32(summary))
        stream.write(summary)
        stream.write(footer_head + _U32.pack(crc) + MAGIC)

    def _finish_full_chunk(self) -> None:
        if len(self._chunk) > self._chunk_size:
            self._finish_chunk()

    def _finish_chunk(self) -> None:
        """Hand the chunk in progress, if it holds a message, to the writing thread."""
        indexes = self._indexes
        if not indexes:
            return
        records, self._chunk, self._indexes = self._chunk, bytearray(), {}    # records: as is
        start = min(min(index[::2]) for index in indexes.values())
        end = max(max(index[::2]) for index in indexes.values())
        first = self._chunk_count == 0
        self._start = start if first else min(start, self._start)
        self._end = max(end, self._end)
        counts = self._counts
        for channel_id, index in indexes.items():
            counts[channel_id] = counts.get(channel_id, 0) + len(index) // 2
        self._chunk_count += 1
        self._wait(keep=PENDING_CHUNKS - 1)
        if self._executor is None:
            self._executor = ThreadPoolExecutor(max_workers=1,
                                                thread_name_prefix='mcap-chunk-writer')
        self._pending.append(self._executor.submit(self._write_chunk, records, indexes, start,
                                                   end))

    def _write_chunk(self, records: bytearray, indexes: dict[int, list[int]], start: int,
                     end: int) -> None:
        """Compress and write one chunk and its message indexes; note its chunk index."""
        compression = self._compression
        data = _compress(compression, records)
        stream = self._stream
        chunk_start = stream.tell()
        head = struct.pack('<QQQI', start, end, len(records), zlib.crc32(records))
        chunk = _record(OP_CHUNK, head, _string(compression), _U64.pack(len(data)), data)
        stream.write(chunk)
        index_start = chunk_start + len(chunk)
        index_records, offsets = [], []
        position = index_start
        for channel_id, index in indexes.items():
            record = _record(OP_MESSAGE_INDEX, _U16.pack(channel_id),
                             _U32.pack(8 * len(index)), struct.pack(f'<{len(index)}Q', *index))
            offsets.append(struct.pack('<HQ', channel_id, position))
            position += len(record)
            index_records.append(record)
        stream.write(b''.join(index_records))
        self._chunk_indexes.append(_record(
            OP_CHUNK_INDEX, struct.pack('<QQQQ', start, end, chunk_start, len(chunk)),
            _U32.pack(10 * len(offsets)), *offsets, _U64.pack(position - index_start),
            _string(compression), struct.pack('<QQ', len(data), len(records))))

    def _wait(self, keep: int = 0) -> None:
        """Wait until ``keep`` chunks at most are being written (raising what writing raised)."""
        pending = self._pending
        while len(pending) > keep:
            pending.popleft().result()

    def abandon(self) -> None:
        """Stop the writing thread without finishing the file (after a failure)."""
        try:
            self._wait()
        finally:
            if self._executor is not None:
                self._executor.shutdown()


class _YamlCppQuotes(yaml.SafeDumper):
    """``yaml.safe_dump``'s emitter; a scalar it would quote is double-quoted, as by yaml-cpp."""

    def choose_scalar_style(self):
        style = super().choose_scalar_style()
        return '"' if style == "'" else style


def _scalar(text: str) -> str:
    """Return a YAML scalar of metadata.yaml: plain when unambiguous, else double-quoted."""
    dumped = yaml.dump(str(text), Dumper=_YamlCppQuotes, width=math.inf, allow_unicode=True)
    return dumped.removesuffix('\n...\n').removesuffix('\n')


@dataclass
class _Topic:
    name: str
    type_name: str
    channel_id: int
    profiles: tuple[QosSpec, ...]
    type_hash: str


class BagWriter:
    """
    Writes one MCAP file; use as a context manager or call :meth:`close`.

    Topics are added with :meth:`add_topic` (any time before their first message). Times are
    integer nanoseconds; ``publish_time`` defaults to ``log_time``. ``file_name`` is the name the
    rosbag2 metadata gives the file (default: ``path``'s; another when writing to a temporary).
    ``flush_period`` [s]: a chunk ends by time as well as by size, :meth:`write` flushes it
    once that long has passed since the last flush (a recording then loses at most that much
    when killed); None (writing from data): by size only.
    """

    def __init__(self, path: str | Path, compression: str = 'zstd',
                 chunk_size: int = 1 << 20, file_name: str | None = None,
                 flush_period: float | None = None):
        if compression not in COMPRESSIONS:
            raise ValueError(f'compression must be one of {sorted(COMPRESSIONS)}, '
                             f'got {compression!r}')
        self.path = Path(path)
        self.file_name = self.path.name if file_name is None else file_name
        check_output(self.path)     # never a device, FIFO or socket (Refused)
        self._file = open(self.path, 'wb')
        self._mcap = McapWriter(self._file, chunk_size=chunk_size, compression=compression)
        self._schema_ids: dict[str, int] = {}
        self._topics: dict[str, _Topic] = {}
        self._channel_ids: dict[str, int] = {}
        self.closed = False
        self._flush_period = flush_period
        self._flush_due = time.monotonic() + (flush_period or 0.0)
        # add_message(channel id from add_topic, log_time, data, publish_time): write's fast path
        self.add_message = self._mcap.add_message

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def message_count(self) -> int:
        return self._mcap.message_count()

    def add_topic(self, topic: str, type_name: str,
                  profiles: tuple[QosSpec, ...] | list[QosSpec] = (DEFAULT_OFFER,),
                  definition: str | None = None, type_hash: str | None = None) -> int:
        """
        Register ``topic`` of ``type_name``; return the channel id.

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
        self._channel_ids[topic] = channel_id
        return channel_id

    def has_topic(self, topic: str) -> bool:
        return topic in self._topics

    def count(self, topic: str) -> int:
        """Return the messages written on ``topic`` so far."""
        return self._mcap.message_count(self._topics[topic].channel_id)

    def write(self, topic: str, data: bytes, log_time: int,
              publish_time: int | None = None) -> None:
        """Write one CDR message on ``topic`` (flushed when ``flush_period`` has passed)."""
        self._mcap.add_message(self._channel_ids[topic], log_time, data,
                               log_time if publish_time is None else publish_time)
        if self._flush_period is not None:
            self.flush_if_due()

    def flush_if_due(self) -> None:
        """Flush when ``flush_period`` has passed since the last flush."""
        if self._flush_period is not None and time.monotonic() >= self._flush_due:
            self.flush()

    def message_rows(self, topics: Sequence[str], payloads: Sequence, log_times) -> MessageRows:
        """
        Return rows of messages, one on each of ``topics`` per row, for :meth:`write_rows`.

        ``payloads[k]`` holds the messages on ``topics[k]`` (``cdr.pack_rows``), or None for
        none on this topic.
        """
        pairs = [(self._channel_ids[topic], payload)
                 for topic, payload in zip(topics, payloads, strict=True) if payload is not None]
        return MessageRows([channel for channel, _ in pairs], [payload for _, payload in pairs],
                           log_times)

    def write_rows(self, rows: MessageRows, start: int = 0, stop: int | None = None) -> None:
        """Write rows ``start`` to ``stop`` of ``rows`` (``McapWriter.add_rows``)."""
        self._mcap.add_rows(rows, start, stop)

    def flush(self) -> None:
        """Write the chunk in progress to disk (a crash then loses nothing written so far)."""
        self._mcap.flush()
        if self._flush_period is not None:
            self._flush_due = time.monotonic() + self._flush_period

    def close(self) -> None:
        """Write the ``rosbag2`` metadata record and the summary, and close the file."""
        if self.closed:
            return
        self.closed = True
        try:
            self._mcap.flush()
            self._mcap.add_metadata('rosbag2',
                                    {'serialized_metadata': self.serialized_metadata()})
            self._mcap.finish()
        except BaseException:
            self._mcap.abandon()
            raise
        finally:
            self._file.close()

    def serialized_metadata(self) -> str:
        """
        Return the bag's metadata.yaml content (rosbag2 ``BagMetadata``, version 9).

        The text is laid out as yaml-cpp emits it.
        """
        count = self.message_count
        start, end = self._mcap.time_range()
        duration = end - start if count else 0
        name = self.file_name
        lines = [f'version: {METADATA_VERSION}', 'storage_identifier: mcap',
                 'duration:', f'  nanoseconds: {duration}',
                 'starting_time:', f'  nanoseconds_since_epoch: {start}',
                 f'message_count: {count}']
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
                          f'    message_count: {self._mcap.message_count(entry.channel_id)}']
        else:
            lines.append('topics_with_message_count: []')
        lines += ['compression_format: ""', 'compression_mode: ""',
                  'relative_file_paths:', f'  - {_scalar(name)}',
                  'files:', f'  - path: {_scalar(name)}',
                  '    starting_time:', f'      nanoseconds_since_epoch: {start}',
                  '    duration:', f'      nanoseconds: {duration}',
                  f'    message_count: {count}',
                  'custom_data: ~', f'ros_distro: {ROS_DISTRO}']
        return '\n'.join(lines)
