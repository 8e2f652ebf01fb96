# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Bytes and files: CDR, MCAP bags, message definitions and recorded QoS, without rclpy.

:mod:`.cdr` (the few message types the package reads and writes, as ROS 2's CDR),
:mod:`.bag_reader` and :mod:`.bag_writer` (rosbag2-compatible MCAP), :mod:`.msg_schemas` (the
ros2msg definitions a bag embeds), :mod:`.qos_yaml` (rosbag2's ``offered_qos_profiles``) and
:mod:`.bag_topics` (finding the nodes' topics in a bag). Imports only
:mod:`softfinger_ros.contract`.
"""
