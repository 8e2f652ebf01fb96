# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``softfinger record``: subscribe to topics and write a rosbag2-compatible bag.

A topic is subscribed as soon as it is discovered (with its publishers' type; the schema is the
bundled one for the package's types, else built from the installed .msg files as rosbag2 does),
with the QoS that matches all of them
(:func:`~softfinger_ros.nodes.rclpy_qos.recording_qos`); the bag's ``offered_qos_profiles`` are
what those publishers offer. Each message is written serialized,
logged at the node clock's receive time (ROS time: /clock if ``use_sim_time``) and with the
publisher's source timestamp as publish time, as rosbag2 does. Progress goes to stderr:
``subscribed to TOPIC (TYPE)``, ``TOPIC matched N publisher(s)`` and, after each flush,
``N messages (TOPIC N, ...)``.

The chunk in progress is flushed every ``flush_period`` s, and SIGINT or SIGTERM closes the bag
properly (summary and ``rosbag2`` metadata), so a stopped recording is always a complete bag and
a killed one loses at most the last ``flush_period``.
"""
from __future__ import annotations

from pathlib import Path
import signal
import sys
import time

import rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from softfinger_ros.io import msg_schemas
from softfinger_ros.io.bag_writer import BagWriter
from softfinger_ros.nodes.rclpy_qos import message_class, offered_profile, recording_qos


def record_bag(path: str | Path, topics: list[str], duration: float | None = None,
               compression: str = 'zstd', max_messages: int | None = None,
               flush_period: float = 0.5, node_name: str = 'softfinger_recorder') -> int:
    """Record until SIGINT/SIGTERM, ``duration`` seconds or ``max_messages``; return the count."""
    wanted = list(dict.fromkeys(topics))
    writer = BagWriter(path, compression=compression)   # a path that cannot be written fails first
    stop: list[bool] = []
    handlers = {}
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            handlers[sig] = signal.signal(sig, lambda *_: stop.append(True))
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node(node_name)
        clock = node.get_clock()
        subscriptions = {}

        def on_message(topic):
            def callback(data: bytes, info) -> None:
                writer.write(topic, data, clock.now().nanoseconds,
                             info.get('source_timestamp') or None)
            return callback

        def on_matched(topic):
            def callback(info) -> None:
                print(f'softfinger record: {topic} matched {info.current_count} publisher(s)',
                      file=sys.stderr, flush=True)
            return callback

        def discover() -> None:
            types = dict(node.get_topic_names_and_types())
            for topic in wanted:
                if topic in subscriptions or topic not in types:
                    continue
                type_name = types[topic][0]
                definition = type_hash = None          # the bundled ones for KNOWN_TYPES
                try:
                    msg_type = message_class(type_name)
                    if type_name not in msg_schemas.KNOWN_TYPES:
                        definition, type_hash = msg_schemas.installed_schema(type_name)
                except (OSError, LookupError, ImportError, AttributeError, ValueError) as exc:
                    print(f'softfinger record: skipping {topic}: {type_name} is not '
                          f'installed ({exc})', file=sys.stderr)
                    subscriptions[topic] = None
                    continue
                offers = [info.qos_profile for info in node.get_publishers_info_by_topic(topic)]
                writer.add_topic(topic, type_name, [offered_profile(q) for q in offers],
                                 definition=definition, type_hash=type_hash)
                subscriptions[topic] = node.create_subscription(
                    msg_type, topic, on_message(topic), recording_qos(offers), raw=True,
                    event_callbacks=SubscriptionEventCallbacks(matched=on_matched(topic)))
                print(f'softfinger record: subscribed to {topic} ({type_name})', file=sys.stderr,
                      flush=True)

        start = time.monotonic()
        last_flush, flushed_count = start, 0
        discover()
        node.create_timer(0.1, discover)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop:
            executor.spin_once(timeout_sec=0.05)
            now = time.monotonic()
            if duration is not None and now - start >= duration:
                break
            if max_messages is not None and writer.message_count >= max_messages:
                break
            if now - last_flush >= flush_period:
                writer.flush()
                last_flush = now
                if writer.message_count != flushed_count:
                    flushed_count = writer.message_count
                    per_topic = ', '.join(f'{t} {writer.count(t)}' for t in subscriptions
                                          if subscriptions[t] is not None)
                    print(f'softfinger record: {flushed_count} messages ({per_topic})',
                          file=sys.stderr, flush=True)
    finally:
        writer.close()
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
        rclpy.try_shutdown()
    return writer.message_count
