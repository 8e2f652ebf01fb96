# softfinger_ros parameters: the paper's simulation (Inoue & Hirai 2005, Sec. V-B) and this
# package's default widths. ROS 2 params file; load it into both nodes with
#   ros2 run softfinger_ros solver_node --ros-args --params-file <this file>
#   ros2 run softfinger_ros stability_node --ros-args --params-file <this file>
# One "/**" section (it matches every node, in any namespace): each node takes the parameters it
# declares and ignores the others. The model and the joint mapping are set on solver_node;
# stability_node and manipulation_node start with these values and then follow solver_node's
# (published on its solver_status), so a run-time change is made on solver_node only.
# Everything is in "/**" so that -p on the command line wins over this file: rcl applies a
# node-specific section (e.g. "/**/solver_node") after "/**", where -p values go.
# Doubles must be written with a decimal point (304000.0, not 304000).
/**:
  ros__parameters:
    # model [SI]
    young_modulus: 304000.0        # E [Pa] (0.304 MPa)
    fingertip_radius: 0.020        # a [m] (40 mm diameter)
    finger_length: 0.051           # L [m]
    finger_spacing: 0.070          # W_fi [m] = W_obj + 2a: fingertips just touch at phase 0
    object_width: 0.030            # W_obj [m]
    object_offset: [0.0, 0.0]      # reported point from the object's centre [m] (normal, face)
    # driver joints -> model closing angles: theta = sign * (position - offset) [rad]
    right_joint: right_finger_joint
    left_joint: left_finger_joint
    right_sign: 1
    left_sign: 1
    right_offset: 0.0
    left_offset: 0.0
    min_angle: -1.5707963267948966 # [rad] closing angles outside [min_angle, max_angle] are refused
    max_angle: 1.5707963267948966
    hardware_id: softfinger_gripper

    # solver_node (frame_id: also manipulation_node's frame of the orientation goals)
    frame_id: gripper_base
    status_period: 1.0             # [s] solver_status heartbeat
    input_queue_depth: 1000        # joint_states queue [messages]: 1 s at 1 kHz; every sample is solved in order
    marker_rate: 30.0              # [Hz] grasp_markers (MarkerArray) at most this often; 0 = off
    object_height: 0.05            # [m] display only: the object's extent along its faces
    object_depth: 0.03             # [m] display only: out of the fingers' plane
    publish_tf: true               # the object on /tf: frame_id -> object_frame_id, valid grasps
    object_frame_id: object        # child frame of the object on /tf

    # stability_node (diagnostics_rate: also manipulation_node's status rate)
    diagnostics_rate: 1.0          # /diagnostics [Hz]
    stale_timeout: 3.0             # [s] without solver output -> STALE
    warn_depth_margin_ratio: 0.25  # WARN when a - d < 0.25 a
    warn_tilt_margin: 0.1          # [rad] WARN when the tilt is within this of the model's limit
    warn_rotational_stiffness: 0.0 # [N m/rad] WARN below this; 0 = off
    # stability indices (contact stiffness, slip/roll, manipulability, generable wrench) [SI]
    object_mass: 0.05              # [kg] weight the contacts must hold
    gravity: [0.0, 0.0, -9.81]     # [m/s^2] in gripper_base: fingers' plane horizontal
    external_force: [0.0, 0.0, 0.0]   # [N] extra force on the object's centre, gripper_base
    external_torque: [0.0, 0.0, 0.0]  # [N m] extra torque about the object's centre
    tau_slip: 40000.0              # [Pa] interface shear strength (Cutkosky eq. 2)
    roughness_shear_product: 304000.0  # [Pa] Q (1 - nu^2) tau (Watanabe eq. 24): mu_soft = 1.0 at E = 0.304 MPa
    torsion_shape_constant: 0.6    # alpha_i (Watanabe eq. 25)
    tangential_segments: 8         # L of the friction polyhedron (eq. 29)
    moment_segments: 9             # K of the friction polyhedron (eq. 29)
    finger_stiffness_a: .inf       # [N/m] k_a; .inf = rigid (position-controlled joints)
    finger_stiffness_b: .inf       # [N/m] k_b
    finger_stiffness_alpha: .inf   # [N m/rad] k_alpha
    tangential_stiffness_ratio: 0.3333333333333333  # k_t = ratio * d^2U/dd^2 (Cutkosky Sec. 5.3)
    warn_slip_margin: 2.0          # slip/roll WARN below (ERROR below 1)
    warn_roll_margin: 1.5          # slip/roll WARN below (ERROR below 1)
    warn_manipulability: 0.25      # manipulability WARN when I_m is below
    warn_wrench_load_ratio: 1.0    # generable wrench WARN when I_f < ratio * (m |g| + |F_ext|)
    wrench_period: 0.5             # [s] I_f evaluated at most once per period
    # measurements and the model residual status (docs/calibration.md); '' = no such sensor
    pose_topic: ''                 # PoseStamped of the object's tracked marker
    pose_frame_id: gripper_base
    marker_offset: [0.0, 0.0, 0.0] # [m, m, rad] the object's centre seen from the marker
    right_wrench_topic: ''         # WrenchStamped of a force sensor behind each fingertip
    left_wrench_topic: ''
    right_wrench_frame: ''         # '' = any frame_id
    left_wrench_frame: ''
    right_wrench_axis: '+z'        # the sensor axis along the fingertip's axis, towards the object
    left_wrench_axis: '+z'
    use_effort: false              # compare the finger joints' JointState effort
    right_effort_scale: 1.0        # [1/(N m)] driver effort per N m (1: efforts in N m)
    left_effort_scale: 1.0
    stamp_tolerance: 0.005         # [s] nearest JointState within this, else unmatched
    residual_window: 1.0           # [s]
    residual_warn_orientation: 0.017453292519943295   # [rad] 1 deg (ERROR at 3 deg)
    residual_error_orientation: 0.05235987755982989
    residual_warn_position: 0.001  # [m] (ERROR at 3 mm)
    residual_error_position: 0.003
    residual_warn_force: 1.0       # [N] (ERROR at 3 N)
    residual_error_force: 3.0
    residual_warn_torque: 0.05     # [N m] (ERROR at 0.15 N m)
    residual_error_torque: 0.15

    # manipulation_node (docs/manipulation.md)
    max_joint_velocity: 0.5        # [rad/s] fastest joint motion of the published trajectories
    max_step: 0.008726646259971648 # [rad] (0.5 deg) largest joint motion between trajectory points
    joint_tolerance: 0.02          # [rad] following / reached tolerance
    divergence_timeout: 1.0        # [s] off the plan (or silent) this long -> diverged
    joint_state_timeout: 0.5       # [s] goals refused while the latest joint state is older
    goal_tolerance_force: 0.5      # [N] succeeded only with the solved force within this of the goal
    goal_tolerance_yaw: 0.0017453292519943296   # [rad] (0.1 deg) the same for the yaw
    goal_time: 1.0                 # [s] after the trajectory's end, then aborted if not within them

    # gripper_sim (the stand-in driver; joint names above)
    initial_positions: [0.0, 0.0]  # driver positions [rad] at start: open, the tips just touching
    joint_state_rate: 100.0        # [Hz] joint_states (1 kHz works)
