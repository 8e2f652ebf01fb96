# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Measurements of a real gripper, node-free: which topics, what each message says, stamp matching.

Three sources (docs/calibration.md), each optional:

- the object's pose, geometry_msgs/PoseStamped in ``pose_frame_id`` (a camera, motion capture):
  a tracked marker, moved to the object's centre by ``marker_offset``;
- a force sensor behind each fingertip, geometry_msgs/WrenchStamped in its frame: the force along
  ``right_wrench_axis`` / ``left_wrench_axis`` is the normal force along the fingertip's axis;
- the driver's JointState ``effort`` of the two finger joints, in its units (``*_effort_scale``
  per N m).

Each measurement belongs to the JointState whose stamp is nearest to its own, within
``stamp_tolerance`` (:func:`match_nearest`); one without a JointState that near is unmatched,
counted and reported, never paired with a farther one. ``softfinger fit``, ``softfinger
compare``, ``softfinger process`` and stability_node's ``model residual`` status all take them
from here, and compare them with :func:`predicted_observables` through
:mod:`softfinger_ros.core.sensor_model`.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Mapping

import numpy as np
from softfinger_ros.core.frames import yaw_from_quaternion
from softfinger_ros.core.gripper import GraspState, GraspStatus, TwoFingerGripper
from softfinger_ros.core.joint_statics import minimum_joint_torques
from softfinger_ros.core.sensor_model import (axial_forces, centre_from_marker, MeasurementKind,
                                              object_centre)
from softfinger_ros.core.text_limits import truncate
from softfinger_ros.logic.message_conversion import stamp_to_ns
from softfinger_ros.logic.solver_pipeline import JointMapping


AXES = {'+x': (1.0, 0.0, 0.0), '-x': (-1.0, 0.0, 0.0), '+y': (0.0, 1.0, 0.0),
        '-y': (0.0, -1.0, 0.0), '+z': (0.0, 0.0, 1.0), '-z': (0.0, 0.0, -1.0)}
SIDES = ('right', 'left')


class MeasurementRejected(ValueError):
    """A measurement message that cannot be used; the message says why (it is counted)."""


