# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The suite never joins the user's ROS graph, nor another test process's (conftest.py).

Its own domain (one per xdist worker, claimed with a lock), localhost discovery, its own
temporary directory; the serial tests after the parallel ones, alone.
"""
import os
from pathlib import Path
import subprocess
import sys

from conftest import (claim_domain, domain_candidates, PROCESS_TIMEOUT, suite_domain_id,
                      USER_DOMAIN)
import pytest


TEST_DIR = Path(__file__).resolve().parent


def _clean_env(**extra):
    """Return this environment without the run's settings (a nested run is a run of its own)."""
    env = {k: v for k, v in os.environ.items()
           if k not in ('SOFTFINGER_TEST_DOMAIN_ID', 'SOFTFINGER_TEST_USER_ROS_DOMAIN_ID',
                        'PYTEST_XDIST_WORKER',
                        'PYTEST_XDIST_TESTRUNUID', 'PYTEST_XDIST_WORKER_COUNT')}
    env.update(extra)
    return env


def test_an_explicit_test_domain_wins_over_the_users_domain(tmp_path):
    assert suite_domain_id({'ROS_DOMAIN_ID': '7', 'SOFTFINGER_TEST_DOMAIN_ID': '33'}, 1234,
                           tmp_path) == 33
    with pytest.raises(ValueError, match='SOFTFINGER_TEST_DOMAIN_ID'):
        suite_domain_id({'SOFTFINGER_TEST_DOMAIN_ID': '999'}, 1, tmp_path)


def test_an_explicit_domain_is_the_first_workers_the_next_ones_the_others():
    def worker(name, user='7', base='5'):
        return domain_candidates({'ROS_DOMAIN_ID': user, 'SOFTFINGER_TEST_DOMAIN_ID': base,
                                  'PYTEST_XDIST_WORKER': name}, 1)
    assert [worker(f'gw{k}') for k in range(4)] == [[5], [6], [8], [9]]   # never the user's 7
    assert worker('gw1', user='', base='0') == [1]                         # nor 0
    with pytest.raises(ValueError, match='worker 2'):
        worker('gw2', base='231')


@pytest.mark.parametrize('user', ['7', '0', '42', ''])
def test_a_derived_domain_is_never_the_users_one(user):
    for pid in range(300):
        candidates = domain_candidates({'ROS_DOMAIN_ID': user, 'PYTEST_XDIST_WORKER': 'gw1'},
                                       pid)
        assert sorted(candidates) == [d for d in range(1, 102) if str(d) != user]
    firsts = {domain_candidates({'ROS_DOMAIN_ID': user}, pid)[0] for pid in range(300)}
    assert len(firsts) > 50                                        # spread over PIDs


def test_a_worker_avoids_the_users_domain_after_the_controller_took_another():
    """The controller's claim is the ROS_DOMAIN_ID its workers inherit; the user's 7 is kept."""
    for pid in range(300):
        candidates = domain_candidates({'ROS_DOMAIN_ID': '12', USER_DOMAIN: '7',
                                        'PYTEST_XDIST_WORKER': 'gw2'}, pid)
        assert 7 not in candidates and len(candidates) == 100


HOLDER = """
import sys
sys.path.insert(0, {test_dir!r})
from pathlib import Path
from conftest import claim_domain
print(claim_domain([3, 4, 5, 6], Path({locks!r})), flush=True)
sys.stdin.readline()
"""


def test_live_processes_never_share_a_derived_domain(tmp_path):
    """Four processes that try the same domains first get four; an ended one frees its own."""
    code = HOLDER.format(test_dir=str(TEST_DIR), locks=str(tmp_path))
    holders = [subprocess.Popen([sys.executable, '-c', code], stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, text=True, env=_clean_env())
               for _ in range(4)]
    try:
        held = [int(p.stdout.readline()) for p in holders]
        assert sorted(held) == [3, 4, 5, 6]
        with pytest.raises(RuntimeError, match='held by other test processes'):
            claim_domain([3, 4, 5, 6], tmp_path)
        freed = held[2]
        holders[2].communicate('\n', timeout=PROCESS_TIMEOUT)
        assert claim_domain([3, 4, 5, 6], tmp_path) == freed
    finally:
        for p in holders:
            if p.poll() is None:
                p.communicate('\n', timeout=PROCESS_TIMEOUT)


