# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The suite never joins the user's ROS graph (conftest.py).

Its own domain, localhost discovery.
"""
import os
from pathlib import Path
import subprocess
import sys

from conftest import suite_domain_id
import pytest


TEST_DIR = Path(__file__).resolve().parent


def test_an_explicit_test_domain_wins_over_the_users_domain():
    assert suite_domain_id({'ROS_DOMAIN_ID': '7', 'SOFTFINGER_TEST_DOMAIN_ID': '33'}, 1234) == 33
    with pytest.raises(ValueError, match='SOFTFINGER_TEST_DOMAIN_ID'):
        suite_domain_id({'SOFTFINGER_TEST_DOMAIN_ID': '999'}, 1)


@pytest.mark.parametrize('user', ['7', '0', '42', ''])
def test_a_derived_domain_is_never_the_users_one(user):
    domains = {suite_domain_id({'ROS_DOMAIN_ID': user}, pid) for pid in range(300)}
    assert str(user) not in {str(d) for d in domains} and 0 not in domains
    assert domains <= set(range(1, 102)) and len(domains) > 50     # spread over PIDs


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
        env = {k: v for k, v in os.environ.items() if k != 'SOFTFINGER_TEST_DOMAIN_ID'}
        env.update({'ROS_DOMAIN_ID': '7', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', **extra})
        run = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-s', '-p', 'no:cacheprovider',
                              str(probe)], cwd=tmp_path, env=env, capture_output=True, text=True,
                             timeout=120)
        assert run.returncode == 0, run.stdout + run.stderr
        line = next(text for text in run.stdout.splitlines() if 'DOMAIN' in text)
        domain, discovery = line.split('DOMAIN ', 1)[1].split()
        assert discovery == 'LOCALHOST'
        assert domain != '7' and (expected is None or domain == expected)
