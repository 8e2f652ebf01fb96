# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Everything that creates an rclpy node: the four nodes, their runtime, bag play and record.

The nodes (:mod:`.solver_node`, :mod:`.stability_node`, :mod:`.manipulation_node`,
:mod:`.gripper_sim`) are thin shells over :mod:`softfinger_ros.logic`; they share
:mod:`.runtime` (console-script arguments, start-up errors, signals, spinning) and
:mod:`.rclpy_qos` (the contract's QoS as rclpy profiles) and never import one another.
:mod:`.bag_player` and :mod:`.bag_recorder` are ``softfinger play`` and ``softfinger record``.
"""
