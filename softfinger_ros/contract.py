# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The topic contract: the names, frame and QoS that the nodes, the tools and the bags share.

A leaf module: it imports nothing of this package and nothing of ROS, so that every layer can
read it. Topic names are relative (they follow the node's namespace: ``__ns:=/gripper`` gives
``/gripper/object_pose``) except ``/diagnostics``, ``/clock`` and ``/tf``, which are global by
REP-107, by ROS time and by tf2. QoS profiles are plain data (:class:`QosSpec`);
``softfinger_ros.nodes.rclpy_qos`` turns them into rclpy profiles, ``softfinger_ros.io.qos_yaml``
into the ``offered_qos_profiles`` text of a bag. docs/nodes.md lists the same table for users.
"""

from __future__ import annotations

from dataclasses import dataclass, replace


FRAME_ID = 'gripper_base'
"""The gripper's base frame (docs/model.md, "Frames and signs"): origin at the left finger's
pivot, x towards the right pivot, y along the fingers at zero angle, z = x cross y."""
OBJECT_FRAME_ID = 'object'
"""The object's frame on /tf (parameter ``object_frame_id``): origin at the object_pose point, x
along the left face's inward normal, y along the face, z = x cross y."""

RIGHT_JOINT = 'right_finger_joint'
LEFT_JOINT = 'left_finger_joint'
"""Default JointState names of the finger joints (parameters ``right_joint``, ``left_joint``)."""

SOLVER_NODE = 'solver_node'
STABILITY_NODE = 'stability_node'
MANIPULATION_NODE = 'manipulation_node'
GRIPPER_SIM = 'gripper_sim'
"""Default node names."""

JOINT_STATES = 'joint_states'
OBJECT_POSE = 'object_pose'
FINGERTIP_DISPLACEMENTS = 'fingertip_displacements'
POTENTIAL_ENERGY = 'potential_energy'
SOLVER_STATUS = 'solver_status'
GRASP_MARKERS = 'grasp_markers'
PREDICTED_EFFORT = 'predicted_effort'
DIAGNOSTICS = '/diagnostics'
ORIENTATION_GOAL = 'orientation_goal'
GRASP_FORCE_GOAL = 'grasp_force_goal'
JOINT_TRAJECTORY = 'joint_trajectory'
CLOCK = '/clock'
GRASP_STATE = 'grasp_state'
"""softfinger_msgs/GraspState: solver_node's whole grasp in one stamped message, the one solver
output the other nodes read."""
GRIPPER_MODEL = 'gripper_model'
"""softfinger_msgs/GripperModel: solver_node's model and joint mapping, latched; the other nodes
follow it."""
MANIPULATE = 'manipulate'
"""The softfinger_msgs/action/Manipulate action manipulation_node serves."""
TF = '/tf'
"""tf2's topic of changing transforms (tf2_msgs/TFMessage): solver_node's frame_id -> object."""

SOLVER_OUTPUTS = (OBJECT_POSE, FINGERTIP_DISPLACEMENTS, POTENTIAL_ENERGY)
"""What solver_node publishes for every solved JointState, each with the input's stamp."""

_JOINT_STATE = 'sensor_msgs/msg/JointState'
_DIAGNOSTIC_ARRAY = 'diagnostic_msgs/msg/DiagnosticArray'
_GRASP_STATE = 'softfinger_msgs/msg/GraspState'
_GRIPPER_MODEL = 'softfinger_msgs/msg/GripperModel'
NODE_TOPICS = {
    SOLVER_NODE: {
        'subscribes': ((JOINT_STATES, _JOINT_STATE),),
        'publishes': ((OBJECT_POSE, 'geometry_msgs/msg/PoseStamped'),
                      (FINGERTIP_DISPLACEMENTS, _JOINT_STATE),
                      (POTENTIAL_ENERGY, 'std_msgs/msg/Float64'),
                      (SOLVER_STATUS, _DIAGNOSTIC_ARRAY),
                      (PREDICTED_EFFORT, _JOINT_STATE),
                      (GRASP_STATE, _GRASP_STATE),
                      (GRIPPER_MODEL, _GRIPPER_MODEL),
                      (GRASP_MARKERS, 'visualization_msgs/msg/MarkerArray'),
                      (TF, 'tf2_msgs/msg/TFMessage'))},
    STABILITY_NODE: {
        'subscribes': ((GRASP_STATE, _GRASP_STATE), (GRIPPER_MODEL, _GRIPPER_MODEL),
                       (SOLVER_STATUS, _DIAGNOSTIC_ARRAY), (JOINT_STATES, _JOINT_STATE)),
        'publishes': ((DIAGNOSTICS, _DIAGNOSTIC_ARRAY),)},
    MANIPULATION_NODE: {
        'subscribes': ((JOINT_STATES, _JOINT_STATE),
                       (ORIENTATION_GOAL, 'geometry_msgs/msg/QuaternionStamped'),
                       (GRASP_FORCE_GOAL, 'std_msgs/msg/Float64'),
                       (GRIPPER_MODEL, _GRIPPER_MODEL)),
        'publishes': ((JOINT_TRAJECTORY, 'trajectory_msgs/msg/JointTrajectory'),
                      (DIAGNOSTICS, _DIAGNOSTIC_ARRAY)),
        'serves': ((MANIPULATE, 'softfinger_msgs/action/Manipulate'),)},
    GRIPPER_SIM: {
        'subscribes': ((JOINT_TRAJECTORY, 'trajectory_msgs/msg/JointTrajectory'),),
        'publishes': ((JOINT_STATES, _JOINT_STATE),)},
}
"""Every node's topics (and actions it serves) with their types, by default node name (``-h``
lists them); stability_node also subscribes the measurement topics its parameters name
(``pose_topic``, ...); it reads ``joint_states`` only for the model residual (the inputs' stamps
and measured efforts)."""

