# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Start softfinger_ros's nodes in one namespace with one params file.

    ros2 launch softfinger_ros softfinger.launch.py namespace:=/gripper

Arguments (``ros2 launch softfinger_ros softfinger.launch.py --show-args``): ``namespace``,
``params_file`` (default: the installed config/softfinger.yaml), ``solver``, ``stability``,
``manipulation``, ``sim`` (which nodes to start; the stand-in driver gripper_sim is off by
default), ``joint_states`` (the topic the nodes read the finger joints from, and gripper_sim
publishes on; e.g. ``/joint_states`` for a whole-robot joint_state_broadcaster) and
``log_level``. docs/nodes.md, "Launching", describes each.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

PACKAGE = 'softfinger_ros'
NODES = (
    ('solver', 'solver_node', 'true', 'start solver_node (pose, displacements, energy)'),
    ('stability', 'stability_node', 'true', 'start stability_node (stability on /diagnostics)'),
    ('manipulation', 'manipulation_node', 'true',
     'start manipulation_node (orientation and force goals to a joint trajectory)'),
    ('sim', 'gripper_sim', 'false', 'start gripper_sim, the stand-in driver (no hardware)'),
)


def generate_launch_description() -> LaunchDescription:
    """Return the launch description: the arguments, then one Node action per node."""
    default_params = PathJoinSubstitution([FindPackageShare(PACKAGE), 'config', 'softfinger.yaml'])
    arguments = [
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of every node, e.g. /gripper'),
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS 2 params file of every node'),
        DeclareLaunchArgument('joint_states', default_value='joint_states',
                              description='finger JointState topic (relative: in the namespace)'),
        DeclareLaunchArgument('log_level', default_value='info',
                              description='log level of every node'),
    ] + [DeclareLaunchArgument(name, default_value=default, description=description,
                               choices=['true', 'false'])
         for name, _, default, description in NODES]
    nodes = [
        Node(package=PACKAGE, executable=executable, name=executable,
             namespace=LaunchConfiguration('namespace'),
             parameters=[LaunchConfiguration('params_file')],
             remappings=[('joint_states', LaunchConfiguration('joint_states'))],
             ros_arguments=['--log-level', LaunchConfiguration('log_level')],
             output='screen', emulate_tty=True, condition=IfCondition(LaunchConfiguration(name)))
        for name, executable, _, _ in NODES]
    return LaunchDescription(arguments + nodes)
