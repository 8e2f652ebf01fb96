# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Test isolation: every test run gets a ROS domain of its own and localhost-only discovery.

Set before rclpy is imported anywhere, so the suite never touches the user's ROS graph (their
ROS_DOMAIN_ID is never used, even next to a live system), DDS traffic never leaves this machine
and concurrent runs (developers, CI, parallel sessions) do not see each other's nodes.
"""
import os
import time as _time

import pytest


USER_ROS_DOMAIN_ID = os.environ.get('ROS_DOMAIN_ID')
SAFE_DOMAINS = range(1, 102)   # 0..101 are safe for any participant count on Linux; 0 is default


def suite_domain_id(environ, pid: int) -> int:
    """
    Return the ROS domain of this test run.

    ``SOFTFINGER_TEST_DOMAIN_ID`` if set (separates concurrent runs on purpose), else one
    derived from the PID in 1..101 that is not the user's ROS_DOMAIN_ID (nor the default 0).
    """
    explicit = environ.get('SOFTFINGER_TEST_DOMAIN_ID', '').strip()
    if explicit:
        domain = int(explicit)
        if not 0 <= domain <= 232:
            raise ValueError(f'SOFTFINGER_TEST_DOMAIN_ID must be in 0..232, got {explicit!r}')
        return domain
    user = environ.get('ROS_DOMAIN_ID', '').strip()
    candidates = [d for d in SAFE_DOMAINS if str(d) != user]
    return candidates[pid % len(candidates)]


os.environ['ROS_DOMAIN_ID'] = str(suite_domain_id(os.environ, os.getpid()))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_STATIC_PEERS', None)      # no unicast peers of the user's set-up either
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
os.environ.setdefault('MPLBACKEND', 'Agg')


# A console script's start (imports of rclpy, numpy, scipy; DDS discovery) takes about 2 s on a
# quiet machine and more than 30 s on a loaded 2-core host: every wait on a process (its start,
# its lines, joining the graph, its exit) is a condition, and this deadline only ends a failure.
PROCESS_TIMEOUT = 300.0


# ---- ROS fixtures of the node tests (test_nodes_*.py) -------------------------------------------
class RosHarness:
    """One rclpy Context and SingleThreadedExecutor per test; waits on conditions, never sleeps."""

    def __init__(self, args=None):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        self.context = Context()
        rclpy.init(args=args, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def node(self, name):
        return self.add(self.rclpy.create_node(name, context=self.context))

    def spin_until(self, predicate, timeout=10.0):
        """Spin until ``predicate()`` is true; returns its final value (False on timeout)."""
        deadline = _time.monotonic() + timeout
        while not predicate():
            if _time.monotonic() > deadline:
                return predicate()
            self.executor.spin_once(timeout_sec=0.01)
        return True

    def wait_matched(self, *endpoints, timeout=10.0):
        """Wait until every publisher has a subscription and every subscription a publisher."""
        def matched():
            for e in endpoints:
                count = (e.get_subscription_count() if hasattr(e, 'get_subscription_count')
                         else e.get_publisher_count())
                if count < 1:
                    return False
            return True
        assert self.spin_until(matched, timeout), 'endpoints never matched'

    def close(self):
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
        self.rclpy.try_shutdown(context=self.context)


def timers_calling(node, callback):
    """Return the node's timers whose callback is ``callback`` (e.g. a bound method of it)."""
    return [t for t in node.timers if t.callback == callback]


class NodeCounts:
    """
    Count a node's own timer ticks and publications, on the node itself.

    ``ticks``: the calls of its timer whose callback is ``callback``; ``published``: what
    ``publisher`` published, in order. So "nothing more was published" and "heartbeats only" are
    read from the node after a counted number of ticks, not guessed from a quiet wait of a
    subscriber nor bounded by wall-clock time.
    """

    def __init__(self, node, callback, publisher):
        self.ticks, self.published = 0, []
        (timer,) = timers_calling(node, callback)
        tick, publish = timer.callback, publisher.publish

        def counted_tick():
            self.ticks += 1
            tick()

        def counted_publish(msg):
            self.published.append(msg)
            publish(msg)
        timer.callback, publisher.publish = counted_tick, counted_publish


@pytest.fixture
def ros():
    harness = RosHarness()
    yield harness
    harness.close()


@pytest.fixture
def ros_factory():
    """Make harnesses with custom rclpy args (e.g. --params-file); all are closed at the end."""
    made = []

    def make(args=None):
        made.append(RosHarness(args))
        return made[-1]

    yield make
    for harness in made:
        harness.close()
