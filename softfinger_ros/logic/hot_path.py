# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The hot path: solver_node's and ``softfinger process``'s per-input output encoders.

One encoder per output type -- :func:`object_pose`, :func:`fingertip_displacements`,
:func:`potential_energy`, :func:`predicted_effort`, :func:`grasp_state`, :func:`transform` (/tf)
-- used by the live node and by ``process`` alike. Each takes a block of solved inputs field by
field (stamps and named fields of :class:`~softfinger_ros.core.gripper.GraspState`) and returns
the CDR of each input's message:

- numpy arrays of n values (``process``'s runs): a structured array whose row i holds input i's
  message (:func:`~softfinger_ros.io.cdr.pack_rows`; ``rows[i].tobytes()``);
- a block of one, as scalars (a live input): its bytes, by one
  ``struct.pack`` of a layout compiled once per frame_id. Both give the same bytes (tested).

The speed tricks live here and in the hand-written CDR of :mod:`softfinger_ros.io.cdr` (compiled
``struct`` layouts, ``tuple.__new__``), nowhere else: ``__class__ is`` type tests instead of
``isinstance``, the length-1 fast path, quaternions by ``math``'s sine and cosine so an array
encodes bit for bit as one value does. Everything else reads fields by name.
"""
from __future__ import annotations

import math
import struct

import numpy as np
from softfinger_ros.core.frames import quaternion_about_z
from softfinger_ros.io import cdr


FINGERTIP_NAMES = ('right_fingertip', 'left_fingertip')
STATUS_OK, STATUS_NO_CONTACT = 1, 2    # softfinger_msgs/GraspState.STATUS_OK, _NO_CONTACT

_ENC = cdr.ENCAPSULATION
_FLOAT64 = cdr.FLOAT64_LAYOUT
_LIMIT = 64
_ARRAY = np.ndarray
_U32 = struct.Struct('<I')
_displacement_layouts: dict[str, tuple] = {}
_tf_layouts: dict[tuple[str, str], tuple] = {}


def _one(sec) -> bool:
    """Return whether ``sec`` is one input's (a scalar), not an array of a block's."""
    return sec.__class__ is not _ARRAY


def quaternions_about_z(theta) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the z and w components of :func:`quaternion_about_z` of each of ``theta`` [rad].

    Bit for bit: ``math``'s sine and cosine, not numpy's.
    """
    half = (0.5 * np.asarray(theta, dtype=float)).tolist()
    return (np.fromiter(map(math.sin, half), float, len(half)),
            np.fromiter(map(math.cos, half), float, len(half)))


def object_pose(frame_id: str, sec, nanosec, x, y, theta_obj):
    """geometry_msgs/PoseStamped: the object point (x, y, 0) [m], orientation theta_obj about z."""
    layout, block = cdr.pose_stamped_layout(frame_id)
    if _one(sec):
        return layout.pack(_ENC, sec, nanosec, block, x, y, 0.0, *quaternion_about_z(theta_obj))
    return cdr.pack_rows(layout, len(sec), _ENC, sec, nanosec, block, x, y, 0.0, 0.0, 0.0,
                         *quaternions_about_z(theta_obj))


def fingertip_displacements(frame_id: str, sec, nanosec, d_r, d_l, force_r, force_l):
    """sensor_msgs/JointState: FINGERTIP_NAMES, position = (d_r, d_l) [m], effort = forces [N]."""
    if not _one(sec):
        return cdr.joint_state_rows(sec, nanosec, frame_id, FINGERTIP_NAMES, (d_r, d_l), (),
                                    (force_r, force_l))
    compiled = _displacement_layouts.get(frame_id)
    if compiled is None:
        layout, plan = cdr.joint_state_layout(frame_id, FINGERTIP_NAMES, (2, 0, 2))
        head, position, middle, effort = plan   # up to position, its run, the counts, effort
        if (position, effort) != (0, 2):
            raise AssertionError(f'unexpected JointState plan {plan!r}')
        if len(_displacement_layouts) >= _LIMIT:
            _displacement_layouts.clear()
        compiled = _displacement_layouts[frame_id] = (layout, head, middle)
    layout, head, middle = compiled
    return layout.pack(_ENC, sec, nanosec, head, d_r, d_l, middle, force_r, force_l)


def potential_energy(energy):
    """std_msgs/Float64 [J] of one energy (a float) or of each of an array."""
    if _one(energy):
        return _FLOAT64.pack(_ENC, energy)
    return cdr.pack_rows(_FLOAT64, len(energy), _ENC, energy)


def predicted_effort(frame_id: str, joints: tuple[str, str], sec, nanosec, effort_r, effort_l):
    """sensor_msgs/JointState: the driver's two ``joints``, effort = their torques [N m]."""
    if _one(sec):
        return cdr.joint_state_bytes(sec, nanosec, frame_id, joints, (), (),
                                     (effort_r, effort_l))
    return cdr.joint_state_rows(sec, nanosec, frame_id, joints, (), (), (effort_r, effort_l))


def grasp_state(frame_id: str, sec, nanosec, status, x, y, theta_obj, d_r, d_l, force_r,
                force_l, tau_r, tau_l, energy, theta_r, theta_l, rotational_stiffness):
    """
    softfinger_msgs/GraspState; ``status`` its STATUS_ code (uint8).

    The pose is NaN without contact (``STATUS_NO_CONTACT``); every other field is the state's.
    For a block, ``status`` is one code for all its inputs or an array of one per input.
    """
    layout, block = cdr.grasp_state_layout(frame_id)
    if _one(sec):
        if status == STATUS_NO_CONTACT:
            pose = (math.nan,) * 7
        else:
            pose = (x, y, 0.0, *quaternion_about_z(theta_obj))
        return layout.pack(_ENC, sec, nanosec, block, *pose, d_r, d_l, force_r, force_l, tau_r,
                           tau_l, energy, theta_r, theta_l, theta_obj, rotational_stiffness,
                           status)
    if _one(status):                        # one status for the block (process's runs)
        if status == STATUS_NO_CONTACT:
            pose = (math.nan,) * 7
        else:
            pose = (x, y, 0.0, 0.0, 0.0, *quaternions_about_z(theta_obj))
    else:
        open_ = status == STATUS_NO_CONTACT
        qz, qw = quaternions_about_z(theta_obj)
        pose = [np.where(open_, math.nan, v) for v in (x, y, 0.0, 0.0, 0.0, qz, qw)]
    return cdr.pack_rows(layout, len(sec), _ENC, sec, nanosec, block, *pose, d_r, d_l, force_r,
                         force_l, tau_r, tau_l, energy, theta_r, theta_l, theta_obj,
                         rotational_stiffness, status)


def _tf_layout(frame_id: str, child_frame_id: str):
    """
    Return the compiled CDR of a tf2_msgs/TFMessage holding one TransformStamped.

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
            block += _U32.pack(len(raw)) + raw
        block += bytes(-(12 + len(block)) % 8)
        if len(_tf_layouts) >= _LIMIT:
            _tf_layouts.clear()
        cached = _tf_layouts[key] = (struct.Struct(f'<4sIiI{len(block)}s7d'), block)
    return cached


def transform(frame_id: str, child_frame_id: str, sec, nanosec, x, y, theta_obj):
    """tf2_msgs/TFMessage: ``frame_id`` -> ``child_frame_id``, the object_pose point and angle."""
    layout, block = _tf_layout(frame_id, child_frame_id)
    if _one(sec):
        return layout.pack(_ENC, 1, sec, nanosec, block, x, y, 0.0,
                           *quaternion_about_z(theta_obj))
    return cdr.pack_rows(layout, len(sec), _ENC, 1, sec, nanosec, block, x, y, 0.0, 0.0, 0.0,
                         *quaternions_about_z(theta_obj))


def stamp_ns(stamp) -> int:
    """Return a header stamp as integer nanoseconds (int() only if they are not ints already)."""
    sec, nanosec = stamp.sec, stamp.nanosec
    if not (sec.__class__ is int and nanosec.__class__ is int):
        sec, nanosec = int(sec), int(nanosec)
    return sec * 1_000_000_000 + nanosec


def as_floats(a, b) -> tuple[float, float]:
    """Return ``a``, ``b`` as floats (float() only if they are not floats already)."""
    if a.__class__ is float and b.__class__ is float:
        return a, b
    return float(a), float(b)
