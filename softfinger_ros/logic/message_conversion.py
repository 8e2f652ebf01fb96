# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Node-free translation between core objects and ROS messages (REP-103 units: m, rad, N, J).

``solver_outputs`` is what solver_node publishes for one solved input; ``solver_output_bytes`` is
the same as CDR bytes, built without message objects, for the node's serialized I/O and the
offline bag processing (the tests check the two are byte-identical). ``transform_bytes`` and
``transform_message`` are the object's pose as a tf2_msgs/TFMessage on /tf.
"""
from __future__ import annotations

import math
import struct

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
import numpy as np
from sensor_msgs.msg import JointState
from softfinger_ros.core.frames import quaternion_about_z
from softfinger_ros.core.grasp_markers import grasp_markers, MarkerStyle
from softfinger_ros.core.gripper import GraspState, GraspStatus, TwoFingerGripper
from softfinger_ros.io import cdr
from std_msgs.msg import Float64


FINGERTIP_NAMES = ('right_fingertip', 'left_fingertip')


def stamp_to_ns(stamp: Time) -> int:
    """builtin_interfaces/Time -> integer nanoseconds (the join key)."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int) -> Time:
    """Integer nanoseconds -> builtin_interfaces/Time."""
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def copy_stamp(stamp: Time) -> Time:
    return Time(sec=stamp.sec, nanosec=stamp.nanosec)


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
    """
    Return the messages solver_node publishes for one solved input, each stamped with ``stamp``.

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


class _OutputEncoder:
    """
    The encoder behind ``solver_output_bytes`` for one frame_id.

    The constant parts of the three messages (header frame_id, fingertip names, counts, padding)
    are encoded once, so a message is one ``pack``.
    """

    __slots__ = ('pose', 'pose_block', 'disp', 'disp_head', 'disp_middle')

    def __init__(self, frame_id: str) -> None:
        self.pose, self.pose_block = cdr.pose_stamped_layout(frame_id)
        layout, plan = cdr.joint_state_layout(frame_id, FINGERTIP_NAMES, (2, 0, 2))
        head, position, middle, effort = plan     # up to position, its run, the counts, effort
        if (position, effort) != (0, 2):
            raise AssertionError(f'unexpected JointState plan {plan!r}')
        self.disp, self.disp_head, self.disp_middle = layout, head, middle

    def encode(self, state: GraspState, sec: int, nanosec: int):
        status = state.status
        if status is not _OK and status is not _NO_CONTACT:
            return None, None, None
        disp = self.disp.pack(cdr.ENCAPSULATION, sec, nanosec, self.disp_head, state.d_r,
                              state.d_l, self.disp_middle, state.force_r, state.force_l)
        if status is _NO_CONTACT:
            return None, disp, cdr.encode_float64(0.0)
        pose = self.pose.pack(cdr.ENCAPSULATION, sec, nanosec, self.pose_block, state.x, state.y,
                              0.0, *quaternion_about_z(state.theta_obj))
        return pose, disp, cdr.encode_float64(state.energy)


_OK, _NO_CONTACT = GraspStatus.OK, GraspStatus.NO_CONTACT
_output_encoders: dict[str, _OutputEncoder] = {}


def solver_output_bytes(state: GraspState, stamp, frame_id: str
                        ) -> tuple[bytes | None, bytes | None, bytes | None]:
    """
    Return the CDR of ``solver_outputs(state, stamp, frame_id)``.

    (object_pose, fingertip_displacements, potential_energy), None where the node publishes
    nothing.
    """
    encoder = _output_encoders.get(frame_id)
    if encoder is None:
        if len(_output_encoders) >= 64:
            _output_encoders.clear()
        encoder = _output_encoders[frame_id] = _OutputEncoder(frame_id)
    return encoder.encode(state, stamp.sec, stamp.nanosec)


def quaternions_about_z(theta) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the z and w components of :func:`quaternion_about_z` of each of ``theta`` [rad].

    Bit for bit: ``math``'s sine and cosine, not numpy's.
    """
    half = (0.5 * np.asarray(theta, dtype=float)).tolist()
    return (np.fromiter(map(math.sin, half), float, len(half)),
            np.fromiter(map(math.cos, half), float, len(half)))


def solver_output_rows(frame_id: str, sec, nanosec, contact: bool, x, y, theta_obj, d_r, d_l,
                       force_r, force_l, energy) -> tuple:
    """
    Return :func:`solver_output_bytes` of many valid grasps, or of many without contact, as rows.

    Arrays of one value per state (``cdr.pack_rows``): (object_pose, fingertip_displacements,
    potential_energy), object_pose None without ``contact``.
    """
    disp = cdr.joint_state_rows(sec, nanosec, frame_id, FINGERTIP_NAMES, (d_r, d_l), (),
                                (force_r, force_l))
    count = len(disp)
    if not contact:
        return None, disp, cdr.pack_rows(cdr.FLOAT64_LAYOUT, count, cdr.ENCAPSULATION, 0.0)
    layout, block = cdr.pose_stamped_layout(frame_id)
    pose = cdr.pack_rows(layout, count, cdr.ENCAPSULATION, sec, nanosec, block, x, y, 0.0, 0.0,
                         0.0, *quaternions_about_z(theta_obj))
    return pose, disp, cdr.pack_rows(cdr.FLOAT64_LAYOUT, count, cdr.ENCAPSULATION, energy)


