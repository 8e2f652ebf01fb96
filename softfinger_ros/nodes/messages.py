"""Node-free translation between core objects and ROS messages (REP-103 units: m, rad, N, J).

``solver_outputs`` is what solver_node publishes for one solved input; ``solver_output_bytes`` is
the same as CDR bytes, built without message objects, for the node's serialized I/O and the
offline bag processing (the tests check the two are byte-identical).
"""
from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from .. import cdr
from ..grasp_markers import MarkerStyle, grasp_markers
from ..gripper import GraspState, GraspStatus, TwoFingerGripper

FINGERTIP_NAMES = ("right_fingertip", "left_fingertip")


def stamp_to_ns(stamp: Time) -> int:
    """builtin_interfaces/Time -> integer nanoseconds (the join key)."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int) -> Time:
    """Integer nanoseconds -> builtin_interfaces/Time."""
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def copy_stamp(stamp: Time) -> Time:
    return Time(sec=stamp.sec, nanosec=stamp.nanosec)


def quaternion_about_z(theta: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``theta`` [rad] about z."""
    return 0.0, 0.0, math.sin(0.5 * theta), math.cos(0.5 * theta)


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Rotation about z [rad] of a quaternion that rotates about z only."""
    return 2.0 * math.atan2(z, w)


def pose_message(state: GraspState, stamp: Time, frame_id: str) -> PoseStamped:
    """object_pose: the object point (x, y, 0) [m] and orientation theta_obj about z."""
    msg = PoseStamped()
    msg.header.stamp = copy_stamp(stamp)
    msg.header.frame_id = frame_id
    msg.pose.position.x = float(state.x)
    msg.pose.position.y = float(state.y)
    msg.pose.position.z = 0.0
    q = msg.pose.orientation
    q.x, q.y, q.z, q.w = quaternion_about_z(state.theta_obj)
    return msg


def displacement_message(state: GraspState, stamp: Time, frame_id: str) -> JointState:
    """fingertip_displacements: position = (d_r, d_l) [m], effort = normal forces [N]."""
    msg = JointState()
    msg.header.stamp = copy_stamp(stamp)
    msg.header.frame_id = frame_id
    msg.name = list(FINGERTIP_NAMES)
    msg.position = [float(state.d_r), float(state.d_l)]
    msg.effort = [float(state.force_r), float(state.force_l)]
    return msg


def solver_outputs(state: GraspState, stamp: Time, frame_id: str
                   ) -> tuple[PoseStamped | None, JointState | None, Float64 | None]:
    """The messages solver_node publishes for one solved input, each stamped with ``stamp``.

    - ``OK``: (object_pose, fingertip_displacements, potential_energy);
    - ``NO_CONTACT`` (fingers open): (None, zero displacements and forces, energy 0.0);
    - ``OUT_OF_DOMAIN`` / ``NO_MINIMUM``: (None, None, None) -- the model does not hold or there is
      no minimum, so nothing it says about the grasp is right; the case is counted and reported
      in the solver status instead.
    """
    if state.status is GraspStatus.OK:
        energy = Float64(data=float(state.energy))
        return (pose_message(state, stamp, frame_id), displacement_message(state, stamp, frame_id),
                energy)
    if state.status is GraspStatus.NO_CONTACT:
        return None, displacement_message(state, stamp, frame_id), Float64(data=0.0)
    return None, None, None


def solver_output_bytes(state: GraspState, stamp, frame_id: str
                        ) -> tuple[bytes | None, bytes | None, bytes | None]:
    """CDR of ``solver_outputs(state, stamp, frame_id)``: (object_pose, fingertip_displacements,
    potential_energy), None where the node publishes nothing."""
    status = state.status
    if status is GraspStatus.OK:
        sec, nanosec = stamp.sec, stamp.nanosec
        pose = cdr.pose_stamped_bytes(sec, nanosec, frame_id, state.x, state.y, 0.0,
                                      *quaternion_about_z(state.theta_obj))
        disp = cdr.joint_state_bytes(sec, nanosec, frame_id, FINGERTIP_NAMES,
                                     (state.d_r, state.d_l), (), (state.force_r, state.force_l))
        return pose, disp, cdr.encode_float64(state.energy)
    if status is GraspStatus.NO_CONTACT:
        disp = cdr.joint_state_bytes(stamp.sec, stamp.nanosec, frame_id, FINGERTIP_NAMES,
                                     (state.d_r, state.d_l), (), (state.force_r, state.force_l))
        return None, disp, cdr.encode_float64(0.0)
    return None, None, None


def grasp_marker_bytes(gripper: TwoFingerGripper, state: GraspState | None, stamp_ns: int,
                       frame_id: str, style: MarkerStyle) -> bytes:
    """grasp_markers: CDR visualization_msgs/MarkerArray of :func:`grasp_markers` (None: one
    DELETEALL), every marker stamped ``stamp_ns`` in ``frame_id``. solver_node publishes these
    bytes as they are and the offline ``process`` writes them, so both carry the same markers."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return cdr.encode_marker_array(sec, nanosec, frame_id, grasp_markers(gripper, state, style))
