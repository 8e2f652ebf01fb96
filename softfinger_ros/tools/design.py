# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``softfinger design``: sweep fingertip, finger and object parameters over a task.

Every design is rated by ``core.design_rating.evaluate_design`` (ROS-free) and written as one
row of ``DIR/designs.csv`` as soon as it is done, so Ctrl-C keeps every finished design and
``--resume`` skips them. Designs run here (``--workers 1``), on local worker processes
(``--workers N``: a ``distributed.LocalCluster``) or on an existing Dask cluster
(``--scheduler tcp://HOST:PORT``), in batches sized so that scheduling costs well under 5 % of
the compute; each design's row depends on nothing but the design, so it is the same bit for bit
in every case. Every argument is checked before any work starts (one line, exit status 2).
No rclpy.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
import hashlib
import importlib
import io
import json
import math
import os
from pathlib import Path
import sys
import time
from typing import Any, Callable, Sequence

from softfinger_ros import contract
from softfinger_ros.core.design_rating import (Design, DesignResult, evaluate_batch,
                                               evaluate_design, LOWER_IS_BETTER, METRIC_UNITS,
                                               METRICS, Task)
from softfinger_ros.io import cdr
from softfinger_ros.io.bag_reader import BagReader
from softfinger_ros.io.bounded_input import check_output, read_bounded, Refused
from softfinger_ros.logic import design_space
from softfinger_ros.logic.parameter_specs import ModelConfig, STABILITY_PARAMETERS
from softfinger_ros.logic.params_file import node_values, read_params_file
from softfinger_ros.logic.solver_pipeline import InputError


CSV_NAME, SWEEP_NAME = 'designs.csv', 'sweep.json'
MAX_CSV_BYTES = 1 << 30     # [bytes] of a designs.csv read back (a million designs: ~300 MB)
BATCH_SECONDS = 2.0         # [s] of compute per batch: scheduling stays far below 5 % of it
BATCHES_PER_WORKER = 4      # at least this many batches per worker (a short tail)
PROGRESS_PERIOD = 5.0       # [s] between progress lines when stderr is not a terminal
# Dask settings of the workers, also shipped as config/dask/softfinger-workers.yaml for
# `dask worker` (docs/design.md, "Scale"); each took compute from the designs (docs/benchmarks.md):
# - the statistical profiler samples the worker's stack every 10 ms, taking the GIL to do so;
# - the nanny sets MALLOC_TRIM_THRESHOLD_=65536 (None unsets it): glibc then gives freed memory
#   back at once and the next arrays fault it in again (5x the page faults, 10 % of the time);
# - the event loop's 20 ms tick wakes the worker's main thread (5x the context switches).
LOCAL_WORKER_CONFIG = {'distributed.worker.profile.enabled': False,
                       'distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_': None,
                       'distributed.admin.tick.interval': '1s',
                       'distributed.admin.tick.limit': '60s'}


class UsageError(Refused):
    """A bad argument or file: one line, exit status 2, nothing started."""


def read_csv(path: Path, whole_lines: bool = False) -> list[list[str]]:
    """
    Return the rows of the designs.csv ``path``: UsageError (naming it) unless it is CSV text.

    A regular file of at most MAX_CSV_BYTES, UTF-8 without NUL bytes (a binary file is refused
    by its first bad byte, not by a bare decoding error). ``whole_lines``: without a last line
    that has no line end (a row cut by a kill while it was written, which may still have all
    its cells, the last one shortened).
    """
    data = read_bounded(path, MAX_CSV_BYTES, 'a designs.csv')
    try:
        text = data.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise UsageError(f'{path}: not a designs.csv of softfinger design (byte {exc.start} '
                         'is not UTF-8 text)') from None
    if '\0' in text:
        offset = data.index(b'\0')
        raise UsageError(f'{path}: not a designs.csv of softfinger design (byte {offset} is a '
                         'NUL: binary)')
    if whole_lines:
        text = text[:text.rfind('\n') + 1]
    try:
        return list(csv.reader(io.StringIO(text, newline='')))
    except csv.Error as exc:
        raise UsageError(f'{path}: not a designs.csv of softfinger design ({exc})') from None


@dataclass(frozen=True)
class Sweep:
    """Everything that decides the rows: the designs, the task and the metrics."""

    varied: tuple[design_space.VariedParameter, ...]
    points: tuple[dict[str, Any], ...]
    designs: tuple[Design | str, ...]    # a str: why the nodes would refuse that design
    task: Task
    metrics: tuple[str, ...]
    identity: dict[str, Any]             # what sweep.json records, compared by --resume

    @property
    def header(self) -> list[str]:
        inputs = [f'{v.name} [{design_space.parameter_unit(v.name)}]' for v in self.varied]
        return (['design'] + inputs + [f'{m} [{METRIC_UNITS[m]}]' for m in self.metrics]
                + ['clear_when_open', 'rated_states', 'valid', 'reason'])


def _file_digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def joint_path(bag: Path, topic: str, values: dict[str, Any]) -> tuple[list, int]:
    """
    Return the (theta_r, theta_l) path of a bag's JointState on ``topic``, and the refused count.

    The joints are mapped as the nodes map them (``right_joint``, ``right_sign``, ... of
    ``values``); a message the mapping refuses (missing joint, NaN, angle out of range) is
    skipped and counted, as solver_node would skip it.
    """
    _, mapping = ModelConfig.from_values(values)
    path, refused = [], 0
    with BagReader(bag) as reader:
        for message in reader.messages({topic}):
            try:
                path.append(mapping.angles(cdr.decode_joint_state(message.data)))
            except InputError:
                refused += 1
    return path, refused


def parse_task(text: str, values: dict[str, Any], topic: str) -> tuple[Task, dict[str, Any]]:
    """Return the Task of ``swing``, ``grasp:FORCE`` or ``bag:PATH`` and what identifies it."""
    kind, _, argument = text.partition(':')
    if kind == 'swing' and not argument:
        return Task('swing'), {'task': 'swing'}
    if kind == 'grasp':
        try:
            force = float(argument)
        except ValueError:
            raise UsageError(f'--task grasp:FORCE needs a force in N, got {argument!r}') from None
        if not (math.isfinite(force) and force > 0.0):
            raise UsageError(f'--task grasp:FORCE needs a finite force > 0 N, got {argument!r}')
        return Task('grasp', force), {'task': f'grasp:{force!r}'}
    if kind == 'bag' and argument:
        bag = Path(argument)
        try:
            path, refused = joint_path(bag, topic, values)
        except (ValueError, OSError) as exc:
            raise UsageError(f'--task {text}: {exc}') from None
        if not path:
            raise UsageError(f'--task {text}: no usable JointState on {topic} '
                             f'({refused} refused by the joint mapping)')
        if refused:
            print(f'softfinger design: {refused} JointState messages on {topic} refused by the '
                  f'joint mapping (skipped, as solver_node would)', file=sys.stderr)
        return Task('path', path=tuple(path)), {'task': f'bag:{bag.resolve()}',
                                                'bag_sha256': _file_digest(bag), 'topic': topic}
    raise UsageError(f'--task must be swing, grasp:FORCE or bag:PATH, got {text!r}')


def parse_metrics(text: str | None) -> tuple[str, ...]:
    """Return the metrics of ``--metrics a,b`` (all by default), in the CSV's order."""
    if text is None:
        return METRICS
    chosen = [m.strip() for m in text.split(',') if m.strip()]
    unknown = [m for m in chosen if m not in METRIC_UNITS]
    if unknown or not chosen:
        raise UsageError(f'--metrics: unknown metric {unknown[0] if unknown else text!r} '
                         f"(known: {', '.join(METRICS)})")
    return tuple(m for m in METRICS if m in chosen)


def prepare_sweep(vary: Sequence[str], sample: int | None, seed: int, task_text: str,
                  metrics_text: str | None, params_file: Path | None, topic: str) -> Sweep:
    """Check every argument and build every design; UsageError (one line) for anything wrong."""
    try:
        varied = tuple(design_space.parse_vary(text, sample is not None) for text in vary)
        points = design_space.design_points(varied, sample, seed)
        sections = [] if params_file is None else read_params_file(params_file)
        base = node_values(sections, f'/{contract.STABILITY_NODE}', STABILITY_PARAMETERS)
        design_space.build_design(base, {})        # the params file itself must be valid
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UsageError(f'{exc.filename}: {exc.strerror}') from None
    metrics = parse_metrics(metrics_text)
    task, task_identity = parse_task(task_text, base, topic)
    designs = []
    for point in points:
        try:
            designs.append(design_space.build_design(base, point))
        except ValueError as exc:
            designs.append(f'refused: {exc}')
    identity = {'vary': list(vary), 'sample': sample, 'seed': seed, 'metrics': list(metrics),
                'params_file_sha256': None if params_file is None else _file_digest(params_file),
                'designs': len(points), **task_identity}
    return Sweep(varied, tuple(points), tuple(designs), task, metrics, identity)


def _cell(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value)          # round-trips exactly: the rows compare bit for bit
    return str(value)


def row_cells(sweep: Sweep, index: int, result: DesignResult) -> list[str]:
    """Return the CSV cells of design ``index``."""
    point = sweep.points[index]
    return ([str(index)] + [_cell(point[v.name]) for v in sweep.varied]
            + [_cell(float(result.metrics[m])) for m in sweep.metrics]
            + [_cell(result.clear_when_open), str(result.rated_states), _cell(result.valid),
               result.reason])


def refused_result(sweep: Sweep, reason: str) -> DesignResult:
    """Return the row of a design the nodes would refuse: no metrics, the reason."""
    return DesignResult({m: math.nan for m in sweep.metrics}, False, False, reason, 0)


def read_rows(path: Path, header: list[str]) -> dict[int, list[str]]:
    """Return the complete rows of an earlier run's CSV by design index (``--resume``)."""
    rows: dict[int, list[str]] = {}
    table = read_csv(path, whole_lines=True)
    if not table or table[0] != header:
        raise UsageError(f'{path}: its header is not that of this sweep: cannot --resume it')
    for cells in table[1:]:
        if len(cells) == len(header) and cells[0].isdigit():
            rows[int(cells[0])] = cells
    return rows


def _write_all(path: Path, header: list[str], rows: dict[int, list[str]]) -> None:
    temporary = path.with_name(path.name + '.partial')
    with open(temporary, 'w', newline='') as stream:
        writer = csv.writer(stream, lineterminator='\n')
        writer.writerow(header)
        writer.writerows(rows[index] for index in sorted(rows))
    os.replace(temporary, path)


class Progress:
    """A progress bar on a terminal (rate, time left); plain lines every few seconds otherwise."""

    def __init__(self, total: int, done: int, stream=sys.stderr):
        self.total, self.done, self.stream = total, done, stream
        self.start_done, self.start = done, time.monotonic()
        self.last_line = -math.inf
        self.tty = stream.isatty()

    def line(self) -> str:
        elapsed = time.monotonic() - self.start
        rate = (self.done - self.start_done) / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else math.nan
        filled = int(30 * self.done / max(self.total, 1))
        eta = '--:--' if not math.isfinite(left) else f'{int(left) // 60}:{int(left) % 60:02d}'
        return (f'[{"#" * filled}{"." * (30 - filled)}] {self.done}/{self.total} designs, '
                f'{rate:.2f}/s, {eta} left')

    def restart(self) -> None:
        """Count the rate from now."""
        self.start_done, self.start = self.done, time.monotonic()

    def advance(self, count: int) -> None:
        self.done += count
        now = time.monotonic()
        if self.tty:
            print('\r' + self.line(), end='', file=self.stream, flush=True)
        elif now - self.last_line >= PROGRESS_PERIOD or self.done == self.total:
            print(self.line(), file=self.stream, flush=True)
            self.last_line = now

    def close(self) -> None:
        if self.tty:
            print(file=self.stream, flush=True)


def batch_size(first_seconds: float, remaining: int, workers: int) -> int:
    """Designs per batch: about BATCH_SECONDS of compute, >= BATCHES_PER_WORKER per worker."""
    by_time = max(1, math.ceil(BATCH_SECONDS / max(first_seconds, 1e-6)))
    by_spread = max(1, math.ceil(remaining / (BATCHES_PER_WORKER * max(workers, 1))))
    return min(by_time, by_spread)


@dataclass
class RunStats:
    """What a run did: designs evaluated, wall time of the evaluation, compute summed over them."""

    evaluated: int = 0
    wall: float = 0.0
    compute: float = 0.0
    workers: int = 1
    batch: int = 1

    @property
    def overhead(self) -> float:
        """Return workers x wall / compute - 1: the share of worker time not spent computing."""
        return self.workers * self.wall / self.compute - 1.0 if self.compute > 0 else math.nan


def _evaluate(client, work: list[tuple[int, Design]], sweep: Sweep, batch: int,
              done: Callable[[list[tuple[int, DesignResult]]], None]) -> None:
    """Evaluate ``work`` here (client None) or as Dask tasks, calling ``done`` per batch."""
    batches = [work[i:i + batch] for i in range(0, len(work), batch)]
    if client is None:
        for part in batches:
            done(list(zip((i for i, _ in part),
                          evaluate_batch([d for _, d in part], sweep.task, sweep.metrics))))
        return
    from distributed import as_completed
    task = client.scatter(sweep.task, broadcast=True)
    futures = {client.submit(evaluate_batch, [d for _, d in part], task, sweep.metrics,
                             pure=False): [i for i, _ in part] for part in batches}
    try:
        for future in as_completed(futures):
            done(list(zip(futures[future], future.result())))
    finally:
        client.cancel(list(futures))


def _client(workers: int, scheduler: str | None):
    """
    Return (client, cluster) of ``--scheduler`` or of N local processes; (None, None) for 1.

    Every worker has imported the designs' evaluation when it returns (about a second a
    process: part of the start-up, not of the designs' rate). The local workers run with
    :data:`LOCAL_WORKER_CONFIG`.
    """
    if scheduler is None and workers == 1:
        return None, None
    import logging
    import dask
    from distributed import Client, LocalCluster
    if scheduler is not None:
        client, cluster = Client(scheduler, timeout='20s'), None
    else:
        with dask.config.set(LOCAL_WORKER_CONFIG):
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   host='127.0.0.1', dashboard_address='127.0.0.1:0',
                                   silence_logs=logging.ERROR)
        client = Client(cluster)
    client.run(importlib.import_module, evaluate_batch.__module__)
    return client, cluster


