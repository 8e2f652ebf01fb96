# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Streaming MCAP reader: file order, one chunk in memory at a time, errors naming the file.

Reads what any MCAP writer produces (rosbag2, Foxglove, ours): chunked or not, uncompressed,
zstd or lz4; a bag is one file or a ``ros2 bag record`` directory (:func:`bag_files`: its
``metadata.yaml`` and one or more split ``*.mcap`` files, read in turn as one bag). Only the data
section is read: the summary's copies of schemas and channels are skipped, and its CRC checked
(:attr:`BagReader.summary_problem`). Failures raise :class:`BagError` with a one-line message
naming the file (and the record and byte offset where it applies):

- not an MCAP file (bad magic);
- truncated (including mid-chunk): every complete message before the damage is yielded first,
  with whatever complete records the start of a cut chunk decompresses to (all of them for an
  uncompressed chunk; for zstd/lz4 those of its complete compressed blocks, none if the chunk
  is a single block), then the error is raised;
- a chunk whose CRC does not match (corrupted); a malformed record (e.g. a string that is not
  UTF-8);
- messages out of order (a log time earlier than the previous message's on the selected topics).

No rclpy.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
import re
import struct
from typing import Iterator, NamedTuple
import zlib


MAGIC = b'\x89MCAP0\r\n'
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = (0x01, 0x02, 0x03, 0x04,
                                                                     0x05, 0x06)
OP_METADATA, OP_DATA_END = 0x0C, 0x0F
RECORD_KINDS = {OP_HEADER: 'header', OP_FOOTER: 'footer', OP_SCHEMA: 'schema',
                OP_CHANNEL: 'channel', OP_MESSAGE: 'message', OP_CHUNK: 'chunk',
                OP_METADATA: 'metadata', OP_DATA_END: 'data end'}
MAX_RECORD = 1 << 31

_OP_LEN = struct.Struct('<BQ')
_U16 = struct.Struct('<H')
_U32 = struct.Struct('<I')
_MSG_HEAD = struct.Struct('<HIQQ')
_CHUNK_HEAD = struct.Struct('<QQQI')


class BagError(Exception):
    """A bag that cannot be read (the message names the file)."""


class BagTruncated(BagError):
    """The file ends early; everything before the damage was yielded."""


@dataclass(frozen=True)
class Schema:
    id: int  # noqa: A003 (the MCAP Schema record's field, read by other modules as .id)
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class Channel:
    id: int  # noqa: A003 (the MCAP Channel record's field, read by other modules as .id)
    topic: str
    message_encoding: str
    schema: Schema | None
    metadata: dict[str, str] = field(default_factory=dict)

    @property
    def type_name(self) -> str:
        return self.schema.name if self.schema else ''


class Message(NamedTuple):
    channel: Channel
    log_time: int
    publish_time: int
    data: memoryview


class _Malformed(struct.error):
    """A record that does not parse; ``kind`` names it (e.g. 'channel record')."""

    def __init__(self, kind: str, reason: str):
        super().__init__(reason)
        self.kind = kind


def _string(buf, pos: int) -> tuple[str, int]:
    (size,) = _U32.unpack_from(buf, pos)
    end = pos + 4 + size
    if end > len(buf):
        raise struct.error('string past end of record')
    try:
        return bytes(buf[pos + 4:end]).decode(), end
    except UnicodeDecodeError as exc:
        raise struct.error(f'string at offset {pos} is not UTF-8 ({exc.reason} at its byte '
                           f'{exc.start})') from None


def _natural_key(path: Path):
    """``bag_2.mcap`` before ``bag_10.mcap``, as rosbag2 numbers its split files."""
    return [int(part) if part.isdigit() else part for part in re.split(r'(\d+)', path.name)]


def bag_files(path: str | Path) -> list[Path]:
    """
    Return the MCAP files of a bag: ``path`` itself, or those of a ``ros2 bag record`` directory.

    For a directory: its ``metadata.yaml``'s ``relative_file_paths`` in order, or without one (a
    recording killed before writing it) its ``*.mcap`` files in split order. BagError when there
    are none.
    """
    path = Path(path)
    if not path.is_dir():
        return [path]
    metadata = path / 'metadata.yaml'
    if not metadata.is_file():
        files = sorted(path.glob('*.mcap'), key=_natural_key)
        if not files:
            raise BagError(f'{path}: a directory with neither metadata.yaml nor *.mcap files')
        return files
    import yaml
    try:
        info = yaml.safe_load(metadata.read_text(errors='replace'))['rosbag2_bagfile_information']
        storage, names = info.get('storage_identifier'), info['relative_file_paths']
        if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
            raise TypeError('relative_file_paths is not a list of file names')
    except (yaml.YAMLError, OSError, LookupError, TypeError, AttributeError) as exc:
        reason = ' '.join(str(exc).split())
        raise BagError(f'{metadata}: not a rosbag2 metadata.yaml ({reason})') from None
    if storage != 'mcap':
        raise BagError(f'{path}: storage {storage!r}, not mcap (only MCAP bags are read)')
    files = []
    for name in names:
        file = path / name
        if not file.is_file() and (path.parent / name).is_file():
            file = path.parent / name           # old rosbag2 wrote paths with the directory
        if not file.is_file():
            raise BagError(f'{metadata}: lists {name}, which is missing')
        files.append(file)
    return files


def _string_map(buf, pos: int) -> tuple[dict[str, str], int]:
    (size,) = _U32.unpack_from(buf, pos)
    pos += 4
    end = pos + size
    result = {}
    while pos < end:
        key, pos = _string(buf, pos)
        result[key], pos = _string(buf, pos)
    return result, end


def _decompress_prefix(compression: str, data: bytes) -> bytes:
    """As much of a cut chunk's records as can be decompressed (its complete blocks)."""
    if compression == '':
        return data
    try:
        if compression == 'zstd':
            import zstandard
            return zstandard.ZstdDecompressor().decompressobj().decompress(data)
        if compression == 'lz4':
            import lz4.frame
            return lz4.frame.LZ4FrameDecompressor().decompress(data)
    except Exception:       # a cut stream: keep nothing of this chunk
        pass
    return b''              # an unknown compression is never parsed as records


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == '':
        return data
    if compression == 'zstd':
        import zstandard
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == 'lz4':
        import lz4.frame
        return lz4.frame.decompress(data)
    raise ValueError(f'unsupported chunk compression {compression!r}')


class BagReader:
    """
    Reads one bag (a file or a rosbag2 directory) sequentially.

    ``messages()`` streams; the other attributes fill as it goes.

    ``channels`` holds the channels seen so far (a topic's channel in several split files is one
    channel, with the first file's id), ``metadata`` the Metadata records (name -> key/value map),
    ``profile`` and ``library`` the first header's, ``files`` the bag's MCAP files and ``file``
    the one being read. ``summary_problem`` says why a file's summary section was not trusted.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.files = bag_files(self.path)
        self.file = self.files[0]
        self.schemas: dict[int, Schema] = {}         # of the file being read, by its ids
        self.channels: dict[int, Channel] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.profile = ''
        self.library = ''
        self.summary_problem = ''
        self._file_channels: dict[int, Channel] = {}   # the file's channel id -> channel
        self._by_key: dict[tuple, Channel] = {}
        self._file = None
        for file in self.files:                         # fail early on a file that is not a bag
            self._open(file)
            self._file.close()
        self._open(self.files[0])

    def _open(self, file: Path) -> None:
        self.file = file
        try:
            self._file = open(file, 'rb')
        except OSError as exc:
            raise BagError(f'{file}: cannot open: {exc.strerror}') from None
        if self._file.read(8) != MAGIC:
            self._file.close()
            raise BagError(f'{file}: not an MCAP file (bad magic)')
        self._offset = 8
        self.schemas, self._file_channels = {}, {}

    def __enter__(self) -> 'BagReader':
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._file.close()

    @property
    def size(self) -> int:
        """Bytes of all the bag's files."""
        return sum(file.stat().st_size for file in self.files)

    def _fail(self, message: str, truncated: bool = False) -> BagError:
        cls = BagTruncated if truncated else BagError
        return cls(f'{self.file}: {message}')

    def messages(self, topics: set[str] | None = None, check_order: bool = True
                 ) -> Iterator[Message]:
        """
        Yield the messages in file order, optionally only those on ``topics``.

        BagError when the log times of those messages go backwards, unless ``check_order`` is
        False.
        """
        if not check_order:
            yield from (m for m in self._all_messages()
                        if topics is None or m.channel.topic in topics)
            return
        last_time = -1
        last_topic = ''
        for message in self._all_messages():
            channel = message.channel
            if topics is not None and channel.topic not in topics:
                continue
            if message.log_time < last_time:
                raise self._fail(f'messages out of order: {channel.topic} at log time '
                                 f'{message.log_time} ns comes after {last_topic} at '
                                 f'{last_time} ns')
            last_time, last_topic = message.log_time, channel.topic
            yield message

    def _all_messages(self) -> Iterator[Message]:
        for index, file in enumerate(self.files):
            if index:
                self._file.close()
                self._open(file)
            yield from self._file_messages()

    def _file_messages(self) -> Iterator[Message]:
        read = self._file.read
        summary_crc = None        # after the data end record: the CRC of the summary so far
        while True:
            head = read(9)
            if len(head) < 9:
                raise self._fail(f'truncated at byte {self._offset + len(head)} '
                                 f'(no footer)', truncated=True)
            opcode, length = _OP_LEN.unpack(head)
            if length > MAX_RECORD:
                raise self._fail(f'record at byte {self._offset} claims {length} bytes '
                                 f'(corrupted)')
            body = read(length)
            start = self._offset
            self._offset += 9 + len(body)
            if len(body) < length:
                if opcode == OP_CHUNK and summary_crc is None:
                    yield from self._cut_chunk(body)
                what = 'chunk' if opcode == OP_CHUNK else f'record (opcode {opcode:#x})'
                raise self._fail(f'truncated at byte {self._offset} inside a {what} that starts '
                                 f'at byte {start}', truncated=True)
            try:
                if opcode == OP_FOOTER:
                    self._check_summary(summary_crc, head, body)
                    if read(8) != MAGIC:
                        raise self._fail('truncated after the footer (no closing magic)',
                                         truncated=True)
                    return
                if summary_crc is not None:         # the summary's copies: not needed
                    summary_crc = zlib.crc32(body, zlib.crc32(head, summary_crc))
                elif opcode == OP_DATA_END:
                    summary_crc = 0
                elif opcode == OP_CHUNK:
                    yield from self._records(self._chunk_records(body, start))
                else:
                    yield from self._records(((opcode, memoryview(body)),))
            except struct.error as exc:
                kind = getattr(exc, 'kind', 'record')
                where = f'{kind} in the chunk at byte' if opcode == OP_CHUNK else f'{kind} at byte'
                raise self._fail(f'malformed {where} {start}: {exc}') from None

    def _check_summary(self, summary_crc: int | None, head: bytes, body: bytes) -> None:
        """Note a summary section whose CRC (the footer's) does not match what was read."""
        summary_start, _, expected = struct.unpack_from('<QQI', body, 0)
        if summary_crc is None or not summary_start or not expected:
            return
        if zlib.crc32(body[:16], zlib.crc32(head, summary_crc)) != expected:
            self.summary_problem = (f'{self.file}: the summary section at byte {summary_start} '
                                    f'is corrupted (CRC mismatch): ignored, the data section '
                                    f'was read instead')

    def summary_channels(self) -> list[Channel] | None:
        """
        Return every file's channels from its summary section, without reading the data.

        None when a file has no summary or one whose CRC does not match (then read the data
        instead).
        """
        found: dict[int, Channel] = {}
        for file in self.files:
            try:
                with open(file, 'rb') as f:
                    size = f.seek(0, 2)
                    f.seek(size - (9 + 20 + 8))
                    footer = f.read(9 + 20 + 8)
                    opcode, length = _OP_LEN.unpack_from(footer, 0)
                    summary_start, _, crc = struct.unpack_from('<QQI', footer, 9)
                    if ((opcode, length, footer[-8:]) != (OP_FOOTER, 20, MAGIC)
                            or not summary_start):
                        return None
                    f.seek(summary_start)
                    section = f.read(size - summary_start - len(footer))
                if crc and zlib.crc32(footer[:25], zlib.crc32(section)) != crc:
                    return None
                self.schemas, self._file_channels = {}, {}
                for _ in self._records(self._split(memoryview(section))):
                    pass
            except (OSError, struct.error, ValueError):
                return None
            found.update((c.id, c) for c in self._file_channels.values())
        self.schemas, self._file_channels = {}, {}
        return list(found.values())

    def all_channels(self) -> list[Channel]:
        """
        Return the bag's channels before reading its messages.

        They come from the summaries, or when one is missing or corrupted from a scan of the data
        (of what precedes any damage).
        """
        channels = self.summary_channels()
        if channels is None:
            scan = BagReader(self.path)
            try:
                for _ in scan.messages(check_order=False):
                    pass
            except BagError:
                pass
            finally:
                scan.close()
            channels = list(scan.channels.values())
        return channels

    def _chunk_records(self, body: bytes, start: int) -> Iterator[tuple[int, memoryview]]:
        _, _, size, crc = _CHUNK_HEAD.unpack_from(body, 0)
        compression, pos = _string(body, 28)
        (records_length,) = struct.unpack_from('<Q', body, pos)
        pos += 8
        try:
            data = _decompress(compression, body[pos:pos + records_length], size)
        except Exception as exc:
            raise self._fail(f'chunk at byte {start} does not decompress ({compression}): '
                             f'{exc}') from None
        if len(data) != size or (crc and zlib.crc32(data) != crc):
            raise self._fail(f'chunk at byte {start} is corrupted (size or CRC mismatch)')
        return self._split(memoryview(data))

    @staticmethod
    def _split(data: memoryview, partial: bool = False) -> Iterator[tuple[int, memoryview]]:
        pos, end = 0, len(data)
        while pos + 9 <= end:
            opcode, length = _OP_LEN.unpack_from(data, pos)
            pos += 9
            if pos + length > end:
                if partial:
                    return
                raise struct.error(f'record in chunk runs past its end (opcode {opcode:#x})')
            yield opcode, data[pos:pos + length]
            pos += length

    def _cut_chunk(self, body: bytes) -> Iterator[Message]:
        """Complete messages at the start of a chunk the file cuts off."""
        try:
            compression, pos = _string(body, 28)
            data = _decompress_prefix(compression, body[pos + 8:])
            yield from self._records(self._split(memoryview(data), partial=True))
        except struct.error:
            return

    def _records(self, records) -> Iterator[Message]:
        for opcode, rec in records:
            try:
                if opcode == OP_MESSAGE:
                    channel_id, _, log_time, publish_time = _MSG_HEAD.unpack_from(rec, 0)
                    channel = self._file_channels.get(channel_id)
                    if channel is None:
                        raise struct.error(f'message on unknown channel {channel_id}')
                    yield Message(channel, log_time, publish_time, rec[22:])
                else:
                    self._parse_record(opcode, rec)
            except _Malformed:
                raise
            except struct.error as exc:
                raise _Malformed(f"{RECORD_KINDS.get(opcode, f'opcode {opcode:#x}')} record",
                                 str(exc)) from None

    def _parse_record(self, opcode: int, rec: memoryview) -> None:
        if opcode == OP_SCHEMA:
            (schema_id,) = _U16.unpack_from(rec, 0)
            name, pos = _string(rec, 2)
            encoding, pos = _string(rec, pos)
            (size,) = _U32.unpack_from(rec, pos)
            self.schemas[schema_id] = Schema(schema_id, name, encoding,
                                             bytes(rec[pos + 4:pos + 4 + size]))
        elif opcode == OP_CHANNEL:
            channel_id, schema_id = struct.unpack_from('<HH', rec, 0)
            topic, pos = _string(rec, 4)
            encoding, pos = _string(rec, pos)
            metadata, _ = _string_map(rec, pos)
            schema = self.schemas.get(schema_id) if schema_id else None
            if schema_id and schema is None:
                raise struct.error(f'channel {topic} refers to unknown schema {schema_id}')
            self._file_channels[channel_id] = self._channel(channel_id, topic, encoding, schema,
                                                            metadata)
        elif opcode == OP_METADATA:
            name, pos = _string(rec, 0)
            self.metadata[name], _ = _string_map(rec, pos)
        elif opcode == OP_HEADER:
            profile, pos = _string(rec, 0)
            library, _ = _string(rec, pos)
            if not self.profile and not self.library:
                self.profile, self.library = profile, library

    def _channel(self, file_id: int, topic: str, encoding: str, schema: Schema | None,
                 metadata: dict[str, str]) -> Channel:
        """
        Return the bag's channel for a file's channel record.

        The same one for the same topic, type and metadata in another split file; a fresh id
        when the file's id is taken.
        """
        key = (topic, encoding, schema and (schema.name, schema.encoding, schema.data),
               tuple(sorted(metadata.items())))
        channel = self._by_key.get(key)
        if channel is None:
            channel_id = file_id if file_id not in self.channels else max(self.channels) + 1
            channel = Channel(channel_id, topic, encoding, schema, metadata)
            self._by_key[key] = channel
            self.channels[channel_id] = channel
        return channel
