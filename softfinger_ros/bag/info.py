"""A bag's summary like ``ros2 bag info``: topics, types, counts, duration (streams the file)."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .reader import BagReader, BagTruncated


@dataclass
class BagInfo:
    path: Path
    size: int
    profile: str
    library: str
    message_count: int = 0
    start_ns: int = 0
    end_ns: int = 0
    topics: dict[str, list] = field(default_factory=dict)   # topic -> [type, count, encoding]
    has_rosbag2_metadata: bool = False
    compression: set[str] = field(default_factory=set)
    truncated: str = ""

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9 if self.message_count else 0.0

    def format(self) -> str:
        """The text ``softfinger info`` prints."""
        width = max([len(t) for t in self.topics] + [5])
        lines = [f"Files:             {self.path}",
                 f"Bag size:          {self.size / 1024:.1f} KiB",
                 f"Storage id:        mcap (profile {self.profile!r}, written by {self.library!r})",
                 f"rosbag2 metadata:  {'yes' if self.has_rosbag2_metadata else 'no'}",
                 f"Duration:          {self.duration_s:.3f} s",
                 f"Start:             {self.start_ns / 1e9:.9f} s",
                 f"End:               {self.end_ns / 1e9:.9f} s",
                 f"Messages:          {self.message_count}",
                 "Topic information:"]
        for topic, (type_name, count, encoding) in sorted(self.topics.items()):
            lines.append(f"  Topic: {topic:<{width}} | Type: {type_name} | Count: {count} | "
                         f"Serialization Format: {encoding}")
        if self.truncated:
            lines.append(f"WARNING: {self.truncated}")
        return "\n".join(lines)


def bag_info(path: str | Path) -> BagInfo:
    """Read the whole bag once; a truncated bag reports what precedes the damage."""
    path = Path(path)
    with BagReader(path) as reader:
        info = BagInfo(path, path.stat().st_size, "", "")
        counts: dict[int, int] = {}
        first = None
        try:
            for msg in reader.messages(check_order=False):
                counts[msg.channel.id] = counts.get(msg.channel.id, 0) + 1
                first = msg.log_time if first is None else min(first, msg.log_time)
                info.end_ns = max(info.end_ns, msg.log_time)
        except BagTruncated as exc:
            info.truncated = str(exc)
        info.profile, info.library = reader.profile, reader.library
        info.message_count = sum(counts.values())
        info.start_ns = first or 0
        info.has_rosbag2_metadata = "rosbag2" in reader.metadata
        for channel in reader.channels.values():
            entry = info.topics.setdefault(channel.topic, [channel.type_name, 0,
                                                           channel.message_encoding])
            entry[1] += counts.get(channel.id, 0)
        return info
