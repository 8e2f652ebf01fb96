# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark of ``softfinger process``: throughput and memory on a 10-minute 1 kHz bag.

    python bench/bench_process.py [--minutes 10] [--rate 1000] [--workdir DIR]

Writes a swing-sequence bag of JointState at ``--rate`` Hz for ``--minutes`` (603,901 messages by
default: whole swings), then, each in a fresh subprocess so peak RSS is its own:

1. ``process`` end to end (read, solve, write /object_pose, /fingertip_displacements,
   /potential_energy, /solver_status, /diagnostics, /grasp_markers at 30 Hz of bag time): input
   messages per second and peak RSS; and the same with ``marker_rate: 0.0`` (no markers), so the
   report gives the markers' cost as a ratio;
2. the same with tracemalloc: peak traced Python memory while streaming;
3. a read-only pass of rosbags over the same bag (AnyReader, deserialising every JointState):
   messages per second -- the baseline; the report gives process / baseline.

Memory is bounded when the peaks do not grow with the bag: the report repeats 1-3 on a bag a
tenth as long for comparison. Each phase runs ``--repeat`` times, interleaved, and the best
rate is reported (this machine may be shared, so single runs are noisy).
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import resource
import subprocess
import sys
import tempfile
import time


TARGET = 20_000     # input JointState messages per second (issue 4)


def _make(path: Path, minutes: float, rate: float) -> tuple[int, float]:
    from softfinger_ros.core.swing import swing_sequence
    from softfinger_ros.tools.make_bag import make_swing_bag

    # the first swing takes 3 s after the 0.9 s hold and close, every further one 4 s
    swings = max(1, math.ceil((minutes * 60.0 - 3.9) / 4.0) + 1)
    count = make_swing_bag(path, rate_hz=rate, swings=swings)
    duration = swing_sequence(rate_hz=1.0, swings=swings).t[-1]
    return count, duration


def _phase_process(bag: Path, out: Path, trace: bool, params: Path | None = None) -> dict:
    from softfinger_ros.tools.process import process_bag
    if trace:
        import tracemalloc
        tracemalloc.start()
    start, cpu_start = time.perf_counter(), time.process_time()
    summary = process_bag(bag, out, params_file=params)
    elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    result = {'inputs': summary.input_messages, 'seconds': elapsed,
              'rate': summary.input_messages / elapsed, 'written': summary.written,
              'out_mib': out.stat().st_size / 2**20, 'cpu_seconds': cpu}
    if trace:
        import tracemalloc
        result['traced_peak_mib'] = tracemalloc.get_traced_memory()[1] / 2**20
    return result


def _phase_rosbags(bag: Path) -> dict:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores
    typestore = get_typestore(Stores.ROS2_JAZZY)
    start = time.perf_counter()
    count = 0
    with AnyReader([bag], default_typestore=typestore) as reader:
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            count += 1
    elapsed = time.perf_counter() - start
    return {'inputs': count, 'seconds': elapsed, 'rate': count / elapsed}


def _rates(results: list[dict]) -> str:
    return ', '.join(f"{r['rate']:.0f}" for r in results)


