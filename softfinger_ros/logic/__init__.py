# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The per-message logic of the nodes, without rclpy: what a node does besides talking to DDS.

Everything here takes plain core objects and messages and needs no node or context, so that the
offline tools (:mod:`softfinger_ros.tools.process`) compute exactly what the live nodes publish:
:mod:`.solver_pipeline` (one JointState in, the solver's outputs out; the stamp join of
stability_node), :mod:`.message_conversion` (core objects to and from ROS messages),
:mod:`.status_reporting` (REP-107 statuses, rate-limited checks), :mod:`.solver_statuses` and
:mod:`.stability_statuses` (the statuses on ``/diagnostics``), :mod:`.measurements` and
:mod:`.residual_status` (measurements matched to predictions, the ``model residual`` status),
:mod:`.parameter_specs` (every
ROS parameter: default, unit, range) and :mod:`.params_file` (ROS 2 params files read as rcl
reads them). Imports the core, :mod:`softfinger_ros.io` and :mod:`softfinger_ros.contract`.
"""
