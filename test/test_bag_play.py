# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
softfinger play into live subscribers (issue 10, items 3-5).

Every message reaches the subscribers it waited for, play after play; --remap; a rosbag2
directory.
"""
from pathlib import Path
import subprocess
import sys
import threading

import pytest
from softfinger_ros.io import cdr, msg_schemas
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
        for key, (topic, reliability) in subscriptions.items():
            qos = QoSProfile(depth=5000, reliability=ReliabilityPolicy[reliability],
                             durability=DurabilityPolicy.VOLATILE)
            self.received[key] = []
            self.node.create_subscription(JointState, topic, self._callback(key), qos)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _callback(self, key):
        def callback(msg):
            with self.lock:
                self.received[key].append(msg.header.stamp.nanosec)
        return callback

    def _spin(self):
        while not self.stop.is_set():
            self.ros.executor.spin_once(timeout_sec=0.02)

    def take(self, key):
        with self.lock:
            got, self.received[key] = self.received[key], []
        return got

    def wait_for(self, counts, timeout=20.0):
        import time
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with self.lock:
                if all(len(self.received[k]) >= n for k, n in counts.items()):
                    return True
            time.sleep(0.05)
        return False

    def close(self):
        self.stop.set()
        self.thread.join(timeout=5)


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
    proc.wait(timeout=20)


def test_ten_plays_into_a_running_solver_node_lose_nothing(tmp_path, ros, counter, solver_node):
    """
    Every play delivers all 1191 messages to each of three subscribers.

    They are the solver's best-effort input and a best-effort and a reliable subscriber here
    (the solver answers each message with its displacements).
    """
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from softfinger_ros.tools.process import process_bag

    expected_outputs = process_bag(BUNDLED, tmp_path / 'offline.mcap').written[
        '/fingertip_displacements']
    subs = counter({'best_effort': ('/joint_states', 'BEST_EFFORT'),
                    'reliable': ('/joint_states', 'RELIABLE')})
    outputs = []
    subs.node.create_subscription(JointState, '/fingertip_displacements',
                                  lambda m: outputs.append(m),
                                  QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE))
    assert subs.wait_for({}, timeout=1)
    import time
    end = time.monotonic() + 30          # the solver node is up (its outputs matched)
    while not subs.node.get_publishers_info_by_topic('/fingertip_displacements'):
        assert time.monotonic() < end, 'solver_node never came up'
        time.sleep(0.1)
    for play in range(10):
        _play(BUNDLED, '--rate', '8', '--min-subscribers', '3', '--wait-subscribers', '30')
        complete = subs.wait_for({'best_effort': 1191, 'reliable': 1191})
        end = time.monotonic() + 20
        while len(outputs) < expected_outputs and time.monotonic() < end:
            time.sleep(0.05)
        got = (len(subs.take('best_effort')), len(subs.take('reliable')), len(outputs))
        assert complete and got == (1191, 1191, expected_outputs), f'play {play}: {got}'
        outputs.clear()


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
    assert subs.take('remapped') == list(range(200)) and subs.take('original') == []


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