def grasp_marker_bytes(gripper: TwoFingerGripper, state: GraspState | None, stamp_ns: int,
                       frame_id: str, style: MarkerStyle) -> bytes:
    """
    Return grasp_markers: the CDR visualization_msgs/MarkerArray of :func:`grasp_markers`.

    ``state`` None gives one DELETEALL. Every marker is stamped ``stamp_ns`` in ``frame_id``.
    solver_node publishes these bytes as they are and the offline ``process`` writes them, so
    both carry the same markers.
    """
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return cdr.encode_marker_array(sec, nanosec, frame_id, grasp_markers(gripper, state, style))


def predicted_effort_message(efforts: tuple[float, float], stamp: Time, frame_id: str,
                             joints: tuple[str, str]) -> JointState:
    """
    Return predicted_effort: the driver's two joint names, ``effort`` = their torques [N m].

    In the driver's convention (``sign * tau``), no positions or velocities.
    """
    msg = JointState()
    msg.header.stamp = copy_stamp(stamp)
    msg.header.frame_id = frame_id
    msg.name = list(joints)
    msg.effort = [float(efforts[0]), float(efforts[1])]
    return msg


def predicted_effort_bytes(efforts: tuple[float, float], stamp, frame_id: str,
                           joints: tuple[str, str]) -> bytes:
    """Return the CDR of :func:`predicted_effort_message`."""
    return cdr.joint_state_bytes(stamp.sec, stamp.nanosec, frame_id, joints, (), (), efforts)


def predicted_effort_rows(efforts: tuple, sec, nanosec, frame_id: str,
                          joints: tuple[str, str]) -> np.ndarray:
    """Return many :func:`predicted_effort_bytes` as rows: ``efforts`` (right, left) arrays."""
    return cdr.joint_state_rows(sec, nanosec, frame_id, joints, (), (), efforts)


_tf_layouts: dict[tuple[str, str], tuple[struct.Struct, bytes]] = {}


def _tf_layout(frame_id: str, child_frame_id: str) -> tuple[struct.Struct, bytes]:
    """
    Return the compiled CDR of a TFMessage holding one TransformStamped.

    ``layout.pack(ENCAPSULATION, 1, sec, nanosec, block, tx, ty, tz, qx, qy, qz, qw)``; ``block``
    holds both frame names, padded so the doubles are 8-aligned.
    """
    key = (frame_id, child_frame_id)
    cached = _tf_layouts.get(key)
    if cached is None:
        block = b''
        for name in key:
            block += bytes(-(12 + len(block)) % 4)      # after count, sec, nanosec
            raw = name.encode() + b'\x00'
            block += struct.pack('<I', len(raw)) + raw
        block += bytes(-(12 + len(block)) % 8)
        if len(_tf_layouts) >= 64:
            _tf_layouts.clear()
        cached = _tf_layouts[key] = (struct.Struct(f'<4sIiI{len(block)}s7d'), block)
    return cached


def _transform_values(state: GraspState) -> tuple[float, ...]:
    """Return the object frame's translation and rotation: the object_pose point and theta."""
    return (float(state.x), float(state.y), 0.0, *quaternion_about_z(state.theta_obj))


def transform_bytes(state: GraspState, stamp_ns: int, frame_id: str,
                    child_frame_id: str) -> bytes:
    """
    Return the CDR tf2_msgs/TFMessage of the object's pose: ``frame_id`` -> ``child_frame_id``.

    One transform, stamped ``stamp_ns``: the object_pose point and orientation (a valid grasp).
    """
    layout, block = _tf_layout(frame_id, child_frame_id)
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return layout.pack(cdr.ENCAPSULATION, 1, sec, nanosec, block, *_transform_values(state))


def transform_message(state: GraspState, stamp_ns: int, frame_id: str, child_frame_id: str):
    """Return :func:`transform_bytes` as a tf2_msgs/TFMessage object (``--io messages``)."""
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage      # not a wheel: built into the venv (build_msgs.sh)

    t = TransformStamped()
    t.header.stamp = ns_to_stamp(stamp_ns)
    t.header.frame_id = frame_id
    t.child_frame_id = child_frame_id
    values = _transform_values(state)
    tr, q = t.transform.translation, t.transform.rotation
    tr.x, tr.y, tr.z = values[:3]
    q.x, q.y, q.z, q.w = values[3:]
    return TFMessage(transforms=[t])
