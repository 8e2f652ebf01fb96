# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The paper's swing sequence (Inoue & Hirai 2005, Figs. 9-10, Sec. VI) as joint-angle samples.

Phase 0: fingers parallel. Phase 1: both close by 8 deg. Phase 2: both rotate counter-clockwise
by 20 deg (theta_l 8 -> -12 deg, theta_r 8 -> 28 deg). Phase 3: both rotate clockwise to 20 deg
past the phase-1 pose (theta_l -> 28 deg, theta_r -> -12 deg). As in the experiment the swing
(phase 2 then phase 3) is repeated; a repeated phase 2 starts from the phase-3 pose.
Angles follow docs/model.md ("Frames and signs"): radians, positive = closing.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np


CLOSE_ANGLE = math.radians(8.0)   # phase 1
SWING_ANGLE = math.radians(20.0)  # phases 2-3, each side of the phase-1 pose
PHASE_NAMES = {0: 'parallel', 1: 'close', 2: 'counter-clockwise', 3: 'clockwise'}


@dataclass(frozen=True)
class SwingSequence:
    """Samples of the swing sequence: time [s], finger angles [rad], phase (0-3), swing index."""

    t: np.ndarray
    theta_r: np.ndarray
    theta_l: np.ndarray
    phase: np.ndarray
    swing: np.ndarray

    def __len__(self) -> int:
        return len(self.t)


def swing_waypoints(swings: int = 3) -> list[tuple[int, int, float]]:
    """(phase, swing, rotation) targets; rotation is the counter-clockwise angle past phase 1."""
    if swings < 1:
        raise ValueError(f'swings must be >= 1, got {swings}')
    points = [(1, 0, 0.0)]
    for k in range(swings):
        points += [(2, k, SWING_ANGLE), (3, k, -SWING_ANGLE)]
    return points


def swing_sequence(rate_hz: float = 100.0, swings: int = 3,
                   speed: float = math.radians(20.0), hold: float = 0.5) -> SwingSequence:
    """
    Return the sequence sampled at ``rate_hz``, fingers moving at ``speed`` [rad/s].

    ``hold`` [s] of phase 0 (parallel fingers) precedes the closing. The first sample is at t = 0,
    the last one exactly at the end of the final phase 3.
    """
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f'rate_hz must be positive, got {rate_hz!r}')
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f'speed must be positive, got {speed!r}')
    if not (math.isfinite(hold) and hold >= 0):
        raise ValueError(f'hold must be >= 0, got {hold!r}')
    # knots in (time, closing, rotation, phase, swing) of every phase's end
    knots = [(0.0, 0.0, 0.0, 0, 0), (hold, 0.0, 0.0, 0, 0)]
    closing, rotation = 0.0, 0.0
    for phase, swing, target in swing_waypoints(swings):
        t0 = knots[-1][0]
        if phase == 1:
            dt = CLOSE_ANGLE / speed
            closing = CLOSE_ANGLE
        else:
            dt = abs(target - rotation) / speed
            rotation = target
        knots.append((t0 + dt, closing, rotation, phase, swing))
    knot_t = np.array([k[0] for k in knots])
    n = int(math.floor(knot_t[-1] * rate_hz + 1e-9)) + 1
    t = np.arange(n) / rate_hz
    if t[-1] < knot_t[-1] - 1e-12:
        t = np.append(t, knot_t[-1])
    closing_t = np.interp(t, knot_t, [k[1] for k in knots])
    rotation_t = np.interp(t, knot_t, [k[2] for k in knots])
    # a sample belongs to the phase whose segment (t_prev, t_end] contains it
    segment = np.clip(np.searchsorted(knot_t, t, side='left'), 0, len(knots) - 1)
    phase = np.array([knots[i][3] for i in segment], dtype=np.int8)
    swing = np.array([knots[i][4] for i in segment], dtype=np.int16)
    # counter-clockwise rotation opens the left finger and closes the right one
    return SwingSequence(t=t, theta_r=closing_t + rotation_t, theta_l=closing_t - rotation_t,
                         phase=phase, swing=swing)
