# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
#
# The model and the joint mapping solver_node solves with (its ROS parameters of the same names),
# published latched (reliable, transient local, depth 1) on gripper_model whenever they change;
# stability_node and manipulation_node follow it. SI units.

# Fully qualified name of the solver_node that publishes it, e.g. /gripper/solver_node.
string solver_node

# The hemispherical fingertip: Young's modulus E [Pa] and radius a [m].
float64 young_modulus
float64 fingertip_radius

# Finger length L, joint axis to fingertip centre [m]; spacing W_fi, left to right joint axis [m].
float64 finger_length
float64 finger_spacing

# Object width W_obj between the two grasped faces [m].
float64 object_width

# The point reported as the object pose, offset from the object's centre [m]:
# [along the left face's inward normal, along the face].
float64[2] object_offset

# The joint mapping: model closing angle theta = sign * (position - offset) [rad].
# JointState names of the right and left finger joints.
string right_joint
string left_joint

# SIGN_CLOSES if the driver's positive direction closes the finger, SIGN_OPENS if it opens it.
int8 SIGN_CLOSES = 1
int8 SIGN_OPENS = -1
int8 right_sign
int8 left_sign

# Driver positions of the joints with the finger parallel (the model's zero) [rad].
float64 right_offset
float64 left_offset

# Closing angles outside [min_angle, max_angle] are refused [rad].
float64 min_angle
float64 max_angle
