# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: one warm-started QuasiStaticSolver.solve step against the paper-style approach.

Baseline (measured in the same run): the quadrature of eq. 6 inside a 2-D Nelder-Mead
minimisation of eq. 27 over (d_r, theta_obj), warm-started from the previous minimum as well.
Both follow the swing sequence at 100 Hz from the end of phase 1. Run:
    .venv/bin/python bench/bench_solver.py [--baseline-steps 5]
"""
from __future__ import annotations

import argparse
import math
import statistics
import time

from scipy import optimize
from softfinger_ros.core.fingertip import quadrature_energy
from softfinger_ros.core.gripper import QuasiStaticSolver
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.core.swing import swing_sequence


def paper_style_step(gripper, theta_r, theta_l, start):
    """
    Solve one quasi-static step the straightforward way.

    Quadrature inside a 2-D minimisation.
    """
    tip = gripper.fingertip

    def energy(v):
        d_r, theta = v
        d_l = gripper.total_displacement(theta, theta_r, theta_l) - d_r
        phi_r, phi_l = theta - theta_r, theta + theta_l
        if not (tip.is_valid(d_r, phi_r) and tip.is_valid(d_l, phi_l)):
            return math.inf
        return quadrature_energy(tip, d_r, phi_r, 1e-8) + quadrature_energy(tip, d_l, phi_l, 1e-8)

    result = optimize.minimize(energy, start, method='Nelder-Mead',
                               options={'xatol': 1e-9, 'fatol': 1e-12,
                                        'initial_simplex': [start, (start[0] + 2e-5, start[1]),
                                                            (start[0], start[1] + 1e-3)]})
    return result.x


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--baseline-steps', type=int, default=5)
    parser.add_argument('--repeats', type=int, default=20, help='passes over the sequence')
    args = parser.parse_args()

    gripper = paper_gripper()
    seq = swing_sequence(rate_hz=100.0, swings=3)
    angles = [(float(r), float(l))
              for r, l, p in zip(seq.theta_r, seq.theta_l, seq.phase) if p >= 2]
    first_swing_pose = (math.radians(8.0), math.radians(8.0))

    solver = QuasiStaticSolver(gripper)
    timings = []
    clock = time.perf_counter_ns
    for _ in range(args.repeats):
        solver.solve(*first_swing_pose)
        for theta_r, theta_l in angles:
            t0 = clock()
            solver.solve(theta_r, theta_l)
            timings.append(clock() - t0)
    fast = statistics.median(timings) * 1e-9

    reference = QuasiStaticSolver(gripper).solve(*first_swing_pose)
    start = (reference.d_r, reference.theta_obj)
    baseline, worst_gap = [], 0.0
    check = QuasiStaticSolver(gripper)
    check.solve(*first_swing_pose)
    for theta_r, theta_l in angles[:args.baseline_steps]:
        t0 = clock()
        start = paper_style_step(gripper, theta_r, theta_l, start)
        baseline.append(clock() - t0)
        worst_gap = max(worst_gap, abs(start[1] - check.solve(theta_r, theta_l).theta_obj))
    slow = statistics.median(baseline) * 1e-9

    print(f'warm solve step:     median {fast * 1e6:8.2f} us over {len(timings)} steps')
    print(f'paper-style step:    median {slow * 1e3:8.1f} ms over {len(baseline)} steps '
          f'(quadrature of eq. 6 in 2-D Nelder-Mead)')
    print(f'speed-up:            {slow / fast:,.0f}x   (largest theta_obj difference '
          f'{worst_gap:.1e} rad)')


if __name__ == '__main__':
    main()
