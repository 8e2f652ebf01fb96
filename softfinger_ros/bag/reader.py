"""Streaming MCAP reader: file order, one chunk in memory at a time, errors naming the file.

Reads what any MCAP writer produces (rosbag2, Foxglove, ours): chunked or not, uncompressed,
zstd or lz4. Failures raise :class:`BagError` with a one-line message:

- not an MCAP file (bad magic);
- truncated (including mid-chunk): every complete message before the damage is yielded first,
  with whatever complete records the start of a cut chunk decompresses to (all of them for an
  uncompressed chunk; for zstd/lz4 those of its complete compressed blocks, none if the chunk
  is a single block), then the error is raised;
- a chunk whose CRC does not match (corrupted);
- messages out of order (a log time earlier than the previous message's on the selected topics).

No rclpy.
"""
from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, NamedTuple

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_METADATA = 0x0C
MAX_RECORD = 1 << 31

_OP_LEN = struct.Struct("<BQ")
_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_MSG_HEAD = struct.Struct("<HIQQ")
_CHUNK_HEAD = struct.Struct("<QQQI")


class BagError(Exception):
    """A bag that cannot be read (the message names the file)."""


class BagTruncated(BagError):
    """The file ends early; everything before the damage was yielded."""


@dataclass(frozen=True)
class Schema:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class Channel:
    id: int
    topic: str
    message_encoding: str
    schema: Schema | None
    metadata: dict[str, str] = field(default_factory=dict)

    @property
    def type_name(self) -> str:
        return self.schema.name if self.schema else ""


class Message(NamedTuple):
    channel: Channel
    log_time: int
    publish_time: int
    data: memoryview


def _string(buf, pos: int) -> tuple[str, int]:
    (size,) = _U32.unpack_from(buf, pos)
    end = pos + 4 + size
    if end > len(buf):
        raise struct.error("string past end of record")
    return bytes(buf[pos + 4:end]).decode(), end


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
    if compression == "":
        return data
    try:
        if compression == "zstd":
            import zstandard
            return zstandard.ZstdDecompressor().decompressobj().decompress(data)
        if compression == "lz4":
            import lz4.frame
            return lz4.frame.LZ4FrameDecompressor().decompress(data)
    except Exception:       # a cut stream: keep nothing of this chunk
        pass
    return b""              # an unknown compression is never parsed as records


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame
        return lz4.frame.decompress(data)
    raise ValueError(f"unsupported chunk compression {compression!r}")


