# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
SIGINT and SIGTERM at any time of a node's or the softfinger command's life (issue 19, 9 and 13).

A node exits 0 without a traceback, the command prints one line and exits 130 (143 for
SIGTERM), more signals every 20 ms until it exits (Ctrl-C held down) change nothing, and Ctrl-C
during ``process`` keeps what was done: ``OUT.partial.mcap`` holds exactly what processing those
inputs alone writes. The first signal comes while the heavy imports run (rclpy's or numpy's
native library is being mapped, ``/proc/PID/maps``), and the program's own handlers must already
be installed (``/proc/PID/status``); only the interpreter's own start-up, tens of milliseconds
before the entry point runs, is not covered.
"""
import os
from pathlib import Path
import re
import select
import signal
import subprocess
import sys
import time

import pytest
from softfinger_ros.io import msg_schemas
from softfinger_ros.io.bag_reader import BagReader
from softfinger_ros.io.bag_writer import BagWriter
from softfinger_ros.tools.make_bag import make_swing_bag


BIN = Path(sys.executable).parent
pytestmark = pytest.mark.skipif(not Path('/proc/self/status').exists(),
                                reason='reads /proc/PID/status')


def _status_mask(pid: int, field: str) -> int:
    status = Path(f'/proc/{pid}/status').read_text()
    return next(int(line.split()[1], 16) for line in status.splitlines()
                if line.startswith(f'{field}:'))


def _loaded(pid: int, library: str) -> bool:
    try:
        return library in Path(f'/proc/{pid}/maps').read_text()
    except OSError:
        return False


_started: list[subprocess.Popen] = []


@pytest.fixture(autouse=True)
def _no_child_left():
    """Kill what a test started and left running (e.g. after a failed assertion)."""
    yield
    while _started:
        child = _started.pop()
        if child.poll() is None:
            child.kill()
        child.communicate()


def _start(command, cwd, library: str, timeout=60.0) -> subprocess.Popen:
    """
    Start ``command``; return as soon as its heavy imports began (``library`` is mapped).

    Its own handlers must be installed by then (SIGTERM among its caught signals), which is what
    handling signals from the first line of main means.
    """
    child = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             cwd=cwd)
    _started.append(child)
    deadline = time.monotonic() + timeout
    while not _loaded(child.pid, library):
        assert child.poll() is None, child.communicate()
        assert time.monotonic() < deadline, f'{library} was never loaded'
        time.sleep(0.001)
    assert _status_mask(child.pid, 'SigCgt') >> (signal.SIGTERM - 1) & 1, \
        f'no SIGTERM handler yet while {library} loads'
    return child


def _signal(child: subprocess.Popen, signum: int, again: bool, timeout=120.0):
    """Send ``signum``; if ``again``, every 20 ms until the child exits (Ctrl-C held down)."""
    child.send_signal(signum)
    deadline = time.monotonic() + timeout
    while again and child.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
        try:
            child.send_signal(signum)
        except ProcessLookupError:
            break
    out, err = child.communicate(timeout=timeout)
    return child.returncode, out, err


# the signal comes as the heavy imports start (_start) or at a later stage of the start-up, when
# its library is mapped: DDS (rclpy.init) or the node's publishers (diagnostic_msgs' type support)
NODES = [('solver_node', signal.SIGINT, False, None),
         ('stability_node', signal.SIGTERM, False, None),
         ('manipulation_node', signal.SIGINT, True, None),
         ('gripper_sim', signal.SIGTERM, True, None),
         ('solver_node', signal.SIGINT, True, 'libfastrtps.so'),
         ('solver_node', signal.SIGTERM, False, 'libdiagnostic_msgs__rosidl_typesupport_c')]


def _reach(child: subprocess.Popen, library: str | None, timeout=300.0) -> None:
    """Wait until ``child`` mapped ``library`` (a later stage of its start-up), if one is given."""
    deadline = time.monotonic() + timeout
    while library is not None and not _loaded(child.pid, library):
        assert child.poll() is None, child.communicate()
        assert time.monotonic() < deadline, f'{library} was never loaded'
        time.sleep(0.001)


@pytest.mark.parametrize('node, signum, double, stage', NODES,
                         ids=[f'{n}-{s.name}-{"held" if t else "once"}-{d or "imports"}'
                              for n, s, t, d in NODES])
def test_a_node_stopped_during_start_up_exits_0_quietly(tmp_path, node, signum, double, stage):
    child = _start([str(BIN / node)], tmp_path, '_rclpy_pybind11')
    _reach(child, stage)
    status, out, err = _signal(child, signum, double)
    assert status == 0, err
    assert 'Traceback' not in err and 'KeyboardInterrupt' not in err, err


def test_a_running_node_with_ctrl_c_held_exits_0(tmp_path):
    child = _start([str(BIN / 'solver_node')], tmp_path, '_rclpy_pybind11')
    ready, _, _ = select.select([child.stderr], [], [], 60.0)
    line = child.stderr.readline() if ready else ''
    assert 'subscribes' in line, line       # the start-up log line: it is spinning now
    status, _, err = _signal(child, signal.SIGINT, True)
    assert status == 0 and 'Traceback' not in err, err


# a later stage of the command's start-up: its modules imported, the output worker being started
# (multiprocessing's C part mapped)
TOOLS = [(signal.SIGINT, False, None), (signal.SIGINT, True, None),
         (signal.SIGTERM, False, '_multiprocessing.cpython'), (signal.SIGTERM, True, None)]


@pytest.mark.parametrize('signum, double, stage', TOOLS,
                         ids=[f'{s.name}-{"held" if t else "once"}-{d or "imports"}'
                              for s, t, d in TOOLS])
def test_the_command_stopped_during_start_up_prints_one_line(tmp_path, signum, double, stage):
    bag = Path(__file__).resolve().parents[1] / 'bags' / 'swing_sequence.mcap'
    child = _start([str(BIN / 'softfinger'), 'process', str(bag), 'out.mcap'], tmp_path,
                   '_multiarray_umath')
    _reach(child, stage)
    status, out, err = _signal(child, signum, double)
    name = signal.Signals(signum).name
    assert status == 128 + signum, err
    assert re.fullmatch(rf'softfinger: interrupted by {name}(: .*)?\n', err), err
    assert not (tmp_path / 'out.mcap').exists()
    assert not list(tmp_path.glob('.out.mcap.*'))            # no temporary left behind


def _first_inputs(bag: Path, count: int, path: Path) -> None:
    """Write the first ``count`` messages of ``bag`` to ``path`` (same times, same bytes)."""
    with BagReader(bag) as reader, BagWriter(path) as out:
        out.add_topic('/joint_states', msg_schemas.JOINT_STATE)
        for k, message in enumerate(reader.messages()):
            if k == count:
                break
            out.write('/joint_states', bytes(message.data), message.log_time,
                      message.publish_time)


def _messages(path: Path):
    with BagReader(path) as reader:
        return [(m.channel.topic, m.log_time, bytes(m.data)) for m in reader.messages()]


@pytest.mark.parametrize('signum, double', [(signal.SIGINT, False), (signal.SIGINT, True),
                                            (signal.SIGTERM, False)],
                         ids=['SIGINT-once', 'SIGINT-held', 'SIGTERM-once'])
def test_ctrl_c_during_process_keeps_exactly_what_was_processed(tmp_path, signum, double):
    bag = tmp_path / 'swing.mcap'
    make_swing_bag(bag, rate_hz=1000, swings=15)             # 59,901 inputs: seconds of work
    child = _start([str(BIN / 'softfinger'), 'process', str(bag), 'out.mcap'], tmp_path,
                   '_multiarray_umath')
    deadline = time.monotonic() + 120
    while True:                              # processing: a first chunk of outputs is written
        temporary = list(tmp_path.glob('.out.mcap.*.tmp'))
        if temporary and temporary[0].stat().st_size > 1 << 20:
            break
        assert child.poll() is None and time.monotonic() < deadline, child.communicate()
        time.sleep(0.005)
    status, out, err = _signal(child, signum, double)
    name = signal.Signals(signum).name
    assert status == 128 + signum and out == '', err
    match = re.fullmatch(rf'softfinger: interrupted by {name}: {re.escape(str(bag))}: stopped '
                         r'after (\d+) input messages; what was done is kept in '
                         rf'{re.escape("out.partial.mcap")}\n', err)
    assert match, err
    count = int(match.group(1))
    assert 1000 < count < 59_901
    assert sorted(p.name for p in tmp_path.iterdir()) == ['out.partial.mcap', 'swing.mcap']
    # the partial output is what a run over those inputs alone writes, message for message
    _first_inputs(bag, count, tmp_path / 'first.mcap')
    done = subprocess.run([str(BIN / 'softfinger'), 'process', 'first.mcap', 'whole.mcap'],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    partial = _messages(tmp_path / 'out.partial.mcap')
    assert partial == _messages(tmp_path / 'whole.mcap')
    assert sum(1 for topic, _, _ in partial if topic == '/fingertip_displacements') == count


BLAS_THREADS = """
import os, sys, threading, time
sys.argv = ['x']
started = []                                    # every thread Python starts (e.g. a bag writer's)
_start = threading.Thread.start
threading.Thread.start = lambda self: (_start(self), started.append(self))
if {node}:
    import signal
    from softfinger_ros.nodes import console_scripts
    console_scripts.stop_request()              # a stop already requested: the node won't run
    os.kill(os.getpid(), signal.SIGINT)
    console_scripts.solver_node()
