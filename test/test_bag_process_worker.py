# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
process with its timers' outputs in a second process writes the one process's bytes (issue 16).

:class:`~softfinger_ros.tools.output_worker.OrderedOutputs` keeps the order of what it is given
whatever the worker's timing, raises a worker's error in its turn, and ``--jobs 1`` and
``--jobs 2`` write the same file.
"""
import gc
import os
from pathlib import Path
import random
import time

import pytest
from softfinger_ros.io.bag_reader import BagReader
from softfinger_ros.tools import process
from softfinger_ros.tools.cli import main
from softfinger_ros.tools.make_bag import make_swing_bag
from softfinger_ros.tools.output_worker import fork_available, OrderedOutputs


ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ROOT / 'bags' / 'swing_sequence.mcap'
needs_fork = pytest.mark.skipif(not fork_available(), reason='no fork on this platform')


class _SlowSquares:
    """A target whose answers take a random time, so they would come back out of order."""

    def __init__(self, seed: int) -> None:
        self.random = random.Random(seed)
        self.calls = 0

    def square(self, x: int) -> bytes:
        self.calls += 1
        time.sleep(self.random.uniform(0.0, 0.003))
        if x == 13:
            raise ValueError('thirteen')
        return str(x * x).encode()


@needs_fork
@pytest.mark.parametrize('parallel', [False, True])
def test_ordered_outputs_keep_the_order_they_were_put_in(parallel):
    written = []
    with OrderedOutputs(lambda *m: written.append(m), _SlowSquares(1), parallel) as outputs:
        assert outputs.parallel == parallel
        expected = []
        for i in range(600):
            if i % 7 == 0:
                outputs.put_call('/call', i, 'square', i % 12)
                expected.append(('/call', str((i % 12) ** 2).encode(), i))
            else:
                outputs.put('/put', b'%d' % i, i)
                expected.append(('/put', b'%d' % i, i))
        outputs.finish()
    assert written == expected


@needs_fork
@pytest.mark.parametrize('parallel', [False, True])
def test_a_worker_error_is_raised_in_its_turn(parallel):
    written = []
    with pytest.raises(ValueError, match='^thirteen$'):
        with OrderedOutputs(lambda *m: written.append(m), _SlowSquares(2), parallel) as outputs:
            for i in range(40):
                outputs.put('/put', b'before', i)
                outputs.put_call('/call', i, 'square', i)
            outputs.finish()
    # everything put before the failing call, nothing after it (in both modes)
    assert [m[2] for m in written] == [i for i in range(13) for _ in (0, 1)] + [13]
    assert written[-1] == ('/put', b'before', 13)


def _messages(path):
    with BagReader(path) as reader:
        return [(m.channel.topic, m.log_time, bytes(m.data)) for m in reader.messages()]


@needs_fork
def test_one_and_two_processes_write_the_same_file(tmp_path, capsys):
    bag = tmp_path / 'swing.mcap'
    make_swing_bag(bag, rate_hz=500, swings=2)
    for jobs in ('1', '2'):
        (tmp_path / jobs).mkdir()
        assert main(['process', str(bag), str(tmp_path / jobs / 'out.mcap'), '--jobs', jobs]) == 0
    one, two = ((tmp_path / jobs / 'out.mcap').read_bytes() for jobs in ('1', '2'))
    assert one == two
    topics = {topic for topic, _, _ in _messages(tmp_path / '2' / 'out.mcap')}
    assert {'/grasp_markers', '/diagnostics', '/object_pose'} <= topics


@needs_fork
def test_a_timer_output_that_fails_fails_process_alike_in_both_modes(tmp_path, monkeypatch):
    bag = tmp_path / 'swing.mcap'
    make_swing_bag(bag, rate_hz=200, swings=1)
    markers = process._TimerOutputs.markers
    calls = []

    def failing(self, state, stamp_ns):         # inherited by the forked worker
        calls.append(stamp_ns)
        if len(calls) == 5:
            raise ValueError('a marker is not finite')
        return markers(self, state, stamp_ns)

    monkeypatch.setattr(process._TimerOutputs, 'markers', failing)
    for parallel in (False, True):
        calls.clear()
        out = tmp_path / f'{parallel}.mcap'
        with pytest.raises(ValueError, match='^a marker is not finite$'):
            process.process_bag(bag, out, parallel=parallel)
        assert not out.exists() and not list(tmp_path.glob('.*.tmp'))


class _Finalised:
    """Garbage in a cycle (as an rclpy node dropped without destroy_node) that logs its end."""

    def __init__(self, log: Path) -> None:
        self.log, self.me = log, self

    def __del__(self) -> None:
        with open(self.log, 'a') as log:
            log.write(f'{os.getpid()}\n')


class _Collector:
    def collect(self) -> bytes:
        return b'%d' % gc.collect()


@needs_fork
def test_the_worker_never_finalises_what_its_parent_left_for_the_collector(tmp_path):
    """
    Only the parent frees its garbage, once each: in the worker, an rclpy node's end segfaulted.

    The worker runs a full collection while the parent's cycles are still uncollected (the
    parent's collector is off until the fork, so that it cannot free them first).
    """
    log = tmp_path / 'finalised.txt'
    gc.collect()
    written = []
    gc.disable()
    try:
        for _ in range(100):
            _Finalised(log)
        outputs = OrderedOutputs(lambda *m: written.append(m), _Collector(), True)
    finally:
        gc.enable()
    with outputs:
        outputs.put_call('/collected', 0, 'collect')
        outputs.finish()
    assert len(written) == 1
    gc.collect()
    pids = log.read_text().split() if log.exists() else []
    assert pids == [str(os.getpid())] * 100, f'finalised in processes {sorted(set(pids))}'