class BagReader:
    """Reads one MCAP file sequentially. ``messages()`` streams; the other attributes fill as it goes.

    ``channels`` and ``schemas`` hold the records seen so far, ``metadata`` the Metadata records
    (name -> key/value map), ``profile`` and ``library`` the header's.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.profile = ""
        self.library = ""
        try:
            self._file = open(self.path, "rb")
        except OSError as exc:
            raise BagError(f"{self.path}: cannot open: {exc.strerror}") from None
        if self._file.read(8) != MAGIC:
            self._file.close()
            raise BagError(f"{self.path}: not an MCAP file (bad magic)")
        self._offset = 8

    def __enter__(self) -> "BagReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._file.close()

    def _fail(self, message: str, truncated: bool = False) -> BagError:
        cls = BagTruncated if truncated else BagError
        return cls(f"{self.path}: {message}")

    def messages(self, topics: set[str] | None = None, check_order: bool = True
                 ) -> Iterator[Message]:
        """Messages in file order, optionally only on ``topics``; BagError when the log times of
        those messages go backwards, unless ``check_order`` is False."""
        if not check_order:
            yield from (m for m in self._all_messages()
                        if topics is None or m.channel.topic in topics)
            return
        last_time = -1
        last_topic = ""
        for message in self._all_messages():
            channel = message.channel
            if topics is not None and channel.topic not in topics:
                continue
            if message.log_time < last_time:
                raise self._fail(f"messages out of order: {channel.topic} at log time "
                                 f"{message.log_time} ns comes after {last_topic} at "
                                 f"{last_time} ns")
            last_time, last_topic = message.log_time, channel.topic
            yield message

    def _all_messages(self) -> Iterator[Message]:
        read = self._file.read
        while True:
            head = read(9)
            if len(head) < 9:
                raise self._fail(f"truncated at byte {self._offset + len(head)} "
                                 f"(no footer)", truncated=True)
            opcode, length = _OP_LEN.unpack(head)
            if length > MAX_RECORD:
                raise self._fail(f"record at byte {self._offset} claims {length} bytes "
                                 f"(corrupted)")
            body = read(length)
            start = self._offset
            self._offset += 9 + len(body)
            if len(body) < length:
                if opcode == OP_CHUNK:
                    yield from self._cut_chunk(body)
                what = "chunk" if opcode == OP_CHUNK else f"record (opcode {opcode:#x})"
                raise self._fail(f"truncated at byte {self._offset} inside a {what} that starts "
                                 f"at byte {start}", truncated=True)
            try:
                if opcode == OP_CHUNK:
                    yield from self._records(self._chunk_records(body, start))
                elif opcode == OP_FOOTER:
                    if read(8) != MAGIC:
                        raise self._fail("truncated after the footer (no closing magic)",
                                         truncated=True)
                    return
                else:
                    yield from self._records(((opcode, memoryview(body)),))
            except struct.error as exc:
                raise self._fail(f"malformed record at byte {start}: {exc}") from None

    def _chunk_records(self, body: bytes, start: int) -> Iterator[tuple[int, memoryview]]:
        _, _, size, crc = _CHUNK_HEAD.unpack_from(body, 0)
        compression, pos = _string(body, 28)
        (records_length,) = struct.unpack_from("<Q", body, pos)
        pos += 8
        try:
            data = _decompress(compression, body[pos:pos + records_length], size)
        except Exception as exc:
            raise self._fail(f"chunk at byte {start} does not decompress ({compression}): "
                             f"{exc}") from None
        if len(data) != size or (crc and zlib.crc32(data) != crc):
            raise self._fail(f"chunk at byte {start} is corrupted (size or CRC mismatch)")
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
                raise struct.error(f"record in chunk runs past its end (opcode {opcode:#x})")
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
        channels = self.channels
        for opcode, rec in records:
            if opcode == OP_MESSAGE:
                channel_id, _, log_time, publish_time = _MSG_HEAD.unpack_from(rec, 0)
                channel = channels.get(channel_id)
                if channel is None:
                    raise struct.error(f"message on unknown channel {channel_id}")
                yield Message(channel, log_time, publish_time, rec[22:])
            elif opcode == OP_SCHEMA:
                (schema_id,) = _U16.unpack_from(rec, 0)
                name, pos = _string(rec, 2)
                encoding, pos = _string(rec, pos)
                (size,) = _U32.unpack_from(rec, pos)
                self.schemas[schema_id] = Schema(schema_id, name, encoding,
                                                 bytes(rec[pos + 4:pos + 4 + size]))
            elif opcode == OP_CHANNEL:
                channel_id, schema_id = struct.unpack_from("<HH", rec, 0)
                topic, pos = _string(rec, 4)
                encoding, pos = _string(rec, pos)
                metadata, _ = _string_map(rec, pos)
                schema = self.schemas.get(schema_id) if schema_id else None
                if schema_id and schema is None:
                    raise struct.error(f"channel {topic} refers to unknown schema {schema_id}")
                self.channels[channel_id] = Channel(channel_id, topic, encoding, schema, metadata)
            elif opcode == OP_METADATA:
                name, pos = _string(rec, 0)
                self.metadata[name], _ = _string_map(rec, pos)
            elif opcode == OP_HEADER:
                self.profile, pos = _string(rec, 0)
                self.library, _ = _string(rec, pos)
