<?xml version="1.0"?>
<!-- Copyright 2026 softfinger_ros developers -->
<!-- SPDX-License-Identifier: Apache-2.0 -->
<!--
  The two-finger gripper of Inoue & Hirai (ICRA 2005) with the values of config/softfinger.yaml:
  finger length L = 0.051 m (joint axis to fingertip centre), finger spacing W_fi = 0.070 m
  (left joint axis to right joint axis), hemispherical fingertips of radius a = 0.020 m.
  Frames as docs/model.md, "Frames and signs": gripper_base has its origin on the left joint axis,
  x towards the right joint axis, y along the fingers at zero angle, z out of the fingers' plane.
  The joints are the params file's right_joint / left_joint; their positions are the driver's,
  and theta = sign * (position - offset) with sign 1 and offset 0 closes both fingers for a
  positive position: the right finger turns about +z, the left about -z. A fingertip's frame is
  the model's: origin at the centre of the hemisphere's flat base, z along its axis towards the
  object. test/test_urdf.py checks all of this against the params file and the model.
  Each fingertip is drawn as the unit hemisphere of meshes/hemisphere.stl scaled by a (flat base
  at the origin, dome along z); it collides as the sphere of that hemisphere (URDF has no
  hemisphere primitive), whose back half lies in the finger.
-->
<robot name="softfinger_gripper">
  <material name="finger_grey"><color rgba="0.25 0.25 0.25 1.0"/></material>
  <material name="fingertip_green"><color rgba="0.20 0.70 0.30 0.9"/></material>

  <link name="gripper_base">
    <visual>
      <origin xyz="0.035 -0.006 0" rpy="0 0 0"/>
      <geometry><box size="0.082 0.012 0.03"/></geometry>
      <material name="finger_grey"/>
    </visual>
  </link>

  <joint name="right_finger_joint" type="revolute">
    <parent link="gripper_base"/>
    <child link="right_finger"/>
    <origin xyz="0.070 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="10.0" velocity="0.5"/>
  </joint>
  <link name="right_finger">
    <visual>
      <origin xyz="0.006 0.0255 0" rpy="0 0 0"/>
      <geometry><box size="0.012 0.051 0.02"/></geometry>
      <material name="finger_grey"/>
    </visual>
  </link>
  <joint name="right_fingertip_joint" type="fixed">
    <parent link="right_finger"/>
    <child link="right_fingertip"/>
    <origin xyz="0 0.051 0" rpy="0 -1.5707963267948966 0"/>
  </joint>
  <link name="right_fingertip">
    <visual>
      <geometry>
        <mesh filename="package://softfinger_ros/urdf/meshes/hemisphere.stl"
              scale="0.020 0.020 0.020"/>
      </geometry>
      <material name="fingertip_green"/>
    </visual>
    <collision>
      <geometry><sphere radius="0.020"/></geometry>
    </collision>
  </link>

  <joint name="left_finger_joint" type="revolute">
    <parent link="gripper_base"/>
    <child link="left_finger"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="10.0" velocity="0.5"/>
  </joint>
  <link name="left_finger">
    <visual>
      <origin xyz="-0.006 0.0255 0" rpy="0 0 0"/>
      <geometry><box size="0.012 0.051 0.02"/></geometry>
      <material name="finger_grey"/>
    </visual>
  </link>
  <joint name="left_fingertip_joint" type="fixed">
    <parent link="left_finger"/>
    <child link="left_fingertip"/>
    <origin xyz="0 0.051 0" rpy="0 1.5707963267948966 0"/>
  </joint>
  <link name="left_fingertip">
    <visual>
      <geometry>
        <mesh filename="package://softfinger_ros/urdf/meshes/hemisphere.stl"
              scale="0.020 0.020 0.020"/>
      </geometry>
      <material name="fingertip_green"/>
    </visual>
    <collision>
      <geometry><sphere radius="0.020"/></geometry>
    </collision>
  </link>
</robot>
