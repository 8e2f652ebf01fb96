# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Finger-joint messages from more than one publisher, told by their angles jumping between sources.

A second publisher of the finger joints (a stand-in driver left running beside the real one, a
test publisher) interleaves its angles with the driver's: the stream jumps away and back, A B A.
A joint does not do that: between two samples it moves a little, and a fast move goes on in one
direction. So a message whose angles are more than :data:`SOURCE_JUMP` from the previous one's,
and back within half of that of the one before (which was itself as far from the previous),
went back to another source: a *switch*. A single move, however fast, and a driver that restarts
elsewhere count none; an offset below the threshold goes unseen (and changes the grasp little).

(rclpy's message info has no publisher GID, and the publication sequence numbers it does have
reach no callback on rclpy 7.1's EventsExecutor, the nodes' default: it fails with a SystemError
on a callback that takes the message info, so the angles are what every executor sees.)
"""
from __future__ import annotations

import math
import time


SOURCE_JUMP = 0.05     # [rad] larger than a joint moves between two samples (0.5 rad/s at 10 Hz)
SOURCE_TIMEOUT = 2.0   # [s] the WARN lasts this long after the latest switch
SWITCHES_KEY = 'finger joints from another publisher'   # solver_status: the switches counter


class SourceSwitches:
    """Count switches between sources of finger-joint angles (see the module doc)."""

    __slots__ = ('switches', 'last_switch', 'clock', '_previous', '_before')

    def __init__(self, clock=time.monotonic) -> None:
        self.switches = 0               # messages that went back to another source
        self.last_switch = -math.inf    # arrival time of the latest switch [s] on ``clock``
        self.clock = clock              # [s]: the node's clock in solver_node
        self._previous: tuple[float, float] | None = None
        self._before: tuple[float, float] | None = None

    def add(self, theta_r: float, theta_l: float) -> bool:
        """Account one message's model angles; True if it switched source."""
        previous, before = self._previous, self._before
        self._before, self._previous = previous, (theta_r, theta_l)
        if before is None:
            return False
        # the usual case first, in comparisons only (no builtins on the per-message path)
        step_r, step_l = theta_r - previous[0], theta_l - previous[1]
        if -SOURCE_JUMP <= step_r <= SOURCE_JUMP and -SOURCE_JUMP <= step_l <= SOURCE_JUMP:
            return False
        back = max(abs(theta_r - before[0]), abs(theta_l - before[1]))
        left = max(abs(previous[0] - before[0]), abs(previous[1] - before[1]))
        if back >= 0.5 * SOURCE_JUMP or left <= SOURCE_JUMP:
            return False
        self.switches += 1
        self.last_switch = self.clock()
        return True

    def active(self, now: float) -> bool:
        """
        Return whether a switch happened within :data:`SOURCE_TIMEOUT` before ``now`` [s].

        Not after a clock that went back past the switch (sim time, a bag played again).
        """
        return 0.0 <= now - self.last_switch <= SOURCE_TIMEOUT

    def warning(self, now: float) -> str:
        """Return the WARN reason while :meth:`active`, else ''."""
        if not self.active(now):
            return ''
        return (f'finger joints from more than one publisher: {self.switches} message(s) '
                f'jumped back to another source by more than {SOURCE_JUMP:g} rad')
