# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
# diagnostic_aggregator analyzers for the package's statuses on /diagnostics, grouped for
# rqt_robot_monitor: `ros2 run diagnostic_aggregator aggregator_node --ros-args --params-file
# config/diagnostic_aggregator.yaml`. The statuses are named '<node>: <check>' (docs/nodes.md);
# each analyzer takes its checks by the ': <check>' part, so every namespace's node is grouped.
analyzers:
  ros__parameters:
    path: SoftFinger
    grasp:
      type: diagnostic_aggregator/GenericAnalyzer
      path: Grasp
      contains: [': energy well', ': solver']
      timeout: 5.0
    stability:
      type: diagnostic_aggregator/GenericAnalyzer
      path: Stability
      contains: [': contact stiffness', ': slip/roll', ': manipulability', ': generable wrench']
      timeout: 5.0
    model:
      type: diagnostic_aggregator/GenericAnalyzer
      path: Model
      contains: [': model residual']
      timeout: 5.0
    manipulation:
      type: diagnostic_aggregator/GenericAnalyzer
      path: Manipulation
      contains: [': manipulation']
      timeout: 5.0
