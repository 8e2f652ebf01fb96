"""Main job: the paper's swing sequence through the quasi-static solver.

Prints the state at the end of every phase (theta_r, theta_l, theta_obj, d_r, d_l, U) and writes
Fig. 5 and Fig. 10 as PNG files. ``python -m softfinger_ros.demo --help`` for options.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from .figures import plot_fig5, plot_fig10
from .gripper import GraspState, QuasiStaticSolver
from .params import paper_gripper
from .swing import PHASE_NAMES, swing_sequence


def phase_table(t: np.ndarray, phase: np.ndarray, swing: np.ndarray,
                states: list[GraspState]) -> str:
    """One row per phase segment: the state at the segment's last sample, in deg, mm and mJ."""
    header = (f"{'t [s]':>6} {'phase':<20} {'θ_r [deg]':>9} {'θ_l [deg]':>9} {'θ_obj [deg]':>11} "
              f"{'d_r [mm]':>8} {'d_l [mm]':>8} {'U [mJ]':>8}  status")
    rows = [header, "-" * len(header)]
    ends = np.flatnonzero(np.r_[(np.diff(phase) != 0) | (np.diff(swing) != 0), True])
    for i in ends:
        s = states[i]
        label = f"{phase[i]} {PHASE_NAMES[int(phase[i])]}" + (f" #{swing[i] + 1}" if phase[i] >= 2 else "")
        rows.append(f"{t[i]:6.2f} {label:<20} {math.degrees(s.theta_r):9.2f} "
                    f"{math.degrees(s.theta_l):9.2f} {math.degrees(s.theta_obj):11.3f} "
                    f"{s.d_r * 1e3:8.3f} {s.d_l * 1e3:8.3f} {s.energy * 1e3:8.2f}  {s.status.value}")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out"), help="directory for the PNG files")
    parser.add_argument("--rate", type=float, default=100.0, help="sample rate [Hz]")
    parser.add_argument("--swings", type=int, default=3, help="number of swings (phase 2 + 3)")
    args = parser.parse_args(argv)

    gripper = paper_gripper()
    seq = swing_sequence(rate_hz=args.rate, swings=args.swings)
    solver = QuasiStaticSolver(gripper)
    states = [solver.solve(float(r), float(l)) for r, l in zip(seq.theta_r, seq.theta_l)]
    print(f"Swing sequence: {len(seq)} samples at {args.rate:g} Hz, {args.swings} swings "
          f"(E = {gripper.fingertip.young_modulus / 1e6:g} MPa, a = {gripper.fingertip.radius * 1e3:g} mm, "
          f"L = {gripper.finger_length * 1e3:g} mm, W_obj = {gripper.object_width * 1e3:g} mm, "
          f"W_fi = {gripper.finger_spacing * 1e3:g} mm)")
    print(phase_table(seq.t, seq.phase, seq.swing, states))

    def column(name: str) -> np.ndarray:
        return np.array([getattr(s, name) for s in states])

    fig5 = plot_fig5(gripper.fingertip, args.out / "fig5_energy_vs_orientation.png")
    fig10 = plot_fig10(column("theta_obj"), column("energy"), column("d_r"), column("d_l"),
                       seq.phase, args.out / "fig10_swing_sequence.png")
    print(f"wrote {fig5}\nwrote {fig10}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
