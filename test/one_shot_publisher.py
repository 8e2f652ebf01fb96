# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Publish one std_msgs/Float64 when told: a one-shot goal as a user sends it.

    python one_shot_publisher.py TOPIC VALUE

Creates the publisher, prints ``ready``, publishes VALUE once when a line arrives on stdin, waits
until every matched subscriber acknowledged it (at most 10 s) and exits (test_bag_live.py).
"""
import sys

import rclpy
from rclpy.duration import Duration
from std_msgs.msg import Float64


def main(topic: str, value: float) -> None:
    rclpy.init()
    node = rclpy.create_node('one_shot_publisher')
    pub = node.create_publisher(Float64, topic, 10)
    print('ready', flush=True)
    sys.stdin.readline()
    pub.publish(Float64(data=value))
    pub.wait_for_all_acked(Duration(seconds=10))
    print('published', flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == '__main__':
    main(sys.argv[1], float(sys.argv[2]))
