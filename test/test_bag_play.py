# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
softfinger play into live subscribers (issue 10, items 3-5).

Every message reaches the subscribers it waited for, play after play; --remap; a rosbag2
directory.
"""
import contextlib
from pathlib import Path
import subprocess
import sys
import threading

from conftest import PROCESS_TIMEOUT
import pytest
from softfinger_ros.io import cdr, msg_schemas
from softfinger_ros.io.bag_reader import BagReader
from softfinger_ros.io.bag_writer import BagWriter


BIN = Path(sys.executable).parent
JOINTS = ('right_finger_joint', 'left_finger_joint')


class Counter:
    """Subscriptions in this process, spun by a thread; counts messages per topic and QoS."""

    def __init__(self, ros, subscriptions):
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        self.ros = ros
        self.node = ros.node('play_counter')
        self.lock = threading.Lock()
        self.received: dict[str, list] = {}
        self.subscriptions = []
        for key, (topic, reliability) in subscriptions.items():
            qos = QoSProfile(depth=5000, reliability=ReliabilityPolicy[reliability],
                             durability=DurabilityPolicy.VOLATILE)
            self.received[key] = []
            self.subscriptions.append(
                self.node.create_subscription(JointState, topic, self._callback(key), qos))
        self._start()

    def _start(self):
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _callback(self, key):
        def callback(msg):
            with self.lock:
                self.received[key].append((msg.header.stamp.sec, msg.header.stamp.nanosec))
        return callback

    def _spin(self):
        while not self.stop.is_set():
            self.ros.executor.spin_once(timeout_sec=0.02)

    @contextlib.contextmanager
    def paused(self):
        """Stop spinning while subscriptions come or go (not safe while another thread spins)."""
        self.close()
        try:
            yield
        finally:
            self._start()

    def gate(self):
        """Return one more /joint_states subscriber, for a player that waits for one more."""
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import JointState
        with self.paused():
            return self.node.create_subscription(JointState, '/joint_states', lambda _: None,
                                                 qos_profile_sensor_data)

    def take(self, key):
        with self.lock:
            got, self.received[key] = self.received[key], []
        return got

    def wait_for(self, counts, stall=30.0):
        """
        Wait until each key has its count; False once nothing new arrived for ``stall`` s.

        The deadline follows the progress, so a slow (loaded) delivery is waited for and a lost
        message still ends the wait.
        """
        import time
        seen, end = None, time.monotonic() + stall
        while time.monotonic() < end:
            with self.lock:
                got = [len(self.received[k]) for k in counts]
            if all(g >= n for g, n in zip(got, counts.values())):
                return True
            if got != seen:
                seen, end = got, time.monotonic() + stall
            time.sleep(0.05)
        return False

    def close(self):
        self.stop.set()
        self.thread.join(timeout=PROCESS_TIMEOUT)
        assert not self.thread.is_alive(), 'the spin thread does not stop'


@pytest.fixture
def counter(ros):
    made = []
    yield lambda subscriptions: made.append(Counter(ros, subscriptions)) or made[-1]
    for c in made:
        c.close()


def _bag(path, count, topic='/joint_states', rate_hz=200.0):
    """``count`` JointStates on ``topic``; header.stamp.nanosec is the message's index."""
    with BagWriter(path) as bag:
        bag.add_topic(topic, msg_schemas.JOINT_STATE)
        for i in range(count):
            t = 10**9 + round(i * 1e9 / rate_hz)
            bag.write(topic, cdr.encode_joint_state(cdr.JointState(
                cdr.Header(cdr.Time(1, i), ''), JOINTS, (0.1, 0.1), (), ())), t)
    return path


def _play(*args, timeout=120):
    result = subprocess.run([str(BIN / 'softfinger'), 'play', *map(str, args)],
                            capture_output=True, text=True, timeout=timeout)
    assert result.returncode == 0, result.stderr[-2000:]
    return result


ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ROOT / 'bags' / 'swing_sequence.mcap'


