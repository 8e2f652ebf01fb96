"""``softfinger play``: publish a bag's messages on live topics with their recorded timing.

Messages go out in file order as serialized CDR (no decoding), message k at
``start + (log_time_k - log_time_0) / rate`` of the wall clock (at the end it waits up to
``ACK_TIMEOUT`` for reliable subscribers to acknowledge everything); ``--clock`` also publishes
rosgraph_msgs/Clock with each message's log time on /clock first (for ``use_sim_time``). Each
topic is published with the QoS its recorded publishers offered (``offered_qos_profiles``),
adapted as rosbag2's player does (:func:`.live.playback_qos`). SIGINT stops cleanly.
"""
from __future__ import annotations

import signal
import time
from pathlib import Path

import rclpy
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from .. import cdr
from .live import message_class, playback_qos
from .qos import parse_profiles
from .reader import BagError, BagReader, Channel

CLOCK_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
ACK_TIMEOUT = 5.0    # [s] at the end, for reliable subscribers to acknowledge what they lag behind


class _Player:
    def __init__(self, node, topics: set[str] | None):
        self.node = node
        self.topics = topics
        self.publishers: dict[int, object] = {}
        self.clock = None

    def publisher(self, path: Path, channel: Channel):
        pub = self.publishers.get(channel.id)
        if pub is None:
            if channel.message_encoding != "cdr":
                raise BagError(f"{path}: cannot play {channel.topic}: encoding "
                               f"{channel.message_encoding!r} is not cdr")
            try:
                msg_type = message_class(channel.type_name)
            except (ImportError, AttributeError, ValueError):
                raise BagError(f"{path}: cannot play {channel.topic}: unknown schema "
                               f"{channel.type_name!r} (not installed)") from None
            profiles = parse_profiles(channel.metadata.get("offered_qos_profiles", "") or "[]")
            pub = self.node.create_publisher(msg_type, channel.topic, playback_qos(profiles))
            self.publishers[channel.id] = pub
        return pub


def _announce(player: _Player, path: Path) -> None:
    """Create every publisher up front from the summary (so subscribers can match early)."""
    try:
        from mcap.reader import make_reader
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
    except Exception:       # no summary (e.g. a truncated bag): publishers appear lazily
        return
    if summary is None:
        return
    from .reader import Schema
    for channel in summary.channels.values():
        if player.topics is not None and channel.topic not in player.topics:
            continue
        schema = summary.schemas.get(channel.schema_id)
        player.publisher(path, Channel(channel.id, channel.topic, channel.message_encoding,
                                       Schema(schema.id, schema.name, schema.encoding, schema.data)
                                       if schema else None, dict(channel.metadata)))


def play_bag(path: str | Path, rate: float = 1.0, loop: bool = False,
             topics: list[str] | None = None, clock: bool = False,
             wait_subscribers: float = 2.0, min_subscribers: int = 1,
             node_name: str = "softfinger_player") -> int:
    """Play ``path``; returns the number of messages published. BagError on bad input.

    Before the first message, waits up to ``wait_subscribers`` seconds until every topic has
    ``min_subscribers`` matched subscribers (recorders or nodes started first then lose nothing).
    """
    if not rate > 0:
        raise ValueError(f"--rate must be positive, got {rate}")
    path = Path(path)
    BagReader(path).close()             # fail early on a file that is not a bag
    selected = set(topics) if topics else None
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    previous = signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    count = 0
    try:
        node = rclpy.create_node(node_name)
        player = _Player(node, selected)
        _announce(player, path)
        if clock:
            from rosgraph_msgs.msg import Clock
            player.clock = node.create_publisher(Clock, "/clock", CLOCK_QOS)
        deadline = time.monotonic() + wait_subscribers
        waiting = list(player.publishers.values()) + ([player.clock] if clock else [])
        while (not stop and time.monotonic() < deadline
               and any(p.get_subscription_count() < min_subscribers for p in waiting)):
            time.sleep(0.01)
        while not stop:
            count += _play_once(path, player, rate, selected, stop)
            if not loop:
                break
        # reliable subscribers that lag still get everything before the publishers go away
        for pub in list(player.publishers.values()) + ([player.clock] if clock else []):
            if not stop:
                pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT))
    finally:
        signal.signal(signal.SIGINT, previous)
        rclpy.try_shutdown()
    return count


def _play_once(path: Path, player: _Player, rate: float, selected, stop: list) -> int:
    count = 0
    first = None
    with BagReader(path) as reader:
        for msg in reader.messages(selected):
            if stop:
                break
            if first is None:
                first, start = msg.log_time, time.monotonic()
            due = start + (msg.log_time - first) / 1e9 / rate
            while not stop:
                wait = due - time.monotonic()
                if wait <= 0:
                    break
                time.sleep(min(wait, 0.05))
            pub = player.publisher(path, msg.channel)
            if player.clock is not None:
                player.clock.publish(cdr.encode_clock(*divmod(msg.log_time, 1_000_000_000)))
            pub.publish(bytes(msg.data))
            count += 1
    return count
