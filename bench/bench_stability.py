"""Benchmark: one full stability evaluation of the live grasp against a plain qhull I_f.

The state is the middle of the first phase 2 of the swing (paper gripper, tracked at 100 Hz),
L = 8, K = 9: every family of ``evaluate_grasp`` (Cutkosky stiffness, slip/roll margins, I_m, I_f).
Baseline, measured in the same run and interleaved with it: ``scipy.spatial.ConvexHull`` over all
2 (L (K - 1) + 3) = 134 wrench vertices, I_f = the smallest facet offset (eq. 35). The two I_f must
agree within 1e-9 relative. A second pass sweeps every tenth phase-2 state. Run:
    .venv/bin/python bench/bench_stability.py [--repeats 40]
"""
from __future__ import annotations

import argparse
import statistics
import time

from softfinger_ros.gripper import QuasiStaticSolver
from softfinger_ros.params import paper_gripper
from softfinger_ros.stability.grasp import StabilityParams, evaluate_grasp, wrench_vertices
from softfinger_ros.stability.wrench_space import wrench_index_qhull
from softfinger_ros.swing import swing_sequence


def phase_two_states(gripper):
    seq = swing_sequence(rate_hz=100.0, swings=1)
    solver = QuasiStaticSolver(gripper)
    states = []
    for theta_r, theta_l, phase in zip(seq.theta_r, seq.theta_l, seq.phase):
        state = solver.solve(float(theta_r), float(theta_l))
        if phase == 2:
            states.append(state)
    return states


def timed(fn):
    start = time.perf_counter()
    value = fn()
    return value, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=40)
    parser.add_argument("--baseline-every", type=int, default=4,
                        help="one baseline hull per this many evaluations (it is ~10x slower)")
    args = parser.parse_args()

    gripper = paper_gripper()
    params = StabilityParams(tangential_segments=8, moment_segments=9)
    states = phase_two_states(gripper)
    state = states[len(states) // 2]
    print(f"state: theta_r={state.theta_r:.4f} theta_l={state.theta_l:.4f} rad, "
          f"theta_obj={state.theta_obj:.5f} rad, d_r={state.d_r * 1e3:.3f} d_l={state.d_l * 1e3:.3f}"
          f" mm, {state.status.value}")

    full, baseline, families = [], [], {"stiffness": [], "slip_roll": [], "manipulability": [],
                                        "wrench": []}
    for i in range(args.repeats):
        result, elapsed = timed(lambda: evaluate_grasp(gripper, state, params))
        full.append(elapsed)
        for name in families:
            families[name].append(getattr(result, name).elapsed)
        if i % args.baseline_every == 0:
            vertices = wrench_vertices(gripper, state, params)
            plain, elapsed = timed(lambda: wrench_index_qhull(vertices))
            baseline.append(elapsed)
            relative = abs(result.wrench.index - plain.index) / abs(plain.index)
            assert relative <= 1e-9, f"I_f differs: {result.wrench.index!r} vs {plain.index!r}"

    median_full, median_base = statistics.median(full), statistics.median(baseline)
    print(f"I_f = {result.wrench.index:.12g} N (plain hull {plain.index:.12g} N, "
          f"hull of {result.wrench.hull_points} of {len(vertices)} vertices), "
          f"force closure {result.wrench.force_closure}")
    print(f"full evaluation: median {median_full * 1e3:.2f} ms over {len(full)} "
          f"(target <= 10 ms)")
    for name, values in families.items():
        print(f"  {name:15s} median {statistics.median(values) * 1e3:.3f} ms")
    print(f"baseline ConvexHull I_f: median {median_base * 1e3:.2f} ms over {len(baseline)}")
    print(f"ratio baseline / full evaluation: {median_base / median_full:.1f}x")

    sweep, sweep_base = [], []
    for other in states[::10]:
        result, elapsed = timed(lambda: evaluate_grasp(gripper, other, params))
        vertices = wrench_vertices(gripper, other, params)
        plain, base = timed(lambda: wrench_index_qhull(vertices))
        assert abs(result.wrench.index - plain.index) <= 1e-9 * abs(plain.index)
        sweep.append(elapsed)
        sweep_base.append(base)
    print(f"sweep of {len(sweep)} phase-2 states: median {statistics.median(sweep) * 1e3:.2f} ms, "
          f"max {max(sweep) * 1e3:.2f} ms; baseline median "
          f"{statistics.median(sweep_base) * 1e3:.2f} ms; I_f equal within 1e-9 everywhere")


if __name__ == "__main__":
    main()
