# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Node-free translation between core objects and ROS messages (REP-103 units: m, rad, N, J).

Stamps as integer nanoseconds and back, and the grasp markers as CDR bytes. The per-input outputs
(object_pose, fingertip_displacements, potential_energy, predicted_effort, grasp_state, /tf) are
encoded by :mod:`softfinger_ros.logic.hot_path`.
"""
from __future__ import annotations

from operator import attrgetter

from builtin_interfaces.msg import Time
from softfinger_ros.core.grasp_markers import grasp_markers, MarkerStyle
from softfinger_ros.core.gripper import GraspState, TwoFingerGripper
from softfinger_ros.io import cdr
from softfinger_ros.logic import hot_path


stamp_to_ns = hot_path.stamp_ns    # builtin_interfaces/Time -> integer nanoseconds, as solved


def ns_to_stamp(ns: int) -> Time:
    """Integer nanoseconds -> builtin_interfaces/Time."""
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


_DRAWN = attrgetter(*(name for name in GraspState._fields if name != 'iterations'))


def drawing(state: GraspState | None) -> tuple | None:
    """
    Return what the grasp markers of ``state`` show, to tell whether they changed.

    Its fields but the solver's iteration count, NaN as None (so that an unchanged NaN compares
    equal): a driver at rest gives equal states, drawn once. solver_node and ``process`` alike.
    """
    return None if state is None else tuple(None if v != v else v for v in _DRAWN(state))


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
