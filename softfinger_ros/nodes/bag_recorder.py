# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``softfinger record``: subscribe to topics and write a rosbag2-compatible bag.

The topics are named (``--topics``), all that are not hidden (``-a/--all``) or those whose name
matches a regular expression (``-e/--regex``, searched as ``ros2 bag record`` does), as they are
discovered. A topic is subscribed with its publishers' type (the schema is the bundled one for
the package's types, else built from the installed .msg files as rosbag2 does) and with the QoS
that matches all of them (:func:`~softfinger_ros.nodes.rclpy_qos.recording_qos`); the bag's
``offered_qos_profiles`` are what those publishers offer. Each message is written serialized,
logged at the node clock's receive time (ROS time: /clock if ``use_sim_time``) and with the
publisher's source timestamp as publish time, as rosbag2 does.

It subscribes first and then says so: it waits until every topic in the graph that it records is
subscribed and matched with the publishers seen there (at most ``discovery_timeout``,
``--discovery-timeout``; a ``-a``/``--regex`` recording lets discovery run 1 s), then
``settle`` more for the
publishers' side of the match, and only then prints ``softfinger record: recording ...``, so a
message published after that line is in the bag. Progress goes to stderr when something
changes (``subscribed to TOPIC (TYPE)``, ``TOPIC: N publisher(s)``) and once at the end (the
counts per topic), not periodically.

The chunk in progress is flushed every ``flush_period`` s, by the writer as messages come (a
chunk ends by time as well as by size) and by the spin loop when none come. SIGINT or SIGTERM
stops it after the messages already delivered to its subscriptions are written, and closes the
bag properly
(summary and ``rosbag2`` metadata), so a stopped recording is always a complete bag and a killed
one loses at most the last ``flush_period``. :class:`BagRecorder` is the same recorder for use in
a process that spins it itself (the main job).
"""
from __future__ import annotations

from pathlib import Path
import re
import signal
import sys
import time

import rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
from softfinger_ros.io import msg_schemas
from softfinger_ros.io.bag_writer import BagWriter
from softfinger_ros.nodes.rclpy_qos import message_class, offered_profile, recording_qos


DISCOVERY_TIMEOUT = 5.0   # [s] default: at most, before announcing, for the topics in the graph
DISCOVERY_WINDOW = 1.0    # [s] -a/--regex: discovery runs this long (at most the timeout)
SETTLE = 0.3              # [s] then, for the publishers' side of each match
DRAIN_SPINS = 5           # on stop: the queued messages are written until this many idle spins
DRAIN_LIMIT = 2.0         # [s] ... or for this long at most


def _say(text: str) -> None:
    print(f'softfinger record: {text}', file=sys.stderr, flush=True)


class BagRecorder:
    """
    Record the selected topics into ``path`` from a node of its own (see the module doc).

    ``topics`` are exact names, ``all_topics`` takes every topic that is not hidden, ``regex``
    every topic whose name it matches (``re.search``). Spin ``node`` (any executor), call
    :meth:`discover` now and then (``record_bag`` does both), :meth:`close` at the end.
    """

    def __init__(self, path: str | Path, topics=(), all_topics: bool = False,
                 regex: str | None = None, compression: str = 'zstd',
                 node_name: str = 'softfinger_recorder', context=None, say=_say,
                 flush_period: float = 0.5):
        self.names = list(dict.fromkeys(topics))
        self.all_topics = all_topics
        try:
            self.pattern = re.compile(regex) if regex is not None else None
        except re.error as error:
            raise ValueError(f'--regex {regex!r}: {error}') from None
        if not (self.names or all_topics or regex is not None):
            raise ValueError('nothing to record: give --topics, -a/--all or -e/--regex')
        self.say = say
        Path(path).parent.mkdir(parents=True, exist_ok=True)     # as ros2 bag record does
        self.writer = BagWriter(path, compression=compression,   # a bad path fails first
                                flush_period=flush_period)
        self.node = rclpy.create_node(node_name, context=context)
        self.clock = self.node.get_clock()
        self.subscriptions: dict[str, object] = {}    # topic -> subscription (None: skipped)

    def wanted(self, topic: str) -> bool:
        """Return whether ``topic`` is one to record."""
        if topic in self.names:
            return True
        if self.pattern is not None and self.pattern.search(topic):
            return True
        return self.all_topics and not topic_or_service_is_hidden(topic)

    def _on_message(self, topic: str):
        writer, clock = self.writer, self.clock

        def callback(data: bytes, info) -> None:
            writer.write(topic, data, clock.now().nanoseconds,
                         info.get('source_timestamp') or None)
        return callback

    def _on_matched(self, topic: str):
        def callback(info) -> None:
            self.say(f'{topic}: {info.current_count} publisher(s)')
        return callback

    def discover(self) -> None:
        """Subscribe to every wanted topic that the graph now has."""
        for topic, types in self.node.get_topic_names_and_types():
            if topic in self.subscriptions or not self.wanted(topic):
                continue
            type_name = types[0]
            definition = type_hash = None          # the bundled ones for KNOWN_TYPES
            try:
                msg_type = message_class(type_name)
                if type_name not in msg_schemas.KNOWN_TYPES:
                    definition, type_hash = msg_schemas.installed_schema(type_name)
            except (OSError, LookupError, ImportError, AttributeError, ValueError) as exc:
                self.say(f'skipping {topic}: {type_name} is not installed ({exc})')
                self.subscriptions[topic] = None
                continue
            offers = [info.qos_profile for info in self.node.get_publishers_info_by_topic(topic)]
            self.writer.add_topic(topic, type_name, [offered_profile(q) for q in offers],
                                  definition=definition, type_hash=type_hash)
            self.subscriptions[topic] = self.node.create_subscription(
                msg_type, topic, self._on_message(topic), recording_qos(offers), raw=True,
                event_callbacks=SubscriptionEventCallbacks(matched=self._on_matched(topic)))
            self.say(f'subscribed to {topic} ({type_name})')

    def matched(self) -> bool:
        """
        Return whether every named topic is subscribed and every subscription matched.

        Matched: with as many publishers as the graph shows on its topic.
        """
        if any(name not in self.subscriptions for name in self.names):
            return False
        return all(sub.get_publisher_count() >= self.node.count_publishers(topic)
                   for topic, sub in self.subscriptions.items() if sub is not None)

    def recording(self) -> list[str]:
        """Return the topics subscribed to."""
        return [t for t, sub in self.subscriptions.items() if sub is not None]

    def count(self, topic: str) -> int:
        """Return how many messages of ``topic`` were written."""
        return self.writer.count(topic) if self.writer.has_topic(topic) else 0

    def summary(self) -> str:
        """Return ``N messages (TOPIC n, ...)``."""
        per_topic = ', '.join(f'{t} {self.count(t)}' for t in self.recording())
        return f'{self.writer.message_count} messages ({per_topic})'

    def close(self) -> None:
        """Close the bag (summary, metadata) and destroy the node."""
        try:
            self.writer.close()
        finally:
            self.node.destroy_node()


def _drain(executor, writer) -> None:
    """Take what waits in the subscriptions' queues: until a few idle spins or DRAIN_LIMIT."""
    end, idle = time.monotonic() + DRAIN_LIMIT, 0
    while idle < DRAIN_SPINS and time.monotonic() < end:
        before = writer.message_count
        executor.spin_once(timeout_sec=0.01)
        idle = idle + 1 if writer.message_count == before else 0


