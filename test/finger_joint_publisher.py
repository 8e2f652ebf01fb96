# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Publish finger JointStates at a constant angle until killed: a second publisher of the joints.

    python finger_joint_publisher.py TOPIC RATE ANGLE_DEG [JOINT ...]

A separate process, as a stand-in driver left running beside the real one would be
(test_nodes_publishers.py); without JOINT names it publishes the two finger joints.
"""
import math
import sys
import time

import rclpy
from sensor_msgs.msg import JointState


def main(topic: str, rate: float, angle: float, joints: list[str]) -> None:
    rclpy.init()
    node = rclpy.create_node('second_publisher')
    pub = node.create_publisher(JointState, topic, 10)
    msg = JointState()
    msg.name = joints or ['right_finger_joint', 'left_finger_joint']
    msg.position = [math.radians(angle)] * len(msg.name)
    period, next_t = 1.0 / rate, time.monotonic()
    while True:
        msg.header.stamp = node.get_clock().now().to_msg()
        pub.publish(msg)
        next_t += period
        time.sleep(max(0.0, next_t - time.monotonic()))


if __name__ == '__main__':
    main(sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4:])