@pytest.fixture
def solver_node():
    proc = subprocess.Popen([str(BIN / 'solver_node'), '--ros-args', '--params-file',
                             str(ROOT / 'config' / 'softfinger.yaml')],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    yield proc
    proc.terminate()
    try:
        proc.wait(timeout=PROCESS_TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _wait(condition, what, timeout=PROCESS_TIMEOUT):
    import time
    end = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < end, what
        time.sleep(0.02)


@pytest.mark.timeout(6 * PROCESS_TIMEOUT)   # ten process starts and plays, ~30 s each loaded
def test_ten_plays_into_a_running_solver_node_lose_nothing(tmp_path, ros, counter, solver_node):
    """
    Every play delivers all 1191 messages to each of three subscribers.

    They are the solver's best-effort input and a best-effort and a reliable subscriber here
    (the solver answers each message with its displacements). play waits for its subscribers as
    its publisher sees them; a best-effort subscriber whose own side has not matched the
    publisher yet drops what arrives, which play covers by its settle time (a loaded host here
    once took longer). So that the count tests delivery and not that race, a fourth subscriber
    (the gate) appears only once the two here have matched the new player on their side, and
    play waits for four.
    """
    from softfinger_ros.tools.process import process_bag

    expected_outputs = process_bag(BUNDLED, tmp_path / 'offline.mcap').written[
        '/fingertip_displacements']
    with BagReader(BUNDLED) as reader:
        stamps = [tuple(cdr.decode_joint_state(m.data).header.stamp) for m in reader.messages()]
    subs = counter({'best_effort': ('/joint_states', 'BEST_EFFORT'),
                    'reliable': ('/joint_states', 'RELIABLE'),
                    'outputs': ('/fingertip_displacements', 'RELIABLE')})
    readers = subs.subscriptions[:2]
    _wait(lambda: subs.subscriptions[2].get_publisher_count() >= 1
          or solver_node.poll() is not None,
          'solver_node never came up')        # its outputs matched
    for play in range(10):
        _wait(lambda: all(r.get_publisher_count() == 0 for r in readers), 'an old player stays')
        player = subprocess.Popen([str(BIN / 'softfinger'), 'play', str(BUNDLED), '--rate', '8',
                                   '--min-subscribers', '4',
                                   '--wait-subscribers', str(PROCESS_TIMEOUT)],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            _wait(lambda: all(r.get_publisher_count() >= 1 for r in readers)
                  or player.poll() is not None,
                  f'play {play}: the readers never matched the player')
            gate = subs.gate()
            _, err = player.communicate(timeout=PROCESS_TIMEOUT)
        finally:
            if player.poll() is None:
                player.kill()
                player.communicate()
        assert player.returncode == 0, err[-2000:]
        with subs.paused():
            subs.node.destroy_subscription(gate)
        complete = subs.wait_for({'best_effort': 1191, 'reliable': 1191,
                                  'outputs': expected_outputs})
        received = [subs.take(key) for key in ('best_effort', 'reliable', 'outputs')]
        got = tuple(len(r) for r in received)
        lost = [[i for i, stamp in enumerate(stamps) if stamp not in set(r)] for r in received]
        assert complete and got == (1191, 1191, expected_outputs), (
            f'play {play}: {got}; indices lost: {[(x[:5], x[-5:]) for x in lost]}')


def test_play_remaps_topics_and_takes_a_rosbag2_directory(tmp_path, counter):
    from test_bag_robust import _rosbag2_directory

    source = _bag(tmp_path / 'namespaced.mcap', 200, topic='/gripper/joint_states')
    directory = _rosbag2_directory(tmp_path / 'recorded', source, splits=2)
    subs = counter({'remapped': ('/joint_states', 'BEST_EFFORT'),
                    'original': ('/gripper/joint_states', 'BEST_EFFORT')})
    result = _play(directory, '--rate', '4', '--remap', '/gripper/joint_states:=/joint_states',
                   '--wait-subscribers', '30')
    assert 'published 200 messages' in result.stdout
    # the rule goes to the player, not to rcl (which would warn of its deprecated remap syntax)
    assert 'deprecated' not in result.stderr and '[rcl]' not in result.stderr, result.stderr
    assert subs.wait_for({'remapped': 200})
    assert subs.take('remapped') == [(1, i) for i in range(200)] and subs.take('original') == []


@pytest.mark.parametrize('rule, reason', [('/gripper/joint_states', 'expected FROM:=TO'),
                                          ('/nope:=/joint_states', 'has no topic /nope'),
                                          ('/gripper/joint_states:=/a b', "'/a b': topic name "
                                           'must not contain')])
def test_bad_remap_is_a_one_line_error(tmp_path, rule, reason):
    bag = _bag(tmp_path / 'namespaced.mcap', 3, topic='/gripper/joint_states')
    result = subprocess.run([str(BIN / 'softfinger'), 'play', str(bag), '--remap', rule,
                             '--wait-subscribers', '0'],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode in (1, 2) and reason in result.stderr
    assert 'Traceback' not in result.stderr