def run_sweep(sweep: Sweep, out: Path, resume: bool, workers: int, scheduler: str | None,
              batch: int | None = None, progress_stream=sys.stderr) -> tuple[RunStats, bool]:
    """
    Run the sweep into ``out``; return (stats, interrupted).

    Rows are appended as batches finish and the CSV is rewritten in design order at the end (or
    on Ctrl-C, which cancels the rest and keeps every finished design).
    """
    out.mkdir(parents=True, exist_ok=True)
    csv_path, sweep_path = out / CSV_NAME, out / SWEEP_NAME
    check_output(csv_path)      # never a device, FIFO or socket
    check_output(sweep_path)
    rows: dict[int, list[str]] = {}
    if csv_path.exists():
        if not resume:
            raise UsageError(f'{csv_path} exists: --resume continues it, or choose another --out')
        recorded = json.loads(sweep_path.read_text()) if sweep_path.exists() else None
        if recorded != sweep.identity:
            raise UsageError(f'{sweep_path} records another sweep (designs, task, metrics or '
                             f'params file differ): cannot --resume it')
        rows = read_rows(csv_path, sweep.header)
    sweep_path.write_text(json.dumps(sweep.identity, indent=1) + '\n')
    _write_all(csv_path, sweep.header, rows)
    for index, design in enumerate(sweep.designs):
        if index not in rows and isinstance(design, str):
            rows[index] = row_cells(sweep, index, refused_result(sweep, design))
    work = [(i, d) for i, d in enumerate(sweep.designs) if i not in rows]
    stats = RunStats(workers=1 if scheduler is None and workers == 1 else workers)
    progress = Progress(len(sweep.designs), len(sweep.designs) - len(work), progress_stream)
    client = cluster = None
    stream = open(csv_path, 'a', newline='')
    writer = csv.writer(stream, lineterminator='\n')

    def done(results: list[tuple[int, DesignResult]]) -> None:
        for index, result in results:
            rows[index] = row_cells(sweep, index, result)
            writer.writerow(rows[index])
            stats.compute += result.elapsed
        stream.flush()
        stats.evaluated += len(results)
        progress.advance(len(results))

    interrupted = False
    try:
        if len(work) > 1:           # connect first: an unreachable scheduler costs no design
            client, cluster = _client(workers, scheduler)
            if client is not None:
                stats.workers = len(client.scheduler_info(n_workers=-1)['workers']) or workers
            progress.restart()          # the rate is of designs, not of the cluster's start
        if work:                    # here, to size the batches
            first = evaluate_design(work[0][1], sweep.task, sweep.metrics)
            done([(work[0][0], first)])
            work = work[1:]
        if work:
            stats.batch = batch or batch_size(first.elapsed, len(work), stats.workers)
            start = time.perf_counter()
            _evaluate(client, work, sweep, stats.batch, done)
            stats.wall = time.perf_counter() - start
            stats.compute -= first.elapsed
            stats.evaluated -= 1
    except KeyboardInterrupt:
        interrupted = True
    finally:
        progress.close()
        stream.close()
        _write_all(csv_path, sweep.header, rows)
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    return stats, interrupted


