# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: ``softfinger design`` throughput on 1 and 2 local workers and a 2-worker LocalCluster.

One Latin-hypercube sweep (young_modulus, fingertip_radius, object_width,
roughness_shear_product; the swing task, every metric) is run, in the same run:

1. serially in this process (``--workers 1``, the baseline);
2. on 2 local worker processes (``--workers 2``: the command starts its own LocalCluster);
3. on an existing 2-worker ``distributed.LocalCluster`` (``--scheduler``), started beforehand
   with the settings docs/design.md starts workers with (``LOCAL_WORKER_CONFIG``) and warm (the
   evaluation imported, as after a first sweep); it runs only during its own run, so that its
   idle processes disturb no other;
4. the same with Dask's default settings: what those settings change.

This process keeps OpenBLAS to one thread, as the ``softfinger`` command does.

For each: designs per second over the evaluation (cluster start-up excluded; the end-to-end time
with it is printed too), the compute summed over the designs, and the scheduling overhead
``workers x wall / compute - 1`` (every second a worker was not computing: scheduling,
serialisation, the tail of the last batches). Every run's CSV must equal the serial one byte for
byte. Run::

    .venv/bin/python bench/bench_design.py [--designs 160] [--repeats 2]
"""
from __future__ import annotations

import argparse
import importlib
import io
import os
from pathlib import Path
import tempfile
import time

from softfinger_ros import one_blas_thread
one_blas_thread()       # as the softfinger command does, before numpy is imported
from softfinger_ros.tools.design import (CSV_NAME, LOCAL_WORKER_CONFIG,  # noqa: E402, I100
                                         prepare_sweep, run_sweep)


VARY = ['young_modulus=log:1e5:3e6', 'fingertip_radius=0.015:0.025', 'object_width=0.025:0.035',
        'roughness_shear_product=log:1e5:1e6']


def one_run(label, sweep, out: Path, workers: int, scheduler=None):
    start = time.perf_counter()
    stats, interrupted = run_sweep(sweep, out, False, workers, scheduler,
                                   progress_stream=io.StringIO())
    total = time.perf_counter() - start
    assert not interrupted
    rate = stats.evaluated / stats.wall
    print(f'{label}: {stats.evaluated} designs in {stats.wall:.2f} s ({rate:.2f} designs/s; '
          f'end to end {total:.2f} s), batches of {stats.batch}, compute {stats.compute:.2f} s, '
          f'overhead {100 * stats.overhead:.1f} %')
    return rate, (out / CSV_NAME).read_bytes()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--designs', type=int, default=160)
    parser.add_argument('--repeats', type=int, default=2)
    args = parser.parse_args()
    import dask
    from distributed import Client, LocalCluster
    sweep = prepare_sweep(VARY, args.designs, 7, 'swing', None, None, '/joint_states')
    with tempfile.TemporaryDirectory() as tmp:
        for repeat in range(args.repeats):
            print(f'run {repeat + 1}: load average (1, 5, 15 min) '
                  + ', '.join(f'{v:.1f}' for v in os.getloadavg()))
            base = Path(tmp) / str(repeat)
            serial, reference = one_run('1 worker (serial)', sweep, base / 'serial', 1)
            local, rows = one_run('2 local workers', sweep, base / 'local', 2)
            assert rows == reference, 'the 2-worker rows differ from the serial ones'
            rates = {}
            for label, config in (('2-worker LocalCluster', LOCAL_WORKER_CONFIG),
                                  ("2-worker LocalCluster, Dask's defaults", {})):
                environ = dict(os.environ)      # a nanny leaks its pre-spawn-environ into it
                with dask.config.set(config):
                    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                           host='127.0.0.1', dashboard_address='127.0.0.1:0')
                with cluster, Client(cluster) as client:    # for this run alone
                    client.run(importlib.import_module, 'softfinger_ros.core.design_rating')
                    rates[label], rows = one_run(label, sweep, base / label, 2,
                                                 cluster.scheduler_address)
                os.environ.clear()
                os.environ.update(environ)
                assert rows == reference, f'the rows of the {label} differ from the serial ones'
            shared, default = rates.values()
            print(f'speed-up over 1 worker: 2 local workers {local / serial:.2f}x, '
                  f"LocalCluster {shared / serial:.2f}x, with Dask's defaults "
                  f'{default / serial:.2f}x; rows identical')
        print('load average at the end: ' + ', '.join(f'{v:.1f}' for v in os.getloadavg()))


if __name__ == '__main__':
    main()