@dataclass(frozen=True)
class MeasurementConfig:
    """
    Which measurements there are and how to read them (the nodes' measurement parameters).

    Empty topics are not measured. ``stamp_tolerance_ns``: the farthest a measurement's stamp
    may be from its JointState's.
    """

    pose_topic: str = ''
    pose_frame_id: str = 'gripper_base'
    marker_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    wrench_topics: tuple[str, str] = ('', '')
    wrench_frames: tuple[str, str] = ('', '')
    wrench_axes: tuple[tuple[float, float, float], tuple[float, float, float]] = (
        AXES['+z'], AXES['+z'])
    use_effort: bool = False
    effort_scales: tuple[float, float] = (1.0, 1.0)
    stamp_tolerance_ns: int = 5_000_000

    @property
    def kinds(self) -> list[MeasurementKind]:
        """Return the measurement kinds of :mod:`~softfinger_ros.core.sensor_model` there are."""
        return (([MeasurementKind.ORIENTATION, MeasurementKind.POSITION] if self.pose_topic
                 else [])
                + ([MeasurementKind.FORCE] if any(self.wrench_topics) else [])
                + ([MeasurementKind.EFFORT] if self.use_effort else []))

    @property
    def topics(self) -> dict[str, tuple[str, int]]:
        """Return topic -> (source, finger): ('pose', 0) or ('wrench', 0 right / 1 left)."""
        out = {self.pose_topic: ('pose', 0)} if self.pose_topic else {}
        for finger, topic in enumerate(self.wrench_topics):
            if topic:
                out[topic] = ('wrench', finger)
        return out

    def describe(self) -> str:
        """Return one line naming what is measured (for errors and the status)."""
        parts = [f'pose on {self.pose_topic}'] if self.pose_topic else []
        parts += [f'{side} wrench on {t}' for side, t in zip(SIDES, self.wrench_topics) if t]
        parts += ['joint efforts'] if self.use_effort else []
        return ', '.join(parts) or 'nothing'

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> MeasurementConfig:
        """Return the measurement config of parameter values; ValueError with a reason."""
        offset = [float(v) for v in values['marker_offset']]
        if len(offset) != 3 or not all(math.isfinite(v) for v in offset):
            raise ValueError(truncate(f'marker_offset must have 3 finite elements [m, m, rad], '
                                      f"got {list(values['marker_offset'])!r}"))
        axes = []
        for side in SIDES:
            axis = _text(values, f'{side}_wrench_axis').strip()
            axis = axis if axis[:1] in '+-' else '+' + axis
            if axis not in AXES:
                raise ValueError(truncate(
                    f"{side}_wrench_axis must be one of {', '.join(AXES)}, got "
                    f"{values[f'{side}_wrench_axis']!r}"))
            axes.append(AXES[axis])
        scales = tuple(float(values[f'{side}_effort_scale']) for side in SIDES)
        if not all(math.isfinite(s) and s != 0.0 for s in scales):
            raise ValueError(f'the effort scales must be finite and non-zero, got {scales!r}')
        tolerance = float(values['stamp_tolerance'])
        if not (math.isfinite(tolerance) and tolerance >= 0.0):
            raise ValueError(f'stamp_tolerance must be a finite time >= 0 [s], got '
                             f'{tolerance!r}')
        topics = tuple(_text(values, f'{side}_wrench_topic') for side in SIDES)
        pose_topic = _text(values, 'pose_topic')
        used = [t for t in (pose_topic, *topics) if t]
        if len(set(used)) != len(used):
            raise ValueError(truncate(f'pose_topic, right_wrench_topic and left_wrench_topic '
                                      f'must differ, got {used!r}'))
        if not isinstance(values['use_effort'], bool):
            raise ValueError(f"use_effort must be a bool, got {values['use_effort']!r}")
        return cls(
            pose_topic=pose_topic, pose_frame_id=_text(values, 'pose_frame_id'),
            marker_offset=(offset[0], offset[1], offset[2]), wrench_topics=topics,
            wrench_frames=tuple(_text(values, f'{side}_wrench_frame') for side in SIDES),
            wrench_axes=(axes[0], axes[1]), use_effort=values['use_effort'],
            effort_scales=scales, stamp_tolerance_ns=round(tolerance * 1e9))


def _text(values: Mapping[str, Any], name: str) -> str:
    value = values[name]
    if not isinstance(value, str):
        raise ValueError(f'{name} must be a string, got {value!r}')
    return value


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def pose_sample(msg, config: MeasurementConfig) -> tuple[int, tuple[float, float, float]]:
    """
    Return (stamp [ns], (theta_obj, x, y) of the object's centre) of a PoseStamped.

    The yaw is the quaternion's turn about z (a tracker's small tilts out of the plane are
    ignored). MeasurementRejected for another frame, a non-finite pose or a zero quaternion.
    """
    if msg.header.frame_id != config.pose_frame_id:
        raise MeasurementRejected(truncate(f'pose in frame {msg.header.frame_id!r}, expected '
                                           f'{config.pose_frame_id!r}'))
    p, q = msg.pose.position, msg.pose.orientation
    x, y, qx, qy, qz, qw = (float(v) for v in (p.x, p.y, q.x, q.y, q.z, q.w))
    if not _finite(x, y, qx, qy, qz, qw) or qx * qx + qy * qy + qz * qz + qw * qw < 1e-12:
        raise MeasurementRejected('pose not finite or not a rotation')
    yaw = yaw_from_quaternion(qx, qy, qz, qw)
    cx, cy, theta = centre_from_marker(x, y, yaw, config.marker_offset)
    return stamp_to_ns(msg.header.stamp), (float(theta), float(cx), float(cy))


def wrench_sample(msg, finger: int, config: MeasurementConfig) -> tuple[int, float]:
    """Return (stamp [ns], force along the fingertip's axis [N]) of a WrenchStamped."""
    frame = config.wrench_frames[finger]
    if frame and msg.header.frame_id != frame:
        raise MeasurementRejected(truncate(f'{SIDES[finger]} wrench in frame '
                                           f'{msg.header.frame_id!r}, expected {frame!r}'))
    f = msg.wrench.force
    ax, ay, az = config.wrench_axes[finger]
    value = float(f.x) * ax + float(f.y) * ay + float(f.z) * az
    if not math.isfinite(value):
        raise MeasurementRejected(f'{SIDES[finger]} wrench not finite')
    return stamp_to_ns(msg.header.stamp), value


