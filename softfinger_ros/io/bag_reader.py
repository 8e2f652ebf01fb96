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

Refused (:class:`BagRefused`, also a :class:`~softfinger_ros.io.bounded_input.Refused`) before
more than a bound is read or allocated: a path that is neither a regular file nor a directory
(a FIFO would block), a ``metadata.yaml`` larger than :data:`MAX_METADATA_BYTES` or nested deeper
than :data:`MAX_METADATA_DEPTH`, and a chunk that declares more uncompressed bytes than
``max_chunk_bytes`` (default :data:`MAX_CHUNK_BYTES`) or than its compression can produce from
its compressed bytes (:data:`MAX_RATIO`); a chunk is decompressed into at most its declared size,
in steps, so a frame that claims more (or decompresses to more) is caught without allocating it.

No rclpy.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
import re
import struct
from typing import Iterator, NamedTuple
import zlib

from softfinger_ros.io.bounded_input import (check_file_or_directory, load_yaml, open_regular,
                                             read_bounded, Refused)


MAGIC = b'\x89MCAP0\r\n'
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = (0x01, 0x02, 0x03, 0x04,
                                                                     0x05, 0x06)
OP_METADATA, OP_DATA_END = 0x0C, 0x0F
RECORD_KINDS = {OP_HEADER: 'header', OP_FOOTER: 'footer', OP_SCHEMA: 'schema',
                OP_CHANNEL: 'channel', OP_MESSAGE: 'message', OP_CHUNK: 'chunk',
                OP_METADATA: 'metadata', OP_DATA_END: 'data end'}
MAX_RECORD = 1 << 31
MAX_CHUNK_BYTES = 256 << 20      # [bytes] default bound of a chunk's uncompressed size
# the most uncompressed bytes per compressed byte each format can produce (zstd: a 4-byte RLE
# block gives at most 128 KiB; lz4: a match of n bytes costs at least n/255 bytes)
MAX_RATIO = {'': 1, 'zstd': 32768, 'lz4': 256}
MAX_METADATA_BYTES = 16 << 20    # [bytes] of a rosbag2 metadata.yaml (a real one: a few KiB)
MAX_METADATA_DEPTH = 32          # [levels] of it (a real one: 8)
DECOMPRESSION_STEP = 16 << 20    # [bytes] decompressed per step when a frame's size is unknown
CHUNK_OPCODES = {0x03, 0x04, 0x05}   # schema, channel, message: what a chunk may hold

_OP_LEN = struct.Struct('<BQ')
_U16 = struct.Struct('<H')
_U32 = struct.Struct('<I')
_MSG_HEAD = struct.Struct('<HIQQ')
_CHUNK_HEAD = struct.Struct('<QQQI')


class BagError(Exception):
    """A bag that cannot be read (the message names the file)."""


class BagTruncated(BagError):
    """The file ends early; everything before the damage was yielded."""


class BagRefused(BagError, Refused):
    """A bag refused by a bound or because of what its path is (exit status 2)."""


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
    try:
        check_file_or_directory(path)
    except Refused as exc:
        raise BagRefused(str(exc)) from None
    except OSError as exc:
        raise BagError(f'{path}: cannot open: {exc.strerror}') from None
    if not path.is_dir():
        return [path]
    metadata = path / 'metadata.yaml'
    if not metadata.exists():
        files = sorted(path.glob('*.mcap'), key=_natural_key)
        if not files:
            raise BagError(f'{path}: a directory with neither metadata.yaml nor *.mcap files')
        return files
    import yaml
    try:
        text = read_bounded(metadata, MAX_METADATA_BYTES, 'a rosbag2 metadata.yaml').decode(
            errors='replace')
        info = load_yaml(text, str(metadata), MAX_METADATA_DEPTH)['rosbag2_bagfile_information']
        storage, names = info.get('storage_identifier'), info['relative_file_paths']
        if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
            raise TypeError('relative_file_paths is not a list of file names')
    except Refused as exc:
        raise BagRefused(str(exc)) from None
    except (yaml.YAMLError, OSError, LookupError, TypeError, AttributeError, ValueError) as exc:
        reason = ' '.join(str(exc).split()) if not isinstance(exc, OSError) else exc.strerror
        raise BagError(f'{metadata}: not a rosbag2 metadata.yaml ({reason})') from None
    if storage != 'mcap':
        raise BagError(f'{path}: storage {storage!r}, not mcap (only MCAP bags are read)')
    files = []
    for name in names:
        file = path / name
        if not file.exists() and (path.parent / name).exists():
            file = path.parent / name           # old rosbag2 wrote paths with the directory
        if not file.exists():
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


