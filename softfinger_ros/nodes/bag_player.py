# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``softfinger play``: publish a bag's messages on live topics with their recorded timing.

Messages go out in file order as serialized CDR (no decoding), message k at
``start + (log_time_k - log_time_0) / rate`` of the wall clock (at the end it waits up to
``ACK_TIMEOUT`` for reliable subscribers to acknowledge everything); ``--clock`` also publishes
rosgraph_msgs/Clock with each message's log time on /clock first (for ``use_sim_time``). Each
topic is published with the QoS its recorded publishers offered (``offered_qos_profiles``),
adapted as rosbag2's player does (:func:`~softfinger_ros.nodes.rclpy_qos.playback_qos`);
``remap`` publishes a topic under another name. SIGINT stops cleanly.

Before the first message it waits until every topic has the subscribers asked for, as the
publisher sees them, and then ``settle`` seconds more: DDS discovery ends at different times on
the two sides, and a best-effort subscriber drops what arrives before its side has matched the
publisher (it happened to a few of 19 plays into running nodes). At the end it lingers
``settle`` seconds too, so what is still in flight to best-effort subscribers arrives before the
publishers go away.
"""
from __future__ import annotations

from pathlib import Path
import signal
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.signals import SignalHandlerOptions
from softfinger_ros import contract
from softfinger_ros.io import cdr
from softfinger_ros.io.bag_reader import BagError, BagReader, BagRefused, Channel
from softfinger_ros.io.bounded_input import Refused
from softfinger_ros.io.qos_yaml import parse_profiles
from softfinger_ros.nodes.rclpy_qos import message_class, playback_qos, rclpy_qos


CLOCK_QOS = rclpy_qos(contract.CLOCK_QOS)
ACK_TIMEOUT = 5.0    # [s] at the end, for reliable subscribers to acknowledge what they lag behind
SETTLE = 1.0         # [s] default: after the publishers matched, for the subscribers' side


class _Player:
    def __init__(self, node, topics: set[str] | None, remap: dict[str, str]):
        self.node = node
        self.topics = topics
        self.remap = remap
        self.publishers: dict[str, object] = {}     # topic -> publisher
        self.clock = None

    def publisher(self, path: Path, channel: Channel):
        pub = self.publishers.get(channel.topic)
        if pub is None:
            if channel.message_encoding != 'cdr':
                raise BagError(f'{path}: cannot play {channel.topic}: encoding '
                               f'{channel.message_encoding!r} is not cdr')
            try:
                msg_type = message_class(channel.type_name)
            except (ImportError, AttributeError, ValueError):
                raise BagError(f'{path}: cannot play {channel.topic}: unknown schema '
                               f'{channel.type_name!r} (not installed)') from None
            try:
                profiles = parse_profiles(
                    channel.metadata.get('offered_qos_profiles', '') or '[]')
            except Refused as exc:
                raise BagRefused(f'{path}: {channel.topic}: {exc}') from None
            except (ValueError, TypeError) as exc:
                raise BagError(f'{path}: {channel.topic}: {exc}') from None
            pub = self.node.create_publisher(
                msg_type, self.remap.get(channel.topic, channel.topic), playback_qos(profiles))
            self.publishers[channel.topic] = pub
        return pub


def _announce(player: _Player, path: Path) -> None:
    """
    Create every publisher up front, so subscribers can match early.

    ValueError for a ``--remap`` of a topic the bag does not have.
    """
    with BagReader(path) as reader:
        channels = reader.all_channels()
    missing = sorted(set(player.remap) - {c.topic for c in channels})
    if missing:
        raise ValueError(f'--remap {missing[0]}:={player.remap[missing[0]]}: {path} has no '
                         f'topic {missing[0]}')
    for channel in channels:
        if player.topics is None or channel.topic in player.topics:
            player.publisher(path, channel)


def _remap_table(rules) -> dict[str, str]:
    """
    Return ``[(FROM, TO), ...]`` as {absolute FROM: absolute TO}.

    ValueError for an invalid name.
    """
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_full_topic_name import validate_full_topic_name

    table = {}
    for source, target in rules or ():
        names = [name if name.startswith('/') else '/' + name for name in (source, target)]
        for name in names:
            try:
                validate_full_topic_name(name)
            except InvalidTopicNameException as exc:
                reason = str(exc).splitlines()[0].removeprefix('Invalid topic name: ')
                raise ValueError(f'--remap {source}:={target}: {name!r}: {reason}') from None
        table[names[0]] = names[1]
    return table


def play_bag(path: str | Path, rate: float = 1.0, loop: bool = False,
             topics: list[str] | None = None, clock: bool = False,
             wait_subscribers: float = 2.0, min_subscribers: int = 1,
             remap: list[tuple[str, str]] | None = None, settle: float | None = None,
             node_name: str = 'softfinger_player') -> int:
    """
    Play ``path`` (a file or a rosbag2 directory); return the number of messages published.

    BagError on bad input, ValueError on bad options.

    Before the first message, waits up to ``wait_subscribers`` seconds until every topic has
    ``min_subscribers`` matched subscribers, then ``settle`` seconds (default :data:`SETTLE`;
    recorders or nodes started first then lose nothing); ``remap`` is a list of (FROM, TO) names.
    """
    settle = SETTLE if settle is None else settle
    if not rate > 0:
        raise ValueError(f'--rate must be positive, got {rate}')
    if not settle >= 0:
        raise ValueError(f'--settle must not be negative, got {settle}')
    path = Path(path)
    BagReader(path).close()             # fail early on a file that is not a bag
    selected = set(topics) if topics else None
    table = _remap_table(remap)
    # not sys.argv: rcl would read a --remap FROM:=TO of ours as its deprecated remap syntax
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    previous = signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    count = 0
    try:
        node = rclpy.create_node(node_name)
        player = _Player(node, selected, table)
        _announce(player, path)
        if clock:
            from rosgraph_msgs.msg import Clock
            player.clock = node.create_publisher(Clock, contract.CLOCK, CLOCK_QOS)
        deadline = time.monotonic() + wait_subscribers
        waiting = list(player.publishers.values()) + ([player.clock] if clock else [])
        while (not stop and time.monotonic() < deadline
               and any(p.get_subscription_count() < min_subscribers for p in waiting)):
            time.sleep(0.01)
        matched = any(p.get_subscription_count() for p in waiting)
        short = [p.topic_name for p in waiting if p.get_subscription_count() < min_subscribers]
        if short:
            print(f"softfinger play: no {min_subscribers} subscriber(s) on {', '.join(short)} "
                  f'after {wait_subscribers:g} s; playing anyway', file=sys.stderr, flush=True)
        if matched:
            _sleep(settle, stop)
        while not stop:
            count += _play_once(path, player, rate, selected, stop)
            if not loop:
                break
        # reliable subscribers that lag still get everything before the publishers go away
        for pub in list(player.publishers.values()) + ([player.clock] if clock else []):
            if not stop:
                pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT))
        if matched and count:       # and best-effort ones what is still in flight
            _sleep(settle, stop)
    finally:
        signal.signal(signal.SIGINT, previous)
        rclpy.try_shutdown()
    return count


def _sleep(seconds: float, stop: list) -> None:
    end = time.monotonic() + seconds
    while not stop and time.monotonic() < end:
        time.sleep(min(0.05, max(0.0, end - time.monotonic())))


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
