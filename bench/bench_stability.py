# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: the stability evaluation of the live grasp and I_f over an adversarial set of states.

1. Full evaluation (every family of ``evaluate_grasp``) at the middle of the first phase 2 of the
   swing (paper gripper, L = 8, K = 9), with a plain ``scipy.spatial.ConvexHull`` I_f over all
   2 (L (K - 1) + 3) = 134 wrench vertices as the baseline, interleaved in the same run.
2. I_f (``wrench_index``) over an adversarial set of 200 live states at L = 8, K = 9: light
   contacts near first touch, strongly asymmetric swings, near-degenerate symmetric states, with
   the friction parameters varied; baseline: scipy's ConvexHull over all points (default options,
   'QJ' where qhull raises), computed in the same run. Every I_f must agree within 1e-9 relative
   and carry a verified facet (``exact``).
2b. I_f over the states a design sweep meets most (issue 20): 80 live states, L = 8, K = 9, half
   light contacts near first touch, half near-symmetric grasps (the swing within +-0.05 deg of
   symmetric), friction varied; the same baseline and checks.
3. The same for L, K up to 16 (a few states each) and Watanabe's Table I, both readings.
Run (it takes a few minutes on a quiet machine)::

    .venv/bin/python bench/bench_stability.py [--repeats 20] [--states 200] [--set-repeats 3]
"""
from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import numpy as np
from scipy.spatial import ConvexHull, QhullError
from softfinger_ros.core.gripper import QuasiStaticSolver
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.core.stability.grasp import evaluate_grasp, StabilityParams, wrench_vertices
from softfinger_ros.core.stability.paper_example import (EXPONENTS, SECOND_CONTACT_AS_PRINTED,
                                                         SECOND_CONTACT_BALANCED,
                                                         table_one_wrench_vertices)
from softfinger_ros.core.stability.wrench_space import polyhedron_seed, wrench_index
from softfinger_ros.core.swing import swing_sequence


def timed(fn):
    start = time.perf_counter()
    value = fn()
    return value, time.perf_counter() - start


def plain_hull_index(points: np.ndarray) -> float:
    """Return eq. 35 from scipy's ConvexHull over all points: the smallest facet offset."""
    try:
        hull = ConvexHull(points)
    except QhullError:
        hull = ConvexHull(points, qhull_options='QJ')
    return float((-hull.equations[:, -1]).min())


def phase_two_states(gripper):
    seq = swing_sequence(rate_hz=100.0, swings=1)
    solver = QuasiStaticSolver(gripper)
    return [state for theta_r, theta_l, phase in zip(seq.theta_r, seq.theta_l, seq.phase)
            for state in [solver.solve(float(theta_r), float(theta_l))] if phase == 2]


def tracked(gripper, close_deg: float, swing_deg: float = 0.0, steps: int = 12):
    """Close both fingers to ``close_deg``, then swing by ``swing_deg`` (tracked, as the node)."""
    solver = QuasiStaticSolver(gripper)
    close, swing = math.radians(close_deg), math.radians(swing_deg)
    for s in np.linspace(1.0 / steps, 1.0, steps):
        state = solver.solve(close * s, close * s)
    for s in np.linspace(1.0 / steps, 1.0, steps if swing_deg else 0):
        state = solver.solve(close + swing * s, close - swing * s)
    return state


