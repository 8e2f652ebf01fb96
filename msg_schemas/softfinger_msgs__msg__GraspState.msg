# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
#
# The quasi-static grasp solver_node predicts for one JointState (Inoue & Hirai 2005): SI units,
# REP-103 frames. Values the status leaves undefined are NaN.

# stamp: that of the JointState it was solved from; frame_id: the frame of pose (gripper_base).
std_msgs/Header header

# The object point (object_offset, default the object's centre) [m] and the object's
# orientation about z. NaN without contact and without a minimum.
geometry_msgs/Pose pose

# Fingertip displacements (compression depth) of the right and left fingertip [m].
float64 d_r
float64 d_l

# Normal force of the right and left fingertip on the object [N].
float64 normal_force_r
float64 normal_force_l

# Torques the right and left finger joints hold, tau_i = dU/dtheta_i with the object held [N m],
# in the model's convention: closing positive (a positive torque resists closing), NOT the
# driver's sign; a driver's effort is sign * tau_i of the joint mapping.
float64 torque_r
float64 torque_l

# Elastic potential energy of both fingertips together (eq. 27) [J].
float64 potential_energy

# The model's closing angles of the right and left finger the state was solved for [rad]:
# theta_i = sign_i * (position_i - offset_i) of the JointState (GripperModel's joint mapping).
float64 theta_r
float64 theta_l

# The object's orientation about z as solved [rad] (the same as pose.orientation, without the
# quaternion's rounding). NaN without contact and without a minimum.
float64 theta_obj

# Rotational stiffness d^2 U*/d theta_obj^2 of the reduced energy at the minimum [N m/rad].
# NaN without contact and without a minimum.
float64 rotational_stiffness

# The input's case, as solver_status's 'last input case' names it; every other case (a
# rejected JointState, a non-finite solution) publishes no GraspState.
uint8 STATUS_OK = 1             # tracked local minimum inside the model's validity domain
uint8 STATUS_NO_CONTACT = 2     # fingers open: zero displacements, forces, torques and energy
uint8 STATUS_OUT_OF_DOMAIN = 3  # a minimum, but a fingertip is beyond the model's validity limits
uint8 STATUS_NO_MINIMUM = 4     # the minimum was lost (the object is squeezed out): NaN values
uint8 status

================================================================================
MSG: geometry_msgs/Pose
# A representation of pose in free space, composed of position and orientation.

Point position
Quaternion orientation

================================================================================
MSG: geometry_msgs/Point
# This contains the position of a point in free space
float64 x
float64 y
float64 z

================================================================================
MSG: geometry_msgs/Quaternion
# This represents an orientation in free space in quaternion form.

float64 x 0
float64 y 0
float64 z 0
float64 w 1

================================================================================
MSG: std_msgs/Header
# Standard metadata for higher-level stamped data types.
# This is generally used to communicate timestamped data
# in a particular coordinate frame.

# Two-integer timestamp that is expressed as seconds and nanoseconds.
builtin_interfaces/Time stamp

# Transform frame with which this data is associated.
string frame_id

================================================================================
MSG: builtin_interfaces/Time
# This message communicates ROS Time defined here:
# https://design.ros2.org/articles/clock_and_time.html

# The seconds component, valid over all int32 values.
int32 sec

# The nanoseconds component, valid in the range [0, 1e9), to be added to the seconds component. 
# e.g.
# The time -1.7 seconds is represented as {sec: -2, nanosec: 3e8}
# The time 1.7 seconds is represented as {sec: 1, nanosec: 7e8}
uint32 nanosec
