# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
softfinger_msgs/GraspState of a solved state, as CDR bytes, without the message classes.

solver_node publishes these bytes on ``grasp_state`` and ``softfinger process`` writes them, so
both carry the same message. The joint torques are the pipeline's
(:func:`~softfinger_ros.core.joint_statics.joint_torques`, computed once per input for this and
``predicted_effort``): tau_i = dU/dtheta_i with the object held, in the model's closing-positive
convention (docs/model.md, "Joint torques").
"""
from __future__ import annotations

import math

import numpy as np

from softfinger_ros.core.frames import quaternion_about_z
from softfinger_ros.core.gripper import GraspState, GraspStatus
from softfinger_ros.io import cdr
from softfinger_ros.logic.message_conversion import quaternions_about_z


STATUS_CODES = {GraspStatus.OK: 1, GraspStatus.NO_CONTACT: 2, GraspStatus.OUT_OF_DOMAIN: 3,
                GraspStatus.NO_MINIMUM: 4}
"""GraspState.STATUS_OK, _NO_CONTACT, _OUT_OF_DOMAIN, _NO_MINIMUM of softfinger_msgs."""
STATUSES = {code: status for status, code in STATUS_CODES.items()}


def grasp_state_bytes(state: GraspState, torques: tuple[float, float], stamp_ns: int,
                      frame_id: str) -> bytes:
    """
    Return the CDR softfinger_msgs/msg/GraspState of ``state``, stamped ``stamp_ns``.

    ``torques`` are (tau_r, tau_l) [N m] of ``state`` (``HandleResult.torques``).

    The pose is NaN without contact or without a minimum; displacements, forces, torques and
    energy are 0 without contact and NaN without a minimum.
    """
    tau_r, tau_l = torques
    if state.status is GraspStatus.NO_CONTACT:
        pose = (math.nan,) * 7
    else:
        pose = (state.x, state.y, 0.0, *quaternion_about_z(state.theta_obj))
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return cdr.grasp_state_bytes(sec, nanosec, frame_id, (
        *pose, state.d_r, state.d_l, state.force_r, state.force_l, tau_r, tau_l, state.energy,
        state.theta_r, state.theta_l, state.theta_obj, state.rotational_stiffness),
        STATUS_CODES[state.status])


def grasp_state_rows(run, contact: bool, frame_id: str):
    """
    Return :func:`grasp_state_bytes` of the inputs of a run as rows, one per input.

    ``run``: a :class:`~softfinger_ros.logic.solver_pipeline.SolvedRun`; a row is those bytes for
    an input that is a valid grasp (``contact``) or has no contact (``cdr.pack_rows``).
    """
    sec, nanosec = np.divmod(run.stamps_ns, 1_000_000_000)
    if contact:
        pose = (run.x, run.y, 0.0, 0.0, 0.0, *quaternions_about_z(run.theta_obj))
        status = STATUS_CODES[GraspStatus.OK]
    else:
        pose, status = (math.nan,) * 7, STATUS_CODES[GraspStatus.NO_CONTACT]
    layout, block = cdr.grasp_state_layout(frame_id)
    return cdr.pack_rows(layout, len(sec), cdr.ENCAPSULATION, sec, nanosec, block, *pose,
                         run.d_r, run.d_l, run.force_r, run.force_l, run.tau_r, run.tau_l,
                         run.energy, run.theta_r, run.theta_l, run.theta_obj,
                         run.rotational_stiffness, status)


def state_from_message(msg) -> tuple[GraspState, int]:
    """
    Return the solver's state and its stamp [ns] out of a softfinger_msgs/GraspState.

    The inverse of :func:`grasp_state_bytes`: every field the statuses read, exactly as solved
    (the solver's iteration count is not carried: 0). ValueError for an unknown status.
    """
    status = STATUSES.get(msg.status)
    if status is None:
        raise ValueError(f'GraspState.status {msg.status!r} is none of its constants')
    stamp = msg.header.stamp
    p = msg.pose.position
    return GraspState(float(msg.theta_r), float(msg.theta_l), status,
                      theta_obj=float(msg.theta_obj), d_r=float(msg.d_r), d_l=float(msg.d_l),
                      energy=float(msg.potential_energy), force_r=float(msg.normal_force_r),
                      force_l=float(msg.normal_force_l), x=float(p.x), y=float(p.y),
                      rotational_stiffness=float(msg.rotational_stiffness)), (
        stamp.sec * 1_000_000_000 + stamp.nanosec)
