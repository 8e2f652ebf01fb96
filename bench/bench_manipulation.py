# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: one OrientationPlanner.plan for a 1 deg goal against a scipy root finder.

Both start from the paper's gripper grasping with 30 N at theta_obj = 0 and look for finger angles
whose minimum has theta_obj = +1 deg (alternating with -1 deg) at 30 N. Baseline (same run):
``scipy.optimize.root`` (MINPACK hybr) on the residual (theta_obj - goal, F / F_goal - 1) of the
forward QuasiStaticSolver, each evaluation solved from the current grasp's minimum; it returns
only the final angles, where the planner also gives the waypoints on the tracked branch, so a
second baseline adds them: the straight line from the start to the root's angles, tracked in
``max_step`` waypoints (nothing guarantees that line stays valid or on the branch). Run:
    .venv/bin/python bench/bench_manipulation.py [--repeats 50]
"""
from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np
from scipy import optimize
from softfinger_ros.core.gripper import QuasiStaticSolver
from softfinger_ros.core.orientation_planner import DEFAULT_MAX_STEP, OrientationPlanner
from softfinger_ros.core.paper_parameters import paper_gripper


FORCE = 30.0


def root_finder_plan(gripper, start, seed, goal, force):
    """Return the final angles by scipy.optimize.root on the forward solver (the baseline)."""
    solver = QuasiStaticSolver(gripper)

    def residual(q):
        solver.track_from(seed)
        s = solver.solve(float(q[0]), float(q[1]))
        if not s.converged:
            return [1.0, 1.0]
        return [s.theta_obj - goal, s.force_r / force - 1.0]

    result = optimize.root(residual, np.asarray(start, float), method='hybr',
                           options={'xtol': 1e-13})
    return result.x


def straight_waypoints(gripper, start, seed, final, max_step=DEFAULT_MAX_STEP):
    """Return the tracked states along the straight joint-space line start -> final."""
    solver = QuasiStaticSolver(gripper)
    solver.track_from(seed)
    start, final = np.asarray(start, float), np.asarray(final, float)
    n = max(1, math.ceil(float(np.abs(final - start).max()) / max_step))
    return [solver.solve(*map(float, start + (final - start) * k / n)) for k in range(1, n + 1)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--repeats', type=int, default=50)
    args = parser.parse_args()
    gripper = paper_gripper()
    planner = OrientationPlanner(gripper)
    grasp = planner.plan(0.0, 0.0, None, FORCE)
    start, seed = grasp.angles[-1], grasp.final.theta_obj
    clock = time.perf_counter_ns
    fast, slow, slow_waypoints, err_fast, err_slow, points = [], [], [], 0.0, 0.0, 0
    for i in range(args.repeats):
        goal = math.radians(1.0 if i % 2 == 0 else -1.0)
        t0 = clock()
        plan = planner.plan(*start, goal, FORCE, theta_obj_seed=seed)
        fast.append(clock() - t0)
        points = len(plan.angles)
        t0 = clock()
        final = root_finder_plan(gripper, start, seed, goal, FORCE)
        slow.append(clock() - t0)
        straight_waypoints(gripper, start, seed, final)
        slow_waypoints.append(clock() - t0)
        for angles, errors in ((plan.angles[-1], 'fast'), (final, 'slow')):
            s = QuasiStaticSolver(gripper).solve(*map(float, angles))
            e = max(abs(math.degrees(s.theta_obj - goal)), abs(s.force_r / FORCE - 1.0) * 100)
            if errors == 'fast':
                err_fast = max(err_fast, e)
            else:
                err_slow = max(err_slow, e)
    f, s = statistics.median(fast) * 1e-6, statistics.median(slow) * 1e-6
    w = statistics.median(slow_waypoints) * 1e-6
    print(f'OrientationPlanner.plan, 1 deg at {FORCE:g} N: median {f:7.3f} ms '
          f'over {len(fast)} plans ({points} waypoints); worst error {err_fast:.1e} (deg or %)')
    print(f'scipy.optimize.root on the solver:     median {s:7.3f} ms over {len(slow)} solves '
          f'(final angles only); worst error {err_slow:.1e} (deg or %)')
    print(f'  + straight-line waypoints tracked:   median {w:7.3f} ms')
    print(f'ratio (baseline / planner): {s / f:.2f} (final angles only), '
          f'{w / f:.2f} (with waypoints)')


if __name__ == '__main__':
    main()
