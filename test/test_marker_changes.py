# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
grasp_markers are published when the drawn state changes, not at marker_rate while it does not.

A driver at rest publishes the same angles at 100 Hz: one MarkerArray for them, one more when the
angles change, and the latched topic gives a late subscriber the last one.
"""
import math

from conftest import PROCESS_TIMEOUT
from softfinger_ros.logic.message_conversion import stamp_to_ns
from test_nodes_markers import joint_state, LATCHED, marker_counts, setup
from visualization_msgs.msg import Marker, MarkerArray


R = math.radians


def test_a_driver_at_rest_gives_one_marker_array_not_one_per_period(ros):
    solver, pub, got = setup(ros)                 # marker_rate 30 Hz: 33 ms between checks
    counts = marker_counts(solver)
    assert ros.spin_until(lambda: got, timeout=PROCESS_TIMEOUT)
    assert [m.action for m in got[0].markers] == [Marker.DELETEALL]
    stamps = [10**9 + k * 10**7 for k in range(50)]   # 100 Hz stamps, the same angles
    published = len(counts.published)
    for k, stamp in enumerate(stamps):
        pub.publish(joint_state(stamp, R(9.0), R(7.0)))
        # each input solved, then a check of the marker timer after it: 50 checks at rest
        assert ros.spin_until(lambda: solver.pipeline.counters['inputs received'] == k + 1,
                              timeout=PROCESS_TIMEOUT)
        ticks = counts.ticks
        assert ros.spin_until(lambda: counts.ticks > ticks, timeout=PROCESS_TIMEOUT)
    assert len(counts.published) == published + 1    # the state at rest, drawn once
    moved = stamps[-1] + 10**7
    pub.publish(joint_state(moved, R(9.5), R(7.0)))

    def stamp_of(array):
        return stamp_to_ns(array.markers[0].header.stamp)
    assert ros.spin_until(lambda: stamp_of(got[-1]) == moved, timeout=PROCESS_TIMEOUT)
    # the clearing, the state at rest (drawn once, from one of its inputs), the moved state
    assert len(got) == 3, [stamp_of(a) for a in got]
    assert stamps[0] <= stamp_of(got[1]) <= stamps[-1]
    late = []
    ros.node('late').create_subscription(MarkerArray, 'grasp_markers', late.append, LATCHED)
    assert ros.spin_until(lambda: late, timeout=PROCESS_TIMEOUT)
    assert stamp_of(late[0]) == moved and late[0] == got[-1]
