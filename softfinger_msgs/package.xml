<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!-- Copyright 2026 softfinger_ros developers -->
<!-- SPDX-License-Identifier: Apache-2.0 -->
<package format="3">
  <name>softfinger_msgs</name>
  <version>0.1.0</version>
  <description>
    Interfaces of softfinger_ros: the Manipulate action (object yaw and grasp normal force goals
    for manipulation_node) and the GraspState message (the stamped grasp solver_node predicts:
    object pose, fingertip displacements, normal forces, joint torques, elastic energy, status).
  </description>
  <maintainer email="dev@softfinger.invalid">softfinger_ros developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
