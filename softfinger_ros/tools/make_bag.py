# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The paper's swing sequence as a bag of sensor_msgs/JointState on /joint_states."""
from __future__ import annotations

from pathlib import Path

from softfinger_ros import contract
from softfinger_ros.core.swing import swing_sequence
from softfinger_ros.io import cdr, msg_schemas
from softfinger_ros.io.bag_writer import BagWriter
from softfinger_ros.tools.process import INPUT_TOPIC


# 2025-12-06T05:33:20Z: a fixed, realistic epoch so stamps are neither zero nor the wall clock
DEFAULT_START_NS = 1_765_000_000 * 1_000_000_000


def make_swing_bag(path: str | Path, rate_hz: float = 100.0, swings: int = 3,
                   start_ns: int = DEFAULT_START_NS, compression: str = 'zstd') -> int:
    """
    Write the swing sequence to ``path`` as JointState messages; return their count.

    Header stamp = log time = publish time = start + t.
    """
    seq = swing_sequence(rate_hz=rate_hz, swings=swings)
    names = (contract.RIGHT_JOINT, contract.LEFT_JOINT)
    with BagWriter(path, compression=compression) as bag:
        bag.add_topic(INPUT_TOPIC, msg_schemas.JOINT_STATE)
        for t, theta_r, theta_l in zip(seq.t.tolist(), seq.theta_r.tolist(), seq.theta_l.tolist()):
            stamp = start_ns + round(t * 1e9)
            header = cdr.Header(cdr.Time(*divmod(stamp, 1_000_000_000)), '')
            msg = cdr.JointState(header, names, (theta_r, theta_l), (), ())
            bag.write(INPUT_TOPIC, cdr.encode_joint_state(msg), stamp)
        return bag.message_count
