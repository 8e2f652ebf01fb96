# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark of ``softfinger process``: throughput and memory on a 10-minute 1 kHz bag.

    python bench/bench_process.py [--swings 150] [--rate 1000] [--repeat 3] [--workdir DIR]
                                  [--base WORKTREE]

Writes the swing sequence with ``softfinger make-bag --rate 1000 --swings 150`` (599,901
JointState messages, 599.9 s), then, each in a fresh interpreter so peak RSS is its own, and
``--repeat`` times, interleaved (the machine is shared: the median of each and the median of the
per-repeat ratios are reported, the best in brackets):

1. ``softfinger process`` end to end (read, solve, write every output, /grasp_markers at 30 Hz
   and the stability statuses at 1 Hz of bag time), as installed: the timers' outputs in a
   second process (``--jobs 2``); input messages per second, CPU seconds of both processes,
   peak RSS;
2. the same in one process (``--jobs 1``);
3. the same without markers (``marker_rate: 0.0``), so the report gives the markers' share;
4. the baseline: a read-only pass of rosbags over the same bag as a user writes it
   (``AnyReader([bag])``, the types from the bag's own definitions, ``reader.deserialize`` of
   every message), messages per second; the report gives process / baseline;
4b. with ``--base``: ``softfinger process`` (``--jobs 2``) of another worktree (its package first
   on PYTHONPATH), e.g. main before a change, in the same runs;
5. the writers: the messages of a process output written with mcap's public
   ``Writer.add_message`` and with the package's own chunk writer (``McapWriter``), microseconds
   per message, and the check that both wrote the same bytes;
6. tracemalloc's peak while processing (one process), which must not grow with the bag: the
   report repeats it on a bag a tenth as long.
"""
from __future__ import annotations

import argparse
import io
import json
import os
from pathlib import Path
import resource
import statistics
import subprocess
import sys
import tempfile
import time


TARGET_RATE = 30_000     # input JointState messages per second with markers (issue 16)
TARGET_RATIO = 0.66      # of the rosbags read-only pass, in the same run


def _peak_rss_mib() -> float:
    """Return this process's peak resident set (VmHWM: reset by exec, unlike ru_maxrss) [MiB]."""
    for line in Path('/proc/self/status').read_text().splitlines():
        if line.startswith('VmHWM:'):
            return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _phase_process(bag: Path, out: Path, params: str, jobs: str, trace: bool) -> dict:
    from softfinger_ros.tools.process import process_bag
    if trace:
        import tracemalloc
        tracemalloc.start()
    start, cpu_start = time.perf_counter(), time.process_time()
    summary = process_bag(bag, out, params_file=params or None, parallel=jobs == '2')
    elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    result = {'inputs': summary.input_messages, 'seconds': elapsed,
              'rate': summary.input_messages / elapsed, 'written': summary.written,
              'out_mib': out.stat().st_size / 2**20,
              'cpu_seconds': cpu + children.ru_utime + children.ru_stime}
    if trace:
        import tracemalloc
        result['traced_peak_mib'] = tracemalloc.get_traced_memory()[1] / 2**20
    return result


def _phase_rosbags(bag: Path) -> dict:
    from rosbags.highlevel import AnyReader
    start = time.perf_counter()
    count = 0
    with AnyReader([bag]) as reader:        # the types from the bag's own definitions
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            count += 1
    elapsed = time.perf_counter() - start
    return {'inputs': count, 'seconds': elapsed, 'rate': count / elapsed}


def _phase_writers(outputs: Path, repeat: int) -> dict:
    """Write ``outputs``' messages with mcap's public Writer and with McapWriter, interleaved."""
    from mcap.writer import CompressionType, Writer
    from softfinger_ros.io.bag_reader import BagReader
    from softfinger_ros.io.bag_writer import McapWriter

    with BagReader(outputs) as reader:
        messages = [(m.channel.id, m.log_time, bytes(m.data)) for m in reader.messages()]
        channels = {c.id: c for c in reader.channels.values()}

    def write(kind: str) -> tuple[float, bytes]:
        buf = io.BytesIO()
        if kind == 'mcap':
            writer = Writer(buf, compression=CompressionType.ZSTD)
            writer.start(profile='ros2', library='bench')
        else:
            writer = McapWriter(buf, compression='zstd', profile='ros2', library='bench')
        schemas = {}
        for channel in channels.values():
            schema = channel.schema
            if schema.name not in schemas:
                schemas[schema.name] = writer.register_schema(schema.name, schema.encoding,
                                                              schema.data)
            writer.register_channel(channel.topic, 'cdr', schemas[schema.name], channel.metadata)
        add = writer.add_message
        start = time.process_time()
        for channel_id, log_time, data in messages:
            add(channel_id, log_time, data, log_time)
        writer.finish()
        return (time.process_time() - start) / len(messages) * 1e6, buf.getvalue()

    runs: dict[str, list[float]] = {'mcap': [], 'own': []}
    written = {}
    for _ in range(repeat):
        for kind, seconds in runs.items():
            per_message, written[kind] = write(kind)
            seconds.append(per_message)
    return {'messages': len(messages), 'mcap_us': min(runs['mcap']), 'own_us': min(runs['own']),
            'same_bytes': written['mcap'] == written['own']}


