# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
How many publishers the finger joints come from, told apart by their sequence numbers.

rclpy's message info carries no publisher GID, but every DDS writer numbers its messages 1, 2,
3, ... (``publication_sequence_number``), and one writer's numbers only grow (by more than one
when a best-effort reader loses some). So each message continues the *source* whose last number
is the largest below its own; a message that continues none starts a new source (a second
publisher, or the driver restarted). Only a message that goes back to another source still
sending -- a second publisher interleaving with the first -- is a *switch*: a restarted driver
never returns to its old numbers and counts none. Sources silent for ``timeout`` are forgotten.
"""
from __future__ import annotations

import math


SOURCE_TIMEOUT = 2.0   # [s] a source silent this long is forgotten (and the WARN clears)
MAX_SOURCES = 8        # a hostile stream of numbers keeps at most this many


class PublisherSources:
    """The finger-joint messages' sources (see the module doc); ``add`` one per message."""

    __slots__ = ('timeout', 'switches', 'last_switch', '_sources', '_previous')

    def __init__(self, timeout: float = SOURCE_TIMEOUT):
        self.timeout = timeout
        self.switches = 0               # messages that went back to another live source
        self.last_switch = -math.inf    # arrival time of the latest switch [s]
        self._sources: list[list] = []  # [last sequence number, last arrival time [s]]
        self._previous: list | None = None

    def add(self, sequence: int | None, now: float) -> None:
        """Account one message: its publication sequence number (None: unknown) and arrival."""
        if sequence is None:
            return
        previous = self._previous
        if len(self._sources) == 1 and previous[0] < sequence:     # one publisher: the usual
            previous[0], previous[1] = sequence, now
            return
        sources = [s for s in self._sources if now - s[1] <= self.timeout]
        best = None
        for source in sources:
            if source[0] < sequence and (best is None or source[0] > best[0]):
                best = source
        if best is None:
            best = [sequence, now]
            sources.append(best)
            if len(sources) > MAX_SOURCES:
                sources.remove(min(sources, key=lambda s: s[1]))
        else:
            if previous is not None and best is not previous:
                self.switches += 1
                self.last_switch = now
            best[0], best[1] = sequence, now
        self._sources = sources
        self._previous = best

    def publishers(self, now: float) -> int:
        """Return how many sources sent within the last ``timeout``."""
        return sum(1 for s in self._sources if now - s[1] <= self.timeout)

    def warning(self, now: float) -> str:
        """Return the WARN reason while sources switch (within ``timeout``), else ''."""
        if now - self.last_switch > self.timeout:
            return ''
        return (f'finger joints from more than one publisher: {self.switches} message(s) '
                f'switched between {max(2, self.publishers(now))} sources')
