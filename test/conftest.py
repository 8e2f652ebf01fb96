# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Test isolation: every test process gets a ROS domain of its own and localhost-only discovery.

Set before rclpy is imported anywhere, so the suite never touches the user's ROS graph (their
ROS_DOMAIN_ID is never used, even next to a live system), DDS traffic never leaves this machine
and concurrent runs (developers, CI, parallel sessions) and the parallel workers of one run
(pytest-xdist, ``-n``) do not see each other's nodes: a derived domain is claimed with a lock
file, so no two live test processes on this machine hold the same one. Each worker has its own
temporary directory (``TMPDIR``, under pytest's basetemp). Tests marked ``serial`` run alone,
after the parallel part, on one worker (:class:`SerialLastScheduling`); docs/benchmarks.md.
"""
import fcntl
import os
from pathlib import Path
import re
import resource
import tempfile
import time as _time

import pytest


# the user's own ROS_DOMAIN_ID, kept for the workers: the domain the controller claims below
# replaces ROS_DOMAIN_ID in the environment they inherit, and they must avoid the user's too
USER_DOMAIN = 'SOFTFINGER_TEST_USER_ROS_DOMAIN_ID'
os.environ.setdefault(USER_DOMAIN, os.environ.get('ROS_DOMAIN_ID', ''))
SAFE_DOMAINS = range(1, 102)   # 0..101 are safe for any participant count on Linux; 0 is default
MAX_DOMAIN = 232
# one lock directory for every test process of this machine, nested runs too (they inherit the
# variable, not the worker's TMPDIR)
DOMAIN_LOCKS = Path(os.environ.setdefault('SOFTFINGER_TEST_DOMAIN_LOCKS', os.path.join(
    tempfile.gettempdir(), 'softfinger_ros-test-domains')))
SERIAL_GROUP = 'serial'


def worker_index(environ) -> int:
    """Return the pytest-xdist worker's number (``gw3`` -> 3), 0 outside xdist."""
    match = re.fullmatch(r'gw(\d+)', environ.get('PYTEST_XDIST_WORKER', ''))
    return int(match[1]) if match else 0


def domain_candidates(environ, pid: int) -> list[int]:
    """
    Return the ROS domains this test process may take, in the order it tries them.

    ``SOFTFINGER_TEST_DOMAIN_ID`` if set (separates concurrent runs on purpose): that domain for
    the first (or only) worker, the next ones (never the user's ROS_DOMAIN_ID nor 0) for the
    other workers. Else every domain in 1..101 but the user's ROS_DOMAIN_ID, starting at one
    derived from the PID, so that concurrent runs seldom have to try twice.
    """
    user = environ.get(USER_DOMAIN, environ.get('ROS_DOMAIN_ID', '')).strip()
    explicit = environ.get('SOFTFINGER_TEST_DOMAIN_ID', '').strip()
    if explicit:
        base = int(explicit)
        if not 0 <= base <= MAX_DOMAIN:
            raise ValueError(f'SOFTFINGER_TEST_DOMAIN_ID must be in 0..{MAX_DOMAIN}, '
                             f'got {explicit!r}')
        others = [d for d in range(base + 1, MAX_DOMAIN + 1) if str(d) != user]
        worker = worker_index(environ)
        if worker > len(others):
            raise ValueError(f'SOFTFINGER_TEST_DOMAIN_ID={base} leaves no domain <= '
                             f'{MAX_DOMAIN} for worker {worker}')
        return [([base] + others)[worker]]
    candidates = [d for d in SAFE_DOMAINS if str(d) != user]
    start = pid % len(candidates)
    return candidates[start:] + candidates[:start]


_held_locks: list[int] = []      # the open lock files: the domain is this process's until exit


def claim_domain(candidates: list[int], locks: Path = DOMAIN_LOCKS) -> int:
    """
    Return the first of ``candidates`` no other live process holds, and hold it until exit.

    A domain is held by an exclusive ``flock`` on ``locks/DOMAIN.lock``, released by the kernel
    when the process ends however it ends (the file is not inherited by its children). A single
    candidate (an explicit domain) is taken even when held, and held too if it is free, so that
    derived domains avoid it. RuntimeError when every one of several is held.
    """
    locks.mkdir(parents=True, exist_ok=True)
    for domain in candidates:
        fd = os.open(locks / f'{domain}.lock', os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            if len(candidates) == 1:
                return domain
            continue
        _held_locks.append(fd)
        return domain
    raise RuntimeError(f'every ROS domain of {candidates[0]}..{candidates[-1]} is held by other '
                       f'test processes ({locks})')


def suite_domain_id(environ, pid: int, locks: Path = DOMAIN_LOCKS) -> int:
    """Return (and claim) the ROS domain of this test process (:func:`domain_candidates`)."""
    return claim_domain(domain_candidates(environ, pid), locks)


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
            # a message wakes it at once; the timeout paces only the predicates on other things
            # (a process's exit, a file, the clock): an idle wake-up of an executor with three
            # nodes costs 8 % of a core at 100 Hz, 2 % at 20 Hz, in every waiting test process
            self.executor.spin_once(timeout_sec=0.05)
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


class ConsoleScript:
    """One of the package's console scripts as a subprocess, its output in a log file."""

    def __init__(self, log_path, name, *args):
        import subprocess
        import sys
        from pathlib import Path
        self.log = Path(log_path)
        self.file = self.log.open('w')
        self.popen = subprocess.Popen([str(Path(sys.executable).parent / name), *map(str, args)],
                                      stdout=self.file, stderr=subprocess.STDOUT)

    def stop(self) -> tuple[int, str]:
        """SIGINT (a kill after 60 s without exit); return (exit status, log)."""
        import signal
        import subprocess
        if self.popen.poll() is None:
            self.popen.send_signal(signal.SIGINT)
            try:
                self.popen.wait(timeout=60)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
        self.file.close()
        return self.popen.returncode, self.log.read_text()


def cpu_seconds_of(run):
    """
    Return ``(run(), the CPU seconds [user + sys] of the processes it ran and waited for)``.

    A bound on how fast a command answers, timed by its CPU, holds on a loaded machine, where
    wall time also counts the waits for a core; a command that hangs waiting is caught by
    ``run``'s own timeout instead.
    """
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    result = run()
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return result, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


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


# ---- parallel runs (pytest-xdist): own temporary directories, serial tests last and alone -------
@pytest.fixture(scope='session', autouse=True)
def _own_temporary_directory(tmp_path_factory):
    """
    ``TMPDIR`` (and :mod:`tempfile`) of this test process: a directory of its own basetemp.

    With xdist each worker has its own basetemp (``popen-gwN``), so what tests, nodes, Dask or
    the tools put into a temporary directory is never another worker's.
    """
    path = tmp_path_factory.getbasetemp() / 'tmpdir'
    path.mkdir(exist_ok=True)
    saved = os.environ.get('TMPDIR')
    os.environ['TMPDIR'] = str(path)
    tempfile.tempdir = None
    yield path
    if saved is None:
        os.environ.pop('TMPDIR', None)
    else:
        os.environ['TMPDIR'] = saved
    tempfile.tempdir = None


def pytest_configure(config):
    if hasattr(config, 'workerinput'):
        # a worker tells the controller each test's xdist_group (what --dist loadgroup does),
        # so SerialLastScheduling knows the serial tests
        config.option.loadgroup = True


# the slowest modules, longest first (their tests' summed wall time in a 3-worker run,
# docs/benchmarks.md), handed out first and in this order: a two-minute module that starts last
# makes the run two minutes longer than its other workers
SLOW_FIRST = ('test_bag_live.py', 'test_calibration_commands.py', 'test_nodes_manipulation.py',
              'test_design.py', 'test_nodes_build.py', 'test_bag_play.py',
              'test_calibration_independent.py', 'test_nodes_processes.py',
              'test_calibration_multi.py', 'test_bag_refusals.py', 'test_docs_commands.py',
              'test_signal_handling.py', 'test_parameter_service.py', 'test_bag_files.py',
              'test_flake8.py')


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(config, items):
    """
    Order the tests: the slow modules' first, those marked ``serial`` last.

    The same order in every xdist worker (each collects); whole modules move, so a module's
    fixtures still serve its tests in a row. The serial ones join the xdist group serial.
    """
    serial = [item for item in items if item.get_closest_marker('serial')]
    for item in serial:
        item.add_marker(pytest.mark.xdist_group(SERIAL_GROUP))
    chosen = set(serial)
    rest = [item for item in items if item not in chosen]
    rest.sort(key=lambda item: SLOW_FIRST.index(item.path.name) if item.path.name in SLOW_FIRST
              else len(SLOW_FIRST))                     # stable: a module stays together
    items[:] = rest + serial


try:
    from xdist.scheduler import LoadScheduling
except ImportError:             # pytest without xdist: the serial tests just run last
    LoadScheduling = None
else:
    class SerialLastScheduling(LoadScheduling):
        """
        xdist's load scheduling of the parallel tests, then the serial ones alone.

        The tests marked ``serial`` are held back until every other test has run: then every
        worker but one is shut down and, once their last tests ended, the serial tests go to
        that one worker, in collection order, with no other test running. The parallel tests
        are handed out by whole modules (:meth:`_send_tests`).
        """

        def __init__(self, config, log=None):
            super().__init__(config, log)
            self.serial: list[int] = []        # indices not yet sent
            self.serial_node = None

        def add_node_collection(self, node, collection, group_names=None):
            super().add_node_collection(node, collection, group_names)
            if group_names is not None and not self.serial and self.collection is None:
                self.serial = [i for i, g in enumerate(group_names) if g == SERIAL_GROUP]

        @property
        def tests_finished(self):
            return not self.serial and super().tests_finished

        @property
        def has_pending(self):
            return bool(self.serial) or super().has_pending

        def schedule(self):
            if self.collection is not None or not self.serial:
                return super().schedule()
            if not self._check_nodes_have_same_collection():
                self.log('**Different tests collected, aborting run**')
                return
            self.collection = next(iter(self.node2collection.values()))
            held = set(self.serial)
            self.pending[:] = [i for i in range(len(self.collection)) if i not in held]
            if self.maxschedchunk is None:
                self.maxschedchunk = len(self.collection)
            chunk = max(2, min(len(self.pending) // len(self.nodes) // 4, self.maxschedchunk))
            # one module to each worker in turn until each has its chunk: the slow modules,
            # first in the order (SLOW_FIRST), are spread over the workers, not all on the first
            while self.pending:
                short = [n for n in self.nodes if len(self.node2pending[n]) < chunk]
                if not short:
                    break
                for node in short:
                    self._send_tests(node, 1)
            self._send_serial_when_alone()

        def _send_tests(self, node, num):
            """
            Send the next ``num`` pending tests to ``node``, and the rest of the last one's module.

            So a module's tests all run on one worker and its module fixtures (a colcon build,
            nodes, fits) are set up once in the run, not once per worker that gets some of them.
            """
            num = min(num, len(self.pending))
            if num > 0:
                module = self._module(self.pending[num - 1])
                while num < len(self.pending) and self._module(self.pending[num]) == module:
                    num += 1
            super()._send_tests(node, num)

        def _module(self, index):
            return self.collection[index].split('::', 1)[0]

        def check_schedule(self, node, duration=0):
            if self.pending or not self.serial:
                return super().check_schedule(node, duration)
            self._send_serial_when_alone()

        def mark_test_complete(self, node, item_index, duration=0):
            super().mark_test_complete(node, item_index, duration)
            self._send_serial_when_alone()

        def remove_node(self, node):
            crashed = super().remove_node(node)
            if node is self.serial_node:
                self.serial_node = None
            self._send_serial_when_alone()
            return crashed

        def _send_serial_when_alone(self):
            if self.pending or not self.serial or not self.nodes:
                return
            if self.serial_node is None:
                running = [n for n in self.nodes if not n.shutting_down]
                if not running:
                    return
                self.serial_node = min(running, key=lambda n: len(self.node2pending[n]))
            others = [n for n in self.nodes if n is not self.serial_node]
            for node in others:
                if not node.shutting_down:
                    node.shutdown()         # it runs its last queued test, then ends
            if any(self.node2pending[n] for n in others):
                return                      # a parallel test still runs
            serial, self.serial = self.serial, []
            self.node2pending[self.serial_node].extend(serial)
            self.serial_node.send_runtest_some(serial)
            self.serial_node.shutdown()

    @pytest.hookimpl(tryfirst=True, optionalhook=True)
    def pytest_xdist_make_scheduler(config, log):
        if config.getvalue('dist') == 'load':
            return SerialLastScheduling(config, log)
        return None
