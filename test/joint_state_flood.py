# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Flood joint_states with valid finger JointStates (~3 kHz) until killed.

A separate process: the load of the shutdown tests (test_nodes_processes.py).
"""
import math
import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState


def main(rate: float) -> None:
    rclpy.init()
    node = rclpy.create_node('joint_state_flood')
    pub = node.create_publisher(JointState, 'joint_states',
                                QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT))
    msg = JointState()
    msg.name = ['right_finger_joint', 'left_finger_joint']
    period, next_t, i = 1.0 / rate, time.monotonic(), 0
    print('flooding', flush=True)
    while True:
        i += 1
        angle = math.radians(8.0 + 4.0 * math.sin(i * 1e-3))
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(1_000_000_000 + i * 333_333, 10**9)
        msg.position = [angle, angle]
        pub.publish(msg)
        next_t += period
        delay = next_t - time.monotonic()
        if delay > 0:
            time.sleep(delay)


if __name__ == '__main__':
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 3000.0)