def best_designs(sweep: Sweep, rows: dict[int, list[str]]) -> list[str]:
    """Return one line per metric: the best valid design and its varied values."""
    header = sweep.header
    valid = [cells for cells in rows.values() if cells[header.index('valid')] == 'true']
    lines = [f'{len(valid)} of {len(rows)} designs valid']
    for metric in sweep.metrics:
        column = header.index(f'{metric} [{METRIC_UNITS[metric]}]')
        rated = [cells for cells in valid if math.isfinite(float(cells[column]))]
        if not rated:
            lines.append(f'  {metric}: no valid design')
            continue
        pick = min if metric in LOWER_IS_BETTER else max
        best = pick(rated, key=lambda cells: float(cells[column]))
        inputs = ', '.join(f'{v.name}={float(best[1 + j]):.6g}'
                           for j, v in enumerate(sweep.varied))
        lines.append(f'  best {metric}: {float(best[column]):.6g} {METRIC_UNITS[metric]} '
                     f'(design {best[0]}: {inputs})')
    return lines


def design_command(args) -> int:
    """Run ``softfinger design`` from parsed arguments; return the exit status."""
    try:
        if args.workers is not None and args.scheduler is not None:
            raise UsageError('give --workers or --scheduler, not both')
        workers = (os.cpu_count() or 1) if args.workers is None else args.workers
        if workers < 1:
            raise UsageError(f'--workers must be >= 1, got {workers}')
        if args.batch is not None and args.batch < 1:
            raise UsageError(f'--batch must be >= 1, got {args.batch}')
        if args.scheduler is not None and not args.scheduler.startswith(('tcp://', 'tls://')):
            raise UsageError(f'--scheduler must be tcp://HOST:PORT, got {args.scheduler!r}')
        sweep = prepare_sweep(args.vary, args.sample, args.seed, args.task, args.metrics,
                              args.params_file, args.topic)
        stats, interrupted = run_sweep(sweep, args.out, args.resume, workers, args.scheduler,
                                       args.batch)
    except UsageError as exc:
        print(f'softfinger design: error: {exc}', file=sys.stderr)
        return 2
    rows = read_rows(args.out / CSV_NAME, sweep.header)
    if interrupted:
        print(f'interrupted: {len(rows)} of {len(sweep.designs)} designs kept in '
              f'{args.out / CSV_NAME}; --resume continues', file=sys.stderr)
        return 130
    if stats.evaluated and stats.wall > 0:
        print(f'{stats.evaluated} designs on {stats.workers} worker(s) in {stats.wall:.2f} s '
              f'({stats.evaluated / stats.wall:.2f} designs/s, batches of {stats.batch}); '
              f'compute {stats.compute:.2f} s, scheduling and idle {100 * stats.overhead:.1f} %')
    for line in best_designs(sweep, rows):
        print(line)
    print(f'wrote {args.out / CSV_NAME}')
    return 0