def _decompress_stream(compression: str, data, cap: int) -> bytes:
    """
    Return what ``data`` decompresses to, at most ``cap`` bytes, in bounded steps.

    A cut stream gives the output of its complete blocks.
    """
    out = bytearray()
    if compression == 'zstd':
        import zstandard
        with zstandard.ZstdDecompressor().stream_reader(data) as stream:
            while len(out) < cap:
                piece = stream.read(min(DECOMPRESSION_STEP, cap - len(out)))
                if not piece:
                    break
                out += piece
    else:
        import lz4.frame
        decompressor = lz4.frame.LZ4FrameDecompressor()
        piece = decompressor.decompress(data, max_length=min(DECOMPRESSION_STEP, cap))
        out += piece
        while piece and len(out) < cap and not decompressor.eof:
            step = min(DECOMPRESSION_STEP, cap - len(out))
            piece = decompressor.decompress(b'', max_length=step)
            out += piece
    return bytes(out)


def _decompress_prefix(compression: str, data: bytes, cap: int) -> bytes:
    """Return as much of a cut chunk's records as can be decompressed (its complete blocks)."""
    if compression == '':
        return data
    if compression not in MAX_RATIO:
        return b''          # an unknown compression is never parsed as records
    try:
        return _decompress_stream(compression, data, cap)
    except Exception:       # a damaged stream: keep nothing of this chunk
        return b''


def _decompress(compression: str, data, size: int) -> bytes:
    """
    Return the records of a chunk that declares ``size`` uncompressed bytes.

    At most ``size`` + 1 bytes are ever produced (one more shows a chunk that holds more than
    it declares); a frame that states its own content size, equal to ``size``, is decompressed
    in one call.
    """
    if compression == '':
        return data
    if compression == 'zstd':
        import zstandard
        if zstandard.frame_content_size(data) == size:
            return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    elif compression == 'lz4':
        import lz4.frame
        if lz4.frame.get_frame_info(data)['content_size'] == size:
            return lz4.frame.decompress(data)
    else:
        raise ValueError(f'unsupported chunk compression {compression!r}')
    return _decompress_stream(compression, data, size + 1)