def effort_sample(msg, mapping: JointMapping) -> tuple[int, tuple[float, float]]:
    """
    Return (stamp [ns], (right, left) effort [driver units]) of a finger JointState.

    MeasurementRejected when it lacks the finger joints' efforts.
    """
    names = msg.name
    try:
        i_r, i_l = names.index(mapping.right_joint), names.index(mapping.left_joint)
        efforts = float(msg.effort[i_r]), float(msg.effort[i_l])
    except (ValueError, IndexError):
        raise MeasurementRejected("JointState without both finger joints' efforts") from None
    if not _finite(*efforts):
        raise MeasurementRejected('non-finite effort')
    return stamp_to_ns(msg.header.stamp), efforts


def match_nearest(reference_ns, stamps_ns, tolerance_ns: int) -> np.ndarray:
    """
    Return, per stamp, the index of the nearest reference stamp (-1: none within tolerance).

    ``reference_ns`` need not be sorted (a bag that restarts); ties go to the earlier reference.
    """
    reference = np.asarray(reference_ns, dtype=np.int64)
    stamps = np.asarray(stamps_ns, dtype=np.int64)
    if not len(reference) or not len(stamps):
        return np.full(len(stamps), -1, dtype=np.int64)
    order = np.argsort(reference, kind='stable')
    ordered = reference[order]
    right = np.clip(np.searchsorted(ordered, stamps), 0, len(ordered) - 1)
    left = np.clip(right - 1, 0, len(ordered) - 1)
    nearer_left = np.abs(stamps - ordered[left]) <= np.abs(ordered[right] - stamps)
    best = np.where(nearer_left, left, right)
    within = np.abs(ordered[best] - stamps) <= tolerance_ns
    return np.where(within, order[best], -1)


def predicted_observables(gripper: TwoFingerGripper, mapping: JointMapping,
                          state: GraspState) -> dict[str, tuple[float, ...]] | None:
    """
    Return what each kind of sensor would read at a solved state, or None without a grasp.

    Orientation [rad], position (x, y) of the centre [m], forces along the fingertips' axes [N],
    efforts ``sign * tau`` [N m] (the driver's convention; multiply by the effort scale for its
    units). Open fingers: zero forces and efforts, no pose.
    """
    if state.status is GraspStatus.NO_CONTACT:
        return {'force': (0.0, 0.0), 'effort': (0.0, 0.0)}
    if state.status is not GraspStatus.OK:
        return None
    theta_r, theta_l, theta_obj = state.theta_r, state.theta_l, state.theta_obj
    x, y = object_centre(gripper, theta_r, theta_l, theta_obj, state.d_l)
    forces = axial_forces(theta_r, theta_l, theta_obj, state.force_r, state.force_l)
    tau_r, tau_l = minimum_joint_torques(gripper.finger_length, theta_r, theta_l, theta_obj,
                                         state.d_r, state.d_l, state.force_r)
    return {'orientation': (float(theta_obj),), 'position': (float(x), float(y)),
            'force': (float(forces[0]), float(forces[1])),
            'effort': (mapping.right_sign * float(tau_r), mapping.left_sign * float(tau_l))}


@dataclass(frozen=True)
class ResidualStatistics:
    """RMS, largest magnitude, mean (bias) and a robust spread (1.4826 MAD) of residuals."""

    count: int
    rms: float
    max_abs: float
    bias: float
    robust_spread: float


def residual_statistics(values) -> ResidualStatistics:
    """Return the statistics of the finite ``values`` (NaN for none)."""
    r = np.asarray(values, dtype=float)
    r = r[np.isfinite(r)]
    if not len(r):
        return ResidualStatistics(0, math.nan, math.nan, math.nan, math.nan)
    return ResidualStatistics(len(r), float(np.sqrt(np.mean(r * r))), float(np.max(np.abs(r))),
                              float(np.mean(r)),
                              float(1.4826 * np.median(np.abs(r - np.median(r)))))