else:
    from softfinger_ros.tools.cli import main
    main(['make-bag', {bag!r}, '--swings', '1'])
import numpy                                    # loaded by then: OpenBLAS started its threads
# a joined thread can still be ending in the kernel (in /proc/self/task) for a while on a loaded
# machine: wait until every ended one is gone, so only the threads that live are counted
ended = [t.native_id for t in started if not t.is_alive()]
deadline = time.monotonic() + 120
while any(os.path.exists(f'/proc/self/task/{{tid}}') for tid in ended):
    assert time.monotonic() < deadline, 'an ended thread never left /proc/self/task'
    time.sleep(0.005)
print(os.environ.get('OPENBLAS_NUM_THREADS'), len(os.listdir('/proc/self/task')))
"""


def _blas_run(tmp_path, node: bool, preset: str | None) -> tuple[str, int]:
    env = {k: v for k, v in os.environ.items() if k != 'OPENBLAS_NUM_THREADS'}
    if preset is not None:
        env['OPENBLAS_NUM_THREADS'] = preset
    code = BLAS_THREADS.format(node=node, bag=str(tmp_path / 'swing.mcap'))
    done = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    value, threads = done.stdout.split()[-2:]
    return value, int(threads)


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason='OpenBLAS starts no thread on one core')
@pytest.mark.parametrize('node', [False, True])
def test_entry_points_keep_openblas_in_one_thread_unless_told(tmp_path, node):
    """The package's small matrices gain nothing from OpenBLAS's threads, which spin on a core."""
    value, threads = _blas_run(tmp_path, node, None)
    told, told_threads = _blas_run(tmp_path, node, '2')
    assert (value, told) == ('1', '2')
    assert threads < told_threads           # OpenBLAS's workers (numpy's, scipy's) only if told
    if not node:
        assert threads == 1                 # the interpreter's own alone (rclpy starts others)


def test_gripper_sim_prints_a_start_up_line_like_the_other_nodes():
    """Its joints, start, rate and resolved topics, in one log line (issue 28)."""
    node = subprocess.Popen([str(BIN / 'gripper_sim'), '--ros-args', '-r', '__ns:=/startup',
                             '-p', 'joint_state_rate:=250.0'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and not any('publishes' in x for x in lines):
            ready, _, _ = select.select([node.stdout], [], [], 1.0)
            if ready:
                line = node.stdout.readline()
                if not line:
                    break
                lines.append(line.rstrip('\n'))
        node.send_signal(signal.SIGINT)
        assert node.wait(timeout=300) == 0
    finally:
        if node.poll() is None:
            node.kill()
            node.wait()
    started = [x for x in lines if 'publishes' in x]
    assert len(started) == 1, lines
    assert started[0].endswith(
        '[startup.gripper_sim]: joints right_finger_joint, left_finger_joint from [0.0, 0.0] '
        'rad at 250 Hz; subscribes /startup/joint_trajectory; publishes /startup/joint_states')