@pytest.mark.timeout(3 * PROCESS_TIMEOUT)        # two nested runs, each up to PROCESS_TIMEOUT
def test_the_suite_runs_outside_a_live_users_domain(tmp_path):
    """
    Every test sees another domain than the user's ROS_DOMAIN_ID=7, and localhost discovery.

    pytest runs as `colcon test` would, with the user's ROS_DOMAIN_ID=7 set; with
    SOFTFINGER_TEST_DOMAIN_ID the domain is that one.
    """
    probe = tmp_path / 'test_probe.py'
    probe.write_text('import os\n\ndef test_env():\n'
                     "    print('DOMAIN', os.environ['ROS_DOMAIN_ID'],"
                     " os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'])\n")
    (tmp_path / 'conftest.py').write_text((TEST_DIR / 'conftest.py').read_text())
    for extra, expected in (({}, None), ({'SOFTFINGER_TEST_DOMAIN_ID': '44'}, '44')):
        env = _clean_env(ROS_DOMAIN_ID='7', ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET', **extra)
        run = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-s', '-p', 'no:cacheprovider',
                              str(probe)], cwd=tmp_path, env=env, capture_output=True, text=True,
                             timeout=PROCESS_TIMEOUT)
        assert run.returncode == 0, run.stdout + run.stderr
        line = next(text for text in run.stdout.splitlines() if 'DOMAIN' in text)
        domain, discovery = line.split('DOMAIN ', 1)[1].split()
        assert discovery == 'LOCALHOST'
        assert domain != '7' and (expected is None or domain == expected)
        if expected is None:        # a nested run avoids this process's domain (its lock)
            assert domain != os.environ['ROS_DOMAIN_ID']


PARALLEL_PROBE = """
import os
import time

import pytest


def _log(name, what):
    with open({log!r}, 'a') as f:
        f.write(f"{{time.monotonic():.6f}} {{os.environ.get('PYTEST_XDIST_WORKER')}} "
                f"{{os.environ['ROS_DOMAIN_ID']}} {{os.environ['TMPDIR']}} {{name}} {{what}}\\n")


def _run(name):
    _log(name, 'start')
    end = time.monotonic() + 0.2       # long enough for the workers to overlap
    while time.monotonic() < end:
        pass
    _log(name, 'end')


@pytest.mark.parametrize('i', {parallel})
def test_parallel(i):
    _run(f'parallel{{i}}')
"""
# the last of the three probe modules (each three parallel tests: the scheduler hands out whole
# modules, one to each worker) also has the serial tests and a parallel one after them
SERIAL_PROBE = """

@pytest.mark.serial
@pytest.mark.parametrize('i', range(2))
def test_serial(i):
    _run(f'serial{i}')


def test_later_parallel():
    _run('parallel8')
"""
PROBE_MODULES = {'test_probe_a.py': range(0, 3), 'test_probe_b.py': range(3, 6),
                 'test_probe_c.py': range(6, 8)}


@pytest.mark.timeout(3 * PROCESS_TIMEOUT)
def test_workers_have_their_own_domains_and_directories_and_serial_tests_run_alone(tmp_path):
    """Run ``pytest -n 3`` as scripts/test.sh does, with the user's ROS_DOMAIN_ID=7."""
    log = tmp_path / 'log.txt'
    run_dir = tmp_path / 'run'
    run_dir.mkdir()
    for name, parallel in PROBE_MODULES.items():
        (run_dir / name).write_text(PARALLEL_PROBE.format(log=str(log), parallel=list(parallel))
                                    + (SERIAL_PROBE if name == 'test_probe_c.py' else ''))
    (run_dir / 'conftest.py').write_text((TEST_DIR / 'conftest.py').read_text())
    (run_dir / 'pytest.ini').write_text((TEST_DIR.parent / 'pytest.ini').read_text()
                                        .replace('testpaths = test', 'testpaths = .'))
    run = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider',
                          '-n', '3', '--basetemp', str(tmp_path / 'basetemp')], cwd=run_dir,
                         env=_clean_env(ROS_DOMAIN_ID='7'), capture_output=True, text=True,
                         timeout=2 * PROCESS_TIMEOUT)        # four interpreters start, loaded
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stdout.splitlines()[-1].startswith('11 passed')
    rows = [line.split() for line in log.read_text().splitlines()]
    by_worker = {}
    for _, worker, domain, tmpdir, _, _ in rows:
        by_worker.setdefault(worker, set()).add((domain, tmpdir))
    assert len(by_worker) == 3
    settings = [next(iter(s)) for s in by_worker.values()]
    assert all(len(s) == 1 for s in by_worker.values())          # one domain, one TMPDIR each
    domains = [int(domain) for domain, _ in settings]
    assert len(set(domains)) == 3 and not {0, 7} & set(domains)
    for worker, (_, tmpdir) in zip(by_worker, settings):
        assert Path(tmpdir) == tmp_path / 'basetemp' / f'popen-{worker}' / 'tmpdir'
    times = {(name, what): (float(t), worker) for t, worker, _, _, name, what in rows}
    last_parallel = max(t for (name, what), (t, _) in times.items()
                        if name.startswith('parallel') and what == 'end')
    serial = [times[(f'serial{i}', what)] for i in range(2) for what in ('start', 'end')]
    assert all(t > last_parallel for t, _ in serial)          # after every other test ...
    for tests in ([0, 1, 2], [3, 4, 5], [6, 7, 8]):               # a module's on one worker
        assert len({times[(f'parallel{i}', 'start')][1] for i in tests}) == 1, times
    assert len({worker for _, worker in serial}) == 1          # ... on one worker
    assert serial[1][0] < serial[2][0]                         # one after the other
