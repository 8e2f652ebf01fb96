# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
A bag's summary like ``ros2 bag info``: topics, types, counts, duration.

It streams the file, or the files of a rosbag2 directory. A truncated bag, or one whose messages
go back in time (e.g. a chunk written twice), is reported up to the damage, with the reason in
``error``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from softfinger_ros.core.text_limits import truncate
from softfinger_ros.io.bag_reader import BagError, BagReader, BagRefused, MAX_CHUNK_BYTES
from softfinger_ros.io.bag_topics import solver_namespaces


@dataclass
class BagInfo:
    path: Path
    files: list[Path]
    size: int
    profile: str
    library: str
    message_count: int = 0
    start_ns: int = 0
    end_ns: int = 0
    topics: dict[str, list] = field(default_factory=dict)   # topic -> [type, count, encoding]
    solver_namespaces: list[str] = field(default_factory=list)   # where solver topics are
    has_rosbag2_metadata: bool = False
    compression: set[str] = field(default_factory=set)
    error: str = ''          # why the bag could not be read to its end
    warning: str = ''        # e.g. a corrupted summary section, read around

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9 if self.message_count else 0.0

    def format(self) -> str:  # noqa: A003 (a method, not the builtin; cli.py calls it by name)
        """Return the text ``softfinger info`` prints."""
        topics = {truncate(topic): (truncate(type_name), count, truncate(encoding))
                  for topic, (type_name, count, encoding) in self.topics.items()}
        width = max([len(t) for t in topics] + [5])
        names = [str(self.path)] if self.files == [self.path] else [
            str(f.relative_to(self.path)) if f.parent == self.path else str(f) for f in self.files]
        lines = [f'Files:             {names[0]}'] + [f'                   {n}' for n in names[1:]]
        lines += [
            f'Bag size:          {self.size / 1024:.1f} KiB',
            f'Storage id:        mcap (profile {self.profile!r}, written by {self.library!r})',
            f"rosbag2 metadata:  {'yes' if self.has_rosbag2_metadata else 'no'}",
            f'Duration:          {self.duration_s:.3f} s',
            f'Start:             {self.start_ns / 1e9:.9f} s',
            f'End:               {self.end_ns / 1e9:.9f} s',
            f'Messages:          {self.message_count}',
            f"Solver topics in:  {truncate(', '.join(self.solver_namespaces)) or 'none'}",
            'Topic information:']
        for topic, (type_name, count, encoding) in sorted(topics.items()):
            lines.append(f'  Topic: {topic:<{width}} | Type: {type_name} | Count: {count} | '
                         f'Serialization Format: {encoding}')
        if self.warning:
            lines.append(f'WARNING: {truncate(self.warning, 1000)}')
        if self.error:
            lines.append(f'WARNING: {truncate(self.error, 1000)}')
        return '\n'.join(lines)


def bag_info(path: str | Path, max_chunk_bytes: int = MAX_CHUNK_BYTES) -> BagInfo:
    """
    Read the whole bag once; a damaged bag reports what precedes the damage.

    A chunk refused by a bound (:class:`~softfinger_ros.io.bag_reader.BagRefused`) is raised.
    """
    path = Path(path)
    with BagReader(path, max_chunk_bytes) as reader:
        info = BagInfo(path, reader.files, reader.size, '', '')
        counts: dict[int, int] = {}
        try:
            for msg in reader.messages():     # in order, as process needs them
                counts[msg.channel.id] = counts.get(msg.channel.id, 0) + 1
                if info.start_ns == 0:
                    info.start_ns = msg.log_time
                info.end_ns = msg.log_time
        except BagRefused:
            raise
        except BagError as exc:
            info.error = str(exc)
        info.profile, info.library = reader.profile, reader.library
        info.message_count = sum(counts.values())
        info.warning = reader.summary_problem
        info.has_rosbag2_metadata = ('rosbag2' in reader.metadata
                                     or (path.is_dir() and (path / 'metadata.yaml').is_file()))
        info.solver_namespaces = list(solver_namespaces(reader.channels.values()))
        for channel in reader.channels.values():
            entry = info.topics.setdefault(channel.topic, [channel.type_name, 0,
                                                           channel.message_encoding])
            entry[1] += counts.get(channel.id, 0)
        return info
