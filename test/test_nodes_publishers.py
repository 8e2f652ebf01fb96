# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
A second publisher of the finger joints is told on solver_status (WARN and a counter).

solver_node runs as its console script (default executor); the driver publishes from this
process, the second publisher from another. An arm's joint states beside the gripper's and a
driver that moves by a step are no second publisher.
"""
import math
from pathlib import Path
import subprocess
import sys

from diagnostic_msgs.msg import DiagnosticArray
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from softfinger_ros.logic.publisher_sources import SOURCE_JUMP, SWITCHES_KEY
from softfinger_ros.logic.status_reporting import OK, WARN


BIN = Path(sys.executable).parent
SECOND = Path(__file__).resolve().parent / 'finger_joint_publisher.py'
NS = '/pubtest'
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Driver:
    """The gripper's driver: 50 Hz, a slow sine about ``angle`` (far below SOURCE_JUMP a step)."""

    def __init__(self, node, angle_deg):
        self.node = node
        self.angle = math.radians(angle_deg)
        self.pub = node.create_publisher(JointState, f'{NS}/joint_states', 10)
        self.k = 0
        self.timer = node.create_timer(0.02, self._tick)

    def _tick(self):
        self.k += 1
        msg = JointState()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.name = ['right_finger_joint', 'left_finger_joint']
        a = self.angle + 0.01 * math.sin(0.1 * self.k)
        msg.position = [a, a]
        self.pub.publish(msg)


@pytest.fixture
def solver(tmp_path):
    log = (tmp_path / 'solver.log').open('w')
    popen = subprocess.Popen([str(BIN / 'solver_node'), '--ros-args', '-r', f'__ns:={NS}',
                              '-p', 'status_period:=0.2'], stdout=subprocess.DEVNULL, stderr=log)
    started = []

    def second(*args):
        started.append(subprocess.Popen([sys.executable, str(SECOND), f'{NS}/joint_states',
                                         *map(str, args)], stdout=subprocess.DEVNULL))
        return started[-1]
    yield second
    for process in [*started, popen]:
        if process.poll() is None:
            process.terminate()
            process.wait(timeout=30)
    log.close()


def _status(statuses):
    return {kv.key: kv.value for kv in statuses[-1].values} if statuses else {}


def test_a_second_publisher_is_warned_about_and_counted(ros, solver):
    node = ros.node('driver')
    statuses = []
    node.create_subscription(DiagnosticArray, f'{NS}/solver_status',
                             lambda m: statuses.extend(m.status), LATCHED)
    driver = Driver(node, 5.0)

    def inputs_beyond(key, count):
        return lambda: int(_status(statuses).get(key, '0')) > count
    assert ros.spin_until(inputs_beyond('solved ok', 20), timeout=60.0), _status(statuses)
    assert statuses[-1].level == OK and _status(statuses)[SWITCHES_KEY] == '0'

    # an arm's joint_state_broadcaster on the same topic: other joints only, not counted
    solver(10.0, 30.0, 'shoulder_joint', 'elbow_joint')
    assert ros.spin_until(inputs_beyond('other joints only', 10), timeout=60.0)
    # the driver moves by a step of 2 SOURCE_JUMP and stays there: one source, no switch
    done = int(_status(statuses)['solved ok'])
    driver.angle += 2 * SOURCE_JUMP
    assert ros.spin_until(inputs_beyond('solved ok', done + 20), timeout=60.0)
    assert statuses[-1].level == OK and _status(statuses)[SWITCHES_KEY] == '0', statuses[-1]

    # a stand-in driver left running: the finger joints at another angle, 10 Hz
    second_driver = solver(10.0, math.degrees(driver.angle) - 7.0)
    assert ros.spin_until(lambda: statuses[-1].level == WARN, timeout=60.0), statuses[-1]
    assert 'more than one publisher' in statuses[-1].message
    assert int(_status(statuses)[SWITCHES_KEY]) >= 1
    # gone: the WARN clears (2 s after the last switch), the counter stays
    second_driver.terminate()
    second_driver.wait(timeout=30)
    switches = int(_status(statuses)[SWITCHES_KEY])
    assert ros.spin_until(lambda: statuses[-1].level == OK, timeout=60.0), statuses[-1]
    assert int(_status(statuses)[SWITCHES_KEY]) >= switches
