# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Start softfinger_ros's nodes in one namespace with one params file.

    ros2 launch softfinger_ros softfinger.launch.py namespace:=/gripper

Arguments (``ros2 launch softfinger_ros softfinger.launch.py --show-args``): ``namespace``,
``params_file`` (default: the installed config/softfinger.yaml), ``solver``, ``stability``,
``manipulation``, ``sim`` (which nodes to start; the stand-in driver gripper_sim is off by
default), ``joint_states`` (the topic the nodes read the finger joints from, and gripper_sim
publishes on; e.g. ``/joint_states`` for a whole-robot joint_state_broadcaster), ``log_level``,
``use_sim_time`` (every node, robot_state_publisher too, on /clock's time) and
``robot_description`` (start robot_state_publisher with the installed
urdf/softfinger_gripper.urdf where it is installed; where not, say so and start the rest).
docs/nodes.md, "Launching", describes each.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, LogInfo, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

PACKAGE = 'softfinger_ros'
URDF = 'softfinger_gripper.urdf'
NODES = (
    ('solver', 'solver_node', 'true', 'start solver_node (pose, displacements, energy, /tf)'),
    ('stability', 'stability_node', 'true', 'start stability_node (stability on /diagnostics)'),
    ('manipulation', 'manipulation_node', 'true',
     'start manipulation_node (orientation and force goals to a joint trajectory)'),
    ('sim', 'gripper_sim', 'false', 'start gripper_sim, the stand-in driver (no hardware)'),
)


def _sim_time():
    return {'use_sim_time': ParameterValue(LaunchConfiguration('use_sim_time'), value_type=bool)}


def _robot_state_publisher(context):
    """Return robot_state_publisher with the gripper's URDF, or a plain line if it is missing."""
    if LaunchConfiguration('robot_description').perform(context) != 'true':
        return []
    from ament_index_python.packages import (get_package_share_directory,
                                             PackageNotFoundError)
    urdf = f'{get_package_share_directory(PACKAGE)}/urdf/{URDF}'
    try:
        get_package_share_directory('robot_state_publisher')
    except PackageNotFoundError:
        return [LogInfo(msg=f'robot_description:=true: robot_state_publisher is not installed '
                            f'(apt: ros-jazzy-robot-state-publisher), so it is not started; the '
                            f'nodes run without it and the URDF is {urdf}')]
    with open(urdf) as file:
        description = file.read()
    return [Node(package='robot_state_publisher', executable='robot_state_publisher',
                 namespace=LaunchConfiguration('namespace'),
                 parameters=[{'robot_description': ParameterValue(description, value_type=str)},
                             _sim_time()],
                 remappings=[('joint_states', LaunchConfiguration('joint_states'))],
                 output='screen', emulate_tty=True)]


def generate_launch_description() -> LaunchDescription:
    """Return the launch description: the arguments, one Node action per node, the URDF's."""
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
        DeclareLaunchArgument('use_sim_time', default_value='false', choices=['true', 'false'],
                              description='every node on /clock (e.g. softfinger play --clock)'),
        DeclareLaunchArgument('robot_description', default_value='false',
                              choices=['true', 'false'],
                              description=f'start robot_state_publisher with urdf/{URDF} '
                                          '(where it is installed)'),
    ] + [DeclareLaunchArgument(name, default_value=default, description=description,
                               choices=['true', 'false'])
         for name, _, default, description in NODES]
    nodes = [
        Node(package=PACKAGE, executable=executable, name=executable,
             namespace=LaunchConfiguration('namespace'),
             parameters=[LaunchConfiguration('params_file'), _sim_time()],
             remappings=[('joint_states', LaunchConfiguration('joint_states'))],
             ros_arguments=['--log-level', LaunchConfiguration('log_level')],
             output='screen', emulate_tty=True, condition=IfCondition(LaunchConfiguration(name)))
        for name, executable, _, _ in NODES]
    return LaunchDescription(arguments + nodes + [OpaqueFunction(function=_robot_state_publisher)])