def _peak_rss_mib() -> float:
    """Return this process's peak resident set (VmHWM: reset by exec, unlike ru_maxrss) [MiB]."""
    for line in Path('/proc/self/status').read_text().splitlines():
        if line.startswith('VmHWM:'):
            return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _run_phase(*args: str) -> dict:
    """Run a phase in a fresh interpreter; return its result, with its own peak RSS [MiB]."""
    done = subprocess.run([sys.executable, __file__, '--phase', *args], capture_output=True,
                          text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    parser.add_argument('--minutes', type=float, default=10.0)
    parser.add_argument('--rate', type=float, default=1000.0)
    parser.add_argument('--workdir', type=Path, default=None)
    parser.add_argument('--repeat', type=int, default=3,
                        help='runs of process and of rosbags, interleaved; the best is reported '
                             '(the machine may be shared)')
    parser.add_argument('--phase', nargs='+', help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.phase:
        kind, *paths = args.phase
        if kind == 'make':
            count, duration = _make(Path(paths[0]), float(paths[1]), float(paths[2]))
            result = {'inputs': count, 'duration': duration}
        elif kind == 'rosbags':
            result = _phase_rosbags(Path(paths[0]))
        elif kind == 'nomarkers':
            result = _phase_process(Path(paths[0]), Path(paths[1]), False, Path(paths[2]))
        else:
            result = _phase_process(Path(paths[0]), Path(paths[1]), trace=(kind == 'trace'))
        result['peak_rss_mib'] = _peak_rss_mib()
        print(json.dumps(result))
        return

    workdir = args.workdir or Path(tempfile.mkdtemp(prefix='bench_process_'))
    workdir.mkdir(parents=True, exist_ok=True)
    no_markers = workdir / 'no_markers.yaml'
    no_markers.write_text('/**:\n  ros__parameters:\n    marker_rate: 0.0\n')
    rows = []
    for minutes in (args.minutes / 10.0, args.minutes):
        bag = workdir / f'swing_{minutes:g}min_{args.rate:g}Hz.mcap'
        made = _run_phase('make', str(bag), str(minutes), str(args.rate))
        out = workdir / f'outputs_{minutes:g}min.mcap'
        runs, bare, baselines = [], [], []
        for _ in range(args.repeat):
            runs.append(_run_phase('process', str(bag), str(out)))
            bare.append(_run_phase('nomarkers', str(bag), str(out), str(no_markers)))
            baselines.append(_run_phase('rosbags', str(bag)))
        traced = _run_phase('trace', str(bag), str(out))
        rows.append((made, bag.stat().st_size, runs, traced, baselines, bare))

    print(f'softfinger process benchmark (Python {sys.version.split()[0]}, {args.rate:g} Hz '
          f'JointState, best of {args.repeat} interleaved runs)')
    for made, size, runs, traced, baselines, bare in rows:
        run = max(runs, key=lambda r: r['rate'])
        baseline = max(baselines, key=lambda r: r['rate'])
        without = max(bare, key=lambda r: r['rate'])
        print(f"\nbag: {made['inputs']} JointState messages, {made['duration']:.1f} s, "
              f'{size / 2**20:.1f} MiB')
        print(f"  process:  {run['rate']:9.0f} msgs/s ({run['seconds']:.2f} s; all runs "
              f'{_rates(runs)}), peak RSS '
              f"{max(r['peak_rss_mib'] for r in runs):.0f} MiB, tracemalloc peak "
              f"{traced['traced_peak_mib']:.1f} MiB")
        print(f"            wrote {run['written']}, {run['out_mib']:.1f} MiB")
        cpu_with = min(r['cpu_seconds'] for r in runs)
        cpu_without = min(r['cpu_seconds'] for r in bare)
        print(f"  process without markers: {without['rate']:9.0f} msgs/s (all runs "
              f"{_rates(bare)}), {without['out_mib']:.1f} MiB; rate with / without "
              f"{run['rate'] / without['rate']:.2f}; CPU time {cpu_with:.2f} s / "
              f'{cpu_without:.2f} s = {cpu_with / cpu_without:.2f} (less sensitive to the '
              f"machine's load)")
        print(f"  rosbags read-only pass (deserialising): {baseline['rate']:9.0f} msgs/s "
              f'(all runs {_rates(baselines)}), peak RSS '
              f"{max(r['peak_rss_mib'] for r in baselines):.0f} MiB")
        print(f"  ratio process / rosbags: {run['rate'] / baseline['rate']:.2f}")
    final = max(r['rate'] for r in rows[-1][2])
    print(f"\ntarget >= {TARGET} msgs/s: {'met' if final >= TARGET else 'NOT met'} ({final:.0f})")


if __name__ == '__main__':
    main()