def _spin_while(executor, condition, limit: float) -> None:
    end = time.monotonic() + limit
    while condition() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)


def record_bag(path: str | Path, topics: list[str] = (), duration: float | None = None,
               compression: str = 'zstd', max_messages: int | None = None,
               flush_period: float = 0.5, node_name: str = 'softfinger_recorder',
               all_topics: bool = False, regex: str | None = None,
               discovery_timeout: float = DISCOVERY_TIMEOUT, settle: float = SETTLE) -> int:
    """Record until SIGINT/SIGTERM, ``duration`` seconds or ``max_messages``; return the count."""
    stop: list[bool] = []
    handlers = {}
    recorder = None
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            handlers[sig] = signal.signal(sig, lambda *_: stop.append(True))
        # not sys.argv: our options are not ROS arguments
        rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
        recorder = BagRecorder(path, topics, all_topics, regex, compression, node_name,
                               flush_period=flush_period)
        executor = SingleThreadedExecutor()
        executor.add_node(recorder.node)
        recorder.node.create_timer(0.1, recorder.discover)
        recorder.discover()
        if recorder.names and not (all_topics or regex is not None):
            _spin_while(executor, lambda: not stop and not recorder.matched(), discovery_timeout)
        else:             # no list to wait for: discovery runs its time
            _spin_while(executor, lambda: not stop, min(DISCOVERY_WINDOW, discovery_timeout))
        _spin_while(executor, lambda: not stop, settle)
        waiting = [name for name in recorder.names if name not in recorder.subscriptions]
        later = f" (waiting for {', '.join(waiting)})" if waiting else ''
        _say(f"recording {', '.join(recorder.recording()) or 'nothing yet'}{later}")
        start = time.monotonic()
        while not stop:
            executor.spin_once(timeout_sec=0.05)
            if duration is not None and time.monotonic() - start >= duration:
                break
            if max_messages is not None and recorder.writer.message_count >= max_messages:
                break
            recorder.writer.flush_if_due()      # also when no message comes
        if stop:          # what was delivered before the stop is written too
            _drain(executor, recorder.writer)
    finally:
        if recorder is not None:
            recorder.close()
            _say(recorder.summary())
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
        rclpy.try_shutdown()
    return recorder.writer.message_count