class BagReader:
    """
    Reads one bag (a file or a rosbag2 directory) sequentially.

    ``messages()`` streams; the other attributes fill as it goes.

    ``channels`` holds the channels seen so far (a topic's channel in several split files is one
    channel, with the first file's id), ``metadata`` the Metadata records (name -> key/value map),
    ``profile`` and ``library`` the first header's, ``files`` the bag's MCAP files and ``file``
    the one being read. ``summary_problem`` says why a file's summary section was not trusted.
    """

    def __init__(self, path: str | Path, max_chunk_bytes: int = MAX_CHUNK_BYTES):
        self.path = Path(path)
        self.max_chunk_bytes = max_chunk_bytes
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
        self._last_time, self._last_topic = -1, ''     # of the order check
        for file in self.files:                         # fail early on a file that is not a bag
            self._open(file)
            self._file.close()
        self._open(self.files[0])

    def _open(self, file: Path) -> None:
        self.file = file
        try:
            self._file = open_regular(file)
        except Refused as exc:
            raise BagRefused(str(exc)) from None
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
        self._last_time, self._last_topic = -1, ''
        for index, file in enumerate(self.files):
            if index:
                self._file.close()
                self._open(file)
            yield from self._file_messages(topics, check_order)

    def _out_of_order(self, topic: str, log_time: int) -> BagError:
        return self._fail(f'messages out of order: {topic} at log time {log_time} ns comes '
                          f'after {self._last_topic} at {self._last_time} ns')

    def _file_messages(self, topics: set[str] | None, check_order: bool) -> Iterator[Message]:
        """
        Yield the file's messages (on ``topics``), reading one record, or chunk, at a time.

        The records of a chunk are parsed here, in one loop: this is the hot path of every tool.
        """
        read = self._file.read
        unpack_record, unpack_message = _OP_LEN.unpack_from, _MSG_HEAD.unpack_from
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
            start = self._offset
            if opcode == OP_CHUNK and summary_crc is None:
                self._check_chunk_head(read(min(length, _CHUNK_HEAD.size + 4)), length, start)
                self._file.seek(start + 9)
            body = read(length)
            self._offset += 9 + len(body)
            if len(body) < length:
                if opcode == OP_CHUNK and summary_crc is None:
                    yield from self._cut_chunk(body, topics, check_order)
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
                    continue
                if opcode == OP_DATA_END:
                    summary_crc = 0
                    continue
                if opcode != OP_CHUNK:
                    yield from self._selected(self._records(((opcode, memoryview(body)),)),
                                              topics, check_order)
                    continue
                data = self._chunk_data(body, start)
                pos, end = 0, len(data)
                while pos + 9 <= end:
                    kind, size = unpack_record(data, pos)
                    pos += 9
                    if pos + size > end:
                        raise struct.error(f'record in chunk runs past its end (opcode '
                                           f'{kind:#x})')
                    if kind != OP_MESSAGE:
                        if kind not in CHUNK_OPCODES:
                            raise _Malformed(f'opcode {kind:#x} record', 'not a record a chunk '
                                             'may hold (schema, channel or message)')
                        for _ in self._records(((kind, data[pos:pos + size]),)):
                            pass        # a schema or channel: parsed, nothing to yield
                        pos += size
                        continue
                    if size < 22:
                        raise _Malformed('message record', f'{size} bytes, fewer than the 22 '
                                         'of its header')
                    channel_id, _, log_time, publish_time = unpack_message(data, pos)
                    channel = self._file_channels.get(channel_id)
                    if channel is None:
                        raise _Malformed('message record',
                                         f'message on unknown channel {channel_id}')
                    message_start, pos = pos, pos + size
                    if topics is not None and channel.topic not in topics:
                        continue
                    if check_order:
                        if log_time < self._last_time:
                            raise self._out_of_order(channel.topic, log_time)
                        self._last_time, self._last_topic = log_time, channel.topic
                    yield Message(channel, log_time, publish_time,
                                  data[message_start + 22:pos])
            except struct.error as exc:
                kind = getattr(exc, 'kind', 'record')
                where = f'{kind} in the chunk at byte' if opcode == OP_CHUNK else f'{kind} at byte'
                raise self._fail(f'malformed {where} {start}: {exc}') from None

    def _selected(self, messages: Iterator[Message], topics: set[str] | None,
                  check_order: bool) -> Iterator[Message]:
        """Return ``messages`` on ``topics``, in order (BagError otherwise) if ``check_order``."""
        for message in messages:
            topic = message.channel.topic
            if topics is not None and topic not in topics:
                continue
            if check_order:
                if message.log_time < self._last_time:
                    raise self._out_of_order(topic, message.log_time)
                self._last_time, self._last_topic = message.log_time, topic
            yield message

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

    def _check_chunk_head(self, head: bytes, length: int, start: int) -> None:
        """
        Refuse a chunk whose declared uncompressed size is beyond a bound, before reading it.

        The bounds: ``max_chunk_bytes``, and what its compression can produce from the bytes
        the record holds (:data:`MAX_RATIO`). A head too short to tell is left to the parser.
        """
        if len(head) < _CHUNK_HEAD.size + 4:
            return
        _, _, size, _ = _CHUNK_HEAD.unpack_from(head, 0)
        (name_length,) = _U32.unpack_from(head, _CHUNK_HEAD.size)
        compression = ''
        if name_length <= 8:      # 'zstd', 'lz4' or '': read it; a longer name is left to parse
            self._file.seek(start + 9 + _CHUNK_HEAD.size + 4)
            compression = self._file.read(name_length).decode(errors='replace')
        if size > self.max_chunk_bytes:
            raise self._refuse(f'chunk at byte {start} declares {size} uncompressed bytes, more '
                               f'than the limit of {self.max_chunk_bytes} bytes (--max-chunk-mib)')
        ratio = MAX_RATIO.get(compression)
        if ratio is not None and size > ratio * length:
            raise self._refuse(f'chunk at byte {start} declares {size} uncompressed bytes, more '
                               f"than {compression or 'an uncompressed chunk'} can produce from "
                               f'its {length} bytes (corrupted or hostile)')

    def _refuse(self, message: str) -> BagRefused:
        return BagRefused(f'{self.file}: {message}')

    def _chunk_data(self, body: bytes, start: int) -> memoryview:
        """Return the records of a complete chunk, decompressed and checked (size, CRC)."""
        _, _, size, crc = _CHUNK_HEAD.unpack_from(body, 0)
        compression, pos = _string(body, 28)
        (records_length,) = struct.unpack_from('<Q', body, pos)
        pos += 8
        try:
            data = _decompress(compression, memoryview(body)[pos:pos + records_length], size)
        except Exception as exc:
            raise self._fail(f'chunk at byte {start} does not decompress ({compression}): '
                             f'{exc}') from None
        if len(data) != size or (crc and zlib.crc32(data) != crc):
            raise self._fail(f'chunk at byte {start} is corrupted (size or CRC mismatch)')
        return memoryview(data)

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

    def _cut_chunk(self, body: bytes, topics: set[str] | None,
                   check_order: bool) -> Iterator[Message]:
        """Yield the complete messages at the start of a chunk the file cuts off."""
        try:
            _, _, size, _ = _CHUNK_HEAD.unpack_from(body, 0)
            compression, pos = _string(body, 28)
            cap = min(size, self.max_chunk_bytes)
            data = _decompress_prefix(compression, body[pos + 8:], cap)
            yield from self._selected(self._records(self._split(memoryview(data), partial=True)),
                                      topics, check_order)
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