def adversarial_states(gripper, count: int, seed: int = 12):
    """
    Return ``count`` adversarial (kind, state, params) cases, a quarter of each kind.

    The kinds: light contacts (0.005-1 deg closing, some a little asymmetric), asymmetric swings
    (up to the last existing minimum), symmetric closes (theta_obj = 0 exactly, the coplanar-ring
    sets), and random mixtures; friction varied.
    """
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < count:
        kind = ('light', 'swing', 'symmetric', 'mixed')[len(cases) % 4]
        if kind == 'light':
            close = 10 ** rng.uniform(-2.3, 0.0)
            state = tracked(gripper, close, rng.choice([0.0, 0.3 * close]))
        elif kind == 'swing':
            state = tracked(gripper, rng.uniform(3.0, 14.0), rng.choice([-1, 1]) * rng.uniform(
                10.0, 26.0))
        elif kind == 'symmetric':
            state = tracked(gripper, rng.uniform(0.5, 14.0))
        else:
            state = tracked(gripper, rng.uniform(0.05, 14.0), rng.uniform(-20.0, 20.0))
        if not state.converged or max(state.d_r, state.d_l) >= gripper.fingertip.radius:
            continue
        params = StabilityParams(roughness_shear_product=10 ** rng.uniform(4.3, 6.3),
                                 torsion_shape_constant=rng.uniform(0.1, 2.0),
                                 max_normal_force=rng.choice([None, None, rng.uniform(1.0, 80.0)]))
        cases.append((kind, state, params))
    return cases


def sweep_hot_states(gripper, count: int, seed: int = 20):
    """
    Return ``count`` (kind, state, params) cases: first touch and near-symmetric, alternating.

    First touch: 0.005-1 deg closing, some a little asymmetric; near-symmetric: 0.5-14 deg
    closing swung by at most 0.05 deg; roughness_shear_product 2e4-2e6 Pa and
    torsion_shape_constant 0.1-2 varied (the friction a fingertip sweep varies).
    """
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < count:
        kind = ('first touch', 'near-symmetric')[len(cases) % 2]
        if kind == 'first touch':
            close = 10 ** rng.uniform(-2.3, 0.0)
            state = tracked(gripper, close, rng.choice([0.0, 0.3 * close]))
        else:
            state = tracked(gripper, rng.uniform(0.5, 14.0), rng.uniform(-0.05, 0.05))
        if not state.converged or max(state.d_r, state.d_l) >= gripper.fingertip.radius:
            continue
        params = StabilityParams(roughness_shear_product=10 ** rng.uniform(4.3, 6.3),
                                 torsion_shape_constant=rng.uniform(0.1, 2.0))
        cases.append((kind, state, params))
    return cases


