<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>softfinger_ros</name>
  <version>0.1.0</version>
  <description>
    Quasi-static grasp prediction for two-finger grippers with hemispherical soft fingertips
    (Inoue and Hirai): object pose, fingertip displacements and elastic energy from the finger
    JointState, and grasp stability indices (Cutkosky and Wright, Watanabe) as diagnostics.
  </description>
  <maintainer email="dev@softfinger.invalid">softfinger_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!-- the interface package beside this one (softfinger_msgs/): the action and GraspState -->
  <depend>softfinger_msgs</depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- /tf; on the wheel path scripts/build_msgs.sh builds its TFMessage into the venv -->
  <exec_depend>tf2_msgs</exec_depend>
  <!-- the launch file's robot_description:=true (urdf/softfinger_gripper.urdf) -->
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ros2launch</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- rosdep key of the pip package mcap-ros2-support, which brings mcap with it -->
  <exec_depend>mcap-ros2-support</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
