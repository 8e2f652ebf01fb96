# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: ``softfinger fit`` of a 60 s, 100 Hz recording with poses and efforts.

The recording is the worked example's gripper (tools/synthetic_recording.py: E x 0.6, W_obj
-2 mm, +-1.5 deg offsets, L and W_fi off) running 15 swings (59.9 s, 5,991 JointStates, 5,934
poses, 11,982 efforts), noise, outliers and a 2 ms delay. Measured: the whole command as a user
runs it (the console script: start-up, reading, fitting the seven parameters E, a, L, W_fi,
W_obj and both offsets from the defaults, the report; a subprocess, wall clock) and the fit
alone (``fit_parameters``) in this process. Baseline (same run, interleaved): one plain
evaluation of the path, ``predict_path`` -- the minimum re-tracked along the 5,991 samples as
solver_node does -- of which every trial parameter set of the fit costs one.

Then (issue 26 section 4) the joint fit of 8 such recordings of objects of 8 widths (the width
per recording, the rest shared): the command serial (its baseline, in the same run) against
``--workers 2`` (Dask LocalCluster, its start-up included), interleaved, and whether both wrote
the same params files byte for byte. Run:
    .venv/bin/python bench/bench_calibration.py [--repeats 3] [--multi-repeats 2] [--skip-single]
"""
from __future__ import annotations

import argparse
import os
from pathlib import Path
import statistics
import subprocess
import sys
import tempfile
import time

from softfinger_ros.core.calibration import fit_parameters, predict_path
from softfinger_ros.tools.recording import read_recording, recording_values
from softfinger_ros.tools.synthetic_recording import POSE_TOPIC, write_synthetic_recording


NAMES = ('young_modulus,fingertip_radius,finger_length,finger_spacing,object_width,'
         'right_offset,left_offset')
TARGET = 10.0       # [s] the whole command (issue 26: a 60 s, 100 Hz recording)
WIDTHS = (0.024, 0.026, 0.028, 0.030, 0.031, 0.032, 0.034, 0.036)   # [m] the 8 objects


def multi(tmp: Path, repeats: int) -> None:
    """Time the joint fit of 8 recordings, serial against --workers 2; check the same files."""
    from softfinger_ros.tools.synthetic_recording import DEMO_TRUTH
    bags = []
    for i, width in enumerate(WIDTHS):
        bags.append(tmp / f'object{i}.mcap')
        write_synthetic_recording(bags[-1], DEMO_TRUTH.with_values({'object_width': width}),
                                  swings=15, wrenches=False, seed=100 + i)
    base = [str(Path(sys.executable).parent / 'softfinger'), 'fit', *map(str, bags), '--fit',
            NAMES, '--per-recording', 'object_width', '--pose-topic', POSE_TOPIC, '--effort']
    times: dict[str, list[float]] = {'serial': [], 'workers 2': []}
    for r in range(repeats):
        for label, extra in (('serial', []), ('workers 2', ['--workers', '2'])):
            out = tmp / f'{label.replace(" ", "")}{r}'
            t0 = time.perf_counter()
            run = subprocess.run(base + extra + ['--out', str(out)], capture_output=True,
                                 text=True)
            times[label].append(time.perf_counter() - t0)
            if run.returncode:
                raise SystemExit(run.stderr)
            evaluations = next(line for line in run.stdout.splitlines()
                               if 'evaluations of the 8 paths' in line)
        same = all((tmp / f'serial{r}' / f'{b.stem}.yaml').read_bytes()
                   == (tmp / f'workers2{r}' / f'{b.stem}.yaml').read_bytes() for b in bags)
        print(f'repeat {r}: serial {times["serial"][-1]:.2f} s, --workers 2 '
              f'{times["workers 2"][-1]:.2f} s, params files identical: {same}; '
              f'load average {os.getloadavg()[0]:.1f}')
    s, w = statistics.median(times['serial']), statistics.median(times['workers 2'])
    print(f'8 recordings of 60 s: {evaluations.split(";")[0]}')
    print(f'softfinger fit of 8 recordings, serial:      median {s:8.2f} s over {repeats} '
          f'(worst {max(times["serial"]):.2f} s)')
    print(f'softfinger fit of 8 recordings, --workers 2: median {w:8.2f} s over {repeats} '
          f'(worst {max(times["workers 2"]):.2f} s); serial / parallel {s / w:.2f}')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--multi-repeats', type=int, default=2)
    parser.add_argument('--skip-single', action='store_true',
                        help='only the 8 recordings, serial against --workers 2')
    args = parser.parse_args()
    if args.skip_single:
        with tempfile.TemporaryDirectory() as tmp:
            multi(Path(tmp), args.multi_repeats)
        print(f'load average: {os.getloadavg()[0]:.1f}')
        return
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / 'recording.mcap'
        counts = write_synthetic_recording(bag, swings=15, wrenches=False)
        values = recording_values(None, pose_topic=POSE_TOPIC, effort=True)
        recording = read_recording(bag, values)
        print(f'recording: {recording.seconds:.1f} s, ' + ', '.join(
            f'{topic} {count}' for topic, count in counts.items()))
        command = [str(Path(sys.executable).parent / 'softfinger'), 'fit', str(bag), '--fit',
                   NAMES, '--pose-topic', POSE_TOPIC, '--effort']
        plain, fits, commands, evaluations = [], [], [], 0
        for _ in range(args.repeats):
            for _ in range(5):
                t0 = time.perf_counter()
                predict_path(recording.start, recording.path)
                plain.append(time.perf_counter() - t0)
            result = fit_parameters(recording.path, recording.measurements, recording.start,
                                    NAMES.split(','))
            fits.append(result.seconds)
            evaluations = result.evaluations
            t0 = time.perf_counter()
            run = subprocess.run(command, capture_output=True, text=True,
                                 env=dict(os.environ, PYTHONUNBUFFERED='1'))
            commands.append(time.perf_counter() - t0)
            if run.returncode:
                raise SystemExit(run.stderr)
            progress = sum(1 for line in run.stderr.splitlines() if 'iteration' in line)
    p, f, c = statistics.median(plain), statistics.median(fits), statistics.median(commands)
    print(f'plain evaluation of the path (predict_path): median {p * 1e3:8.1f} ms over '
          f'{len(plain)}')
    print(f'fit_parameters (7 parameters):              median {f:8.2f} s over {len(fits)} '
          f'({evaluations} path evaluations; worst {max(fits):.2f} s)')
    print(f'softfinger fit, the whole command:          median {c:8.2f} s over {len(commands)} '
          f'(worst {max(commands):.2f} s; {progress} progress lines)')
    print(f'ratio fit / plain evaluation: {f / p:.1f}; command / plain evaluation: {c / p:.1f}; '
          f"target {TARGET:g} s for the command: {'met' if max(commands) < TARGET else 'MISSED'}")
    print(f'load average: {os.getloadavg()[0]:.1f}')
    with tempfile.TemporaryDirectory() as tmp:
        multi(Path(tmp), args.multi_repeats)


if __name__ == '__main__':
    main()