def run_set(label, point_sets, tangential_segments, moment_segments, repeats=1):
    """
    Time wrench_index and the plain hull on each point set; check agreement and exactness.

    wrench_index's time includes choosing its seed (``polyhedron_seed``), as evaluate_wrench
    does. Each time is the median of ``repeats`` interleaved runs.
    """
    fast, plain, closure, worst_rel, full_subsets, inexact = [], [], [], 0.0, 0, 0
    for points in point_sets:
        def fast_index():
            return wrench_index(points, polyhedron_seed(tangential_segments, moment_segments,
                                                        points))

        runs = [(timed(fast_index),
                 timed(lambda: plain_hull_index(points)))
                for _ in range(repeats)]
        (result, _), (reference, _) = runs[0]
        fast.append(statistics.median(f[1] for f, _ in runs))
        plain.append(statistics.median(b[1] for _, b in runs))
        closure.append(result.force_closure)
        relative = abs(result.index - reference) / max(abs(reference), 1e-300)
        worst_rel = max(worst_rel, relative)
        assert relative <= 1e-9, f'{label}: I_f {result.index!r} vs plain {reference!r}'
        full_subsets += result.hull_points == len(points)
        inexact += not result.exact
    median_fast, median_plain = statistics.median(fast), statistics.median(plain)
    print(f'{label}: {len(fast)} sets; wrench_index median {median_fast * 1e3:.1f} ms, '
          f'max {max(fast) * 1e3:.1f} ms; plain hull median {median_plain * 1e3:.1f} ms, '
          f'max {max(plain) * 1e3:.1f} ms; ratio of medians {median_plain / median_fast:.1f}x; '
          f'largest relative difference {worst_rel:.1e}; subset = all points in {full_subsets}; '
          f'not exact {inexact}')
    return fast, plain, closure


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--repeats', type=int, default=20)
    parser.add_argument('--states', type=int, default=200)
    parser.add_argument('--hot-states', type=int, default=80)
    parser.add_argument('--set-repeats', type=int, default=3,
                        help='runs per point set in parts 2 and 4 (their median is its time)')
    args = parser.parse_args()
    print('load average (1, 5, 15 min) at the start: '
          + ', '.join(f'{v:.1f}' for v in os.getloadavg()))

    gripper = paper_gripper()
    params = StabilityParams(tangential_segments=8, moment_segments=9)
    states = phase_two_states(gripper)
    state = states[len(states) // 2]
    full, baseline = [], []
    for _ in range(args.repeats):
        result, elapsed = timed(lambda: evaluate_grasp(gripper, state, params))
        full.append(elapsed)
        reference, base = timed(lambda: plain_hull_index(wrench_vertices(gripper, state, params)))
        baseline.append(base)
        assert abs(result.wrench.index - reference) <= 1e-9 * abs(reference)
    print(f'1. full evaluation of a phase-2 state: median {statistics.median(full) * 1e3:.2f} ms '
          f'(stiffness {result.stiffness.elapsed * 1e3:.2f}, slip/roll '
          f'{result.slip_roll.elapsed * 1e3:.2f}, I_m {result.manipulability.elapsed * 1e3:.2f}, '
          f'I_f {result.wrench.elapsed * 1e3:.2f} ms); plain hull I_f median '
          f'{statistics.median(baseline) * 1e3:.2f} ms; ratio '
          f'{statistics.median(baseline) / statistics.median(full):.1f}x')

    cases = adversarial_states(gripper, args.states)
    by_kind: dict[str, list[float]] = {}
    fast, plain, closure = run_set('2. adversarial live states, L = 8, K = 9',
                                   [wrench_vertices(gripper, st, p) for _, st, p in cases],
                                   8, 9, args.set_repeats)
    for (kind, _, _), elapsed, closed in zip(cases, fast, closure):
        by_kind.setdefault(kind, []).append(elapsed)
        by_kind.setdefault('force closure' if closed else 'no closure', []).append(elapsed)
    for kind, values in by_kind.items():
        print(f'   {kind:9s} {len(values):3d} states: median '
              f'{statistics.median(values) * 1e3:.1f} ms, max {max(values) * 1e3:.1f} ms')

    hot = sweep_hot_states(gripper, args.hot_states)
    fast, _, _ = run_set('2b. first touch and near-symmetric, friction varied, L = 8, K = 9',
                         [wrench_vertices(gripper, st, p) for _, st, p in hot], 8, 9,
                         args.set_repeats)
    for kind in ('first touch', 'near-symmetric'):
        values = [t for (k, _, _), t in zip(hot, fast) if k == kind]
        print(f'   {kind:14s} {len(values):3d} states: median '
              f'{statistics.median(values) * 1e3:.1f} ms, max {max(values) * 1e3:.1f} ms')

    for L, K in ((3, 2), (4, 4), (12, 12), (16, 16)):
        sized = [(st, StabilityParams(tangential_segments=L, moment_segments=K,
                                      roughness_shear_product=p.roughness_shear_product,
                                      torsion_shape_constant=p.torsion_shape_constant))
                 for _, st, p in cases[:8 if L * K < 100 else 4]]   # the plain hull takes ~10 s
        run_set(f'3. L = {L}, K = {K}', [wrench_vertices(gripper, st, p) for st, p in sized],
                L, K)

    table = [table_one_wrench_vertices(k, zeta, reading)
             for reading in (SECOND_CONTACT_BALANCED, SECOND_CONTACT_AS_PRINTED)
             for zeta in (EXPONENTS[0], EXPONENTS[-1]) for k in (1e4, 4e4, 1e5)]
    run_set('4. Table I, both readings', table, 8, 9, args.set_repeats)
    print('load average (1, 5, 15 min) at the end: '
          + ', '.join(f'{v:.1f}' for v in os.getloadavg()))


if __name__ == '__main__':
    main()
