# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
grasp_markers are published when the drawn state changes, not at marker_rate while it does not.

A driver at rest publishes the same angles at 100 Hz: one MarkerArray for them, one more when the
angles change, and the latched topic gives a late subscriber the last one.
"""
import math
import time

from softfinger_ros.logic.message_conversion import stamp_to_ns
from test_nodes_markers import joint_state, LATCHED, setup
from visualization_msgs.msg import Marker, MarkerArray


R = math.radians


def test_a_driver_at_rest_gives_one_marker_array_not_one_per_period(ros):
    solver, pub, got = setup(ros)                 # marker_rate 30 Hz: 33 ms between checks
    assert ros.spin_until(lambda: got)
    assert [m.action for m in got[0].markers] == [Marker.DELETEALL]
    period = 0.01                                 # 100 Hz, the same angles for 0.5 s
    stamps = [10**9 + k * 10**7 for k in range(50)]
    for stamp in stamps:
        pub.publish(joint_state(stamp, R(9.0), R(7.0)))
        end = time.monotonic() + period          # pace the input; the executor keeps spinning
        ros.spin_until(lambda: time.monotonic() >= end)
    assert ros.spin_until(lambda: solver.pipeline.counters['inputs received'] == len(stamps))
    moved = stamps[-1] + 10**7
    pub.publish(joint_state(moved, R(9.5), R(7.0)))

    def stamp_of(array):
        return stamp_to_ns(array.markers[0].header.stamp)
    assert ros.spin_until(lambda: stamp_of(got[-1]) == moved)
    # the clearing, the state at rest (drawn once, from one of its inputs), the moved state
    assert len(got) == 3, [stamp_of(a) for a in got]
    assert stamps[0] <= stamp_of(got[1]) <= stamps[-1]
    late = []
    ros.node('late').create_subscription(MarkerArray, 'grasp_markers', late.append, LATCHED)
    assert ros.spin_until(lambda: late)
    assert stamp_of(late[0]) == moved and late[0] == got[-1]