INFINITE = (9223372036, 854775807)
"""RMW_DURATION_INFINITE as (sec, nsec)."""
UNSPECIFIED = (0, 0)


@dataclass(frozen=True)
class QosSpec:
    """
    One QoS profile as data, in rosbag2's (Jazzy) names of the policies.

    The defaults are what a recorder sees a default rclpy publisher offer (discovery carries no
    history or depth).
    """

    history: str = 'unknown'
    depth: int = 0
    reliability: str = 'reliable'
    durability: str = 'volatile'
    deadline: tuple[int, int] = INFINITE
    lifespan: tuple[int, int] = INFINITE
    liveliness: str = 'automatic'
    liveliness_lease_duration: tuple[int, int] = INFINITE
    avoid_ros_namespace_conventions: bool = False

    def as_discovered(self) -> QosSpec:
        """Return what a recorder sees this publisher offer: no history or depth."""
        return replace(self, history='unknown', depth=0)

    def with_depth(self, depth: int) -> QosSpec:
        """Return this profile with another keep_last depth."""
        return replace(self, history='keep_last', depth=depth)


def _keep_last(depth: int, reliability: str, durability: str = 'volatile') -> QosSpec:
    return QosSpec(history='keep_last', depth=depth, reliability=reliability,
                   durability=durability)


JOINT_STATES_IN = _keep_last(1000, 'best_effort')
"""Subscriptions to ``joint_states``: best effort matches both reliable publishers
(joint_state_broadcaster) and sensor-data ones; solver_node sets the depth from
``input_queue_depth``."""
SOLVER_OUTPUT = _keep_last(10, 'reliable')
"""solver_node's ``object_pose``, ``fingertip_displacements`` and ``potential_energy``."""
GRASP_STATE_IN = _keep_last(1000, 'reliable')
"""stability_node's subscription to ``grasp_state``: a burst waits here."""
PREDICTED_EFFORT_QOS = _keep_last(10, 'reliable')
"""solver_node's ``predicted_effort``, like its other per-input outputs."""
MEASUREMENTS_IN = _keep_last(1000, 'best_effort')
"""stability_node's subscriptions to measured object poses and fingertip wrenches (sensor data:
best effort matches reliable and best-effort publishers)."""
SOLVER_STATUS_QOS = _keep_last(1, 'reliable', 'transient_local')
"""``solver_status``, latched: a late subscriber reads the last status."""
GRASP_MARKERS_QOS = _keep_last(1, 'reliable', 'transient_local')
"""``grasp_markers``, latched: RViz shows the last grasp at once."""
DIAGNOSTICS_QOS = _keep_last(10, 'reliable')
"""``/diagnostics``, as diagnostic_updater publishes it."""
TRAJECTORY_QOS = _keep_last(10, 'reliable')
"""``joint_trajectory`` (manipulation_node to the driver) and gripper_sim's ``joint_states``."""
GOAL_QOS = _keep_last(10, 'reliable')
"""``orientation_goal`` and ``grasp_force_goal`` subscriptions."""
GRASP_STATE_QOS = _keep_last(10, 'reliable')
"""``grasp_state``, like the other solver outputs."""
GRIPPER_MODEL_QOS = _keep_last(1, 'reliable', 'transient_local')
"""``gripper_model``, latched: a follower started later reads the model at once."""
TF_QOS = _keep_last(100, 'reliable')
"""``/tf``, as tf2's broadcasters publish it (tf2_ros DynamicBroadcasterQoS: reliable, volatile,
depth 100)."""
CLOCK_QOS = _keep_last(100, 'reliable')
"""``/clock`` while ``softfinger play --clock`` runs."""
DEFAULT_OFFER = QosSpec()
"""What a recorder sees a default publisher offer; the offline tools record their outputs so."""
