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

from softfinger_ros.core.gripper import GraspState, GraspStatus
from softfinger_ros.logic import hot_path


STATUS_CODES = {GraspStatus.OK: hot_path.STATUS_OK,
                GraspStatus.NO_CONTACT: hot_path.STATUS_NO_CONTACT,
                GraspStatus.OUT_OF_DOMAIN: 3, GraspStatus.NO_MINIMUM: 4}
"""GraspState.STATUS_OK, _NO_CONTACT, _OUT_OF_DOMAIN, _NO_MINIMUM of softfinger_msgs."""
STATUSES = {code: status for status, code in STATUS_CODES.items()}


def grasp_state_bytes(state: GraspState, torques: tuple[float, float], stamp_ns: int,
                      frame_id: str) -> bytes:
    """
    Return the CDR softfinger_msgs/msg/GraspState of ``state``, stamped ``stamp_ns``.

    ``torques`` are (tau_r, tau_l) [N m] of ``state`` (``HandleResult.torques``). The encoder is
    :func:`softfinger_ros.logic.hot_path.grasp_state` (``HandleResult.grasp`` holds these bytes).

    The pose is NaN without contact or without a minimum; displacements, forces, torques and
    energy are 0 without contact and NaN without a minimum.
    """
    tau_r, tau_l = torques
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return hot_path.grasp_state(frame_id, sec, nanosec, STATUS_CODES[state.status], state.x,
                                state.y, state.theta_obj, state.d_r, state.d_l, state.force_r,
                                state.force_l, tau_r, tau_l, state.energy, state.theta_r,
                                state.theta_l, state.rotational_stiffness)


def state_from_message(msg) -> tuple[GraspState, int]:
    """
    Return the solver's state and its stamp [ns] out of a softfinger_msgs/GraspState.

    The inverse of :func:`grasp_state_bytes`: every field the statuses read, exactly as solved
    (the solver's iteration count is not carried: 0). ValueError for an unknown status.
    """
    status = STATUSES.get(msg.status)
    if status is None:
        raise ValueError(f'GraspState.status {msg.status!r} is none of its constants')
    p = msg.pose.position
    return GraspState(float(msg.theta_r), float(msg.theta_l), status,
                      theta_obj=float(msg.theta_obj), d_r=float(msg.d_r), d_l=float(msg.d_l),
                      energy=float(msg.potential_energy), force_r=float(msg.normal_force_r),
                      force_l=float(msg.normal_force_l), x=float(p.x), y=float(p.y),
                      rotational_stiffness=float(msg.rotational_stiffness)), hot_path.stamp_ns(
        msg.header.stamp)
