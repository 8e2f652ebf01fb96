# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The ROS-free core: the papers' models, pure functions and classes in SI units.

Nothing here imports rclpy, a message package or any other layer of this package: the fingertip
model (:mod:`.fingertip`), the two-finger solver (:mod:`.gripper`), the paper's parameters
(:mod:`.paper_parameters`), the swing sequence (:mod:`.swing`), the energy well
(:mod:`.energy_well`), the orientation planner (:mod:`.orientation_planner`), the grasp's marker
geometry (:mod:`.grasp_markers`), the stability indices (:mod:`.stability`), the joint torques
(:mod:`.joint_statics`), what sensors see of a grasp (:mod:`.sensor_model`), the fit of the
model to measurements (:mod:`.calibration`) and one design rated over a task
(:mod:`.design_rating`).
"""