def _run_phase(*args: str, base: str | None = None) -> dict:
    """
    Run a phase in a fresh interpreter; return its result, with its own peak RSS [MiB].

    ``base``: a worktree whose package runs it (first on PYTHONPATH).
    """
    env = None
    if base:
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(
            [base, *filter(None, [os.environ.get('PYTHONPATH')])]))
    done = subprocess.run([sys.executable, __file__, '--phase', *args], capture_output=True,
                          text=True, check=True, env=env)
    return json.loads(done.stdout.strip().splitlines()[-1])


def _make(bag: Path, swings: int, rate: float) -> int:
    subprocess.run([sys.executable, '-m', 'softfinger_ros.tools.cli', 'make-bag', str(bag),
                    '--rate', f'{rate:g}', '--swings', str(swings)], check=True,
                   capture_output=True)
    from softfinger_ros.io.bag_reader import BagReader
    with BagReader(bag) as reader:
        return sum(1 for _ in reader.messages())


def _best(runs: list[dict]) -> dict:
    return max(runs, key=lambda r: r['rate'])


def _median(runs: list[dict]) -> dict:
    """Return the run of the median rate (the lower middle one of an even count)."""
    ordered = sorted(runs, key=lambda r: r['rate'])
    return ordered[(len(ordered) - 1) // 2]


def _ratio(runs: dict, name: str) -> str:
    """Return the median and range of run i of ``name`` over run i of rosbags."""
    ratios = [a['rate'] / b['rate'] for a, b in zip(runs[name], runs['rosbags'])]
    return f'{statistics.median(ratios):.2f} ({min(ratios):.2f}-{max(ratios):.2f})'


def _rates(runs: list[dict]) -> str:
    return ', '.join(f"{r['rate']:.0f}" for r in runs)


def _load() -> str:
    return ' '.join(Path('/proc/loadavg').read_text().split()[:3])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    parser.add_argument('--swings', type=int, default=150, help='swings (150: 599.9 s)')
    parser.add_argument('--rate', type=float, default=1000.0)
    parser.add_argument('--workdir', type=Path, default=None)
    parser.add_argument('--repeat', type=int, default=3,
                        help='interleaved runs of each phase; the best is reported')
    parser.add_argument('--base', default=None,
                        help='a worktree of the commit to compare with (e.g. main before a '
                             'change): its softfinger process runs in the same runs')
    parser.add_argument('--sizes', default='10,1',
                        help='bags of swings/N for each N (default: a tenth, then the whole)')
    parser.add_argument('--phase', nargs='+', help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.phase:
        from softfinger_ros import one_blas_thread
        one_blas_thread()       # every phase as the softfinger command runs
        kind, *rest = args.phase
        if kind == 'rosbags':
            result = _phase_rosbags(Path(rest[0]))
        elif kind == 'writers':
            result = _phase_writers(Path(rest[0]), int(rest[1]))
        else:       # process: bag, out, params ('' for none), jobs, trace
            result = _phase_process(Path(rest[0]), Path(rest[1]), rest[2], rest[3],
                                    rest[4] == 'trace')
        result['peak_rss_mib'] = _peak_rss_mib()
        print(json.dumps(result))
        return

    workdir = args.workdir or Path(tempfile.mkdtemp(prefix='bench_process_'))
    workdir.mkdir(parents=True, exist_ok=True)
    no_markers = workdir / 'no_markers.yaml'
    no_markers.write_text('/**:\n  ros__parameters:\n    marker_rate: 0.0\n')
    print(f'softfinger process benchmark (Python {sys.version.split()[0]}, {args.rate:g} Hz '
          f'JointState, medians of {args.repeat} interleaved runs; load average at the start '
          f'{_load()})')
    rows = []
    base = str(Path(args.base).resolve()) if args.base else None
    for swings in (max(1, args.swings // int(n)) for n in args.sizes.split(',')):
        bag = workdir / f'swing_{swings}_{args.rate:g}Hz.mcap'
        inputs = _make(bag, swings, args.rate)
        out = workdir / f'outputs_{swings}.mcap'
        runs = {'jobs2': [], 'jobs1': [], 'nomarkers': [], 'rosbags': [], 'base': []}
        for _ in range(args.repeat):
            runs['jobs2'].append(_run_phase('process', str(bag), str(out), '', '2', '-'))
            runs['rosbags'].append(_run_phase('rosbags', str(bag)))
            if base:
                runs['base'].append(_run_phase('process', str(bag), str(out.with_name(
                    f'base_{out.name}')), '', '2', '-', base=base))
            runs['jobs1'].append(_run_phase('process', str(bag), str(out), '', '1', '-'))
            runs['nomarkers'].append(_run_phase('process', str(bag), str(out), str(no_markers),
                                                '2', '-'))
        traced = _run_phase('process', str(bag), str(out), '', '1', 'trace')
        rows.append((swings, inputs, bag.stat().st_size, runs, traced, out))

    for swings, inputs, size, runs, traced, out in rows:
        jobs2, jobs1 = _median(runs['jobs2']), _median(runs['jobs1'])
        bare, baseline = _median(runs['nomarkers']), _median(runs['rosbags'])
        print(f'\nbag: {inputs} JointState messages ({swings} swings), {size / 2**20:.1f} MiB; '
              'medians')
        for name, run, all_runs in (('process (--jobs 2)', jobs2, runs['jobs2']),
                                    ('process --jobs 1', jobs1, runs['jobs1']),
                                    ('process, no markers', bare, runs['nomarkers']),
                                    *((('base (--jobs 2)', _median(runs['base']),
                                        runs['base']),) if runs['base'] else ())):
            print(f"  {name:20s} {run['rate']:8.0f} inputs/s ({run['seconds']:.2f} s; all runs "
                  f"{_rates(all_runs)}), CPU {run['cpu_seconds'] / run['inputs'] * 1e6:.1f} us "
                  f"per input, peak RSS {run['peak_rss_mib']:.0f} MiB")
        print(f"  rosbags read-only    {baseline['rate']:8.0f} msgs/s (all runs "
              f"{_rates(runs['rosbags'])}), peak RSS {baseline['peak_rss_mib']:.0f} MiB")
        base_ratio = f", base {_ratio(runs, 'base')}" if runs['base'] else ''
        print(f"  ratio to rosbags, median of the runs' (range): --jobs 2 {_ratio(runs, 'jobs2')}"
              f", --jobs 1 {_ratio(runs, 'jobs1')}, no markers {_ratio(runs, 'nomarkers')}"
              f'{base_ratio}')
        print(f"  markers' share of the time (1 - with / without): "
              f"{1 - bare['rate'] / jobs2['rate']:+.2f} wall, "
              f"{1 - bare['cpu_seconds'] / jobs2['cpu_seconds']:+.2f} CPU")
        print(f"  wrote {jobs2['written']}, {jobs2['out_mib']:.1f} MiB; tracemalloc peak "
              f"{traced['traced_peak_mib']:.1f} MiB")
    writers = _run_phase('writers', str(rows[0][5]), str(args.repeat))
    print(f"\nwriters, {writers['messages']} messages of a process output, zstd: mcap's public "
          f"Writer.add_message {writers['mcap_us']:.2f} us/message, McapWriter "
          f"{writers['own_us']:.2f} us/message ({writers['mcap_us'] / writers['own_us']:.1f}x); "
          f"same bytes: {writers['same_bytes']}")
    swings, inputs, size, runs, traced, out = rows[-1]
    rate, baseline = _median(runs['jobs2'])['rate'], _median(runs['rosbags'])['rate']
    met = rate >= TARGET_RATE and rate >= TARGET_RATIO * baseline
    verdict = 'met' if met else 'NOT met'
    print(f'\ntargets >= {TARGET_RATE} inputs/s and >= {TARGET_RATIO} x rosbags: {verdict} '
          f'({rate:.0f}, {rate / baseline:.2f}); load average at the end {_load()}')


if __name__ == '__main__':
    main()
