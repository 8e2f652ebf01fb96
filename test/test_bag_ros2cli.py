# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``ros2 softfinger <verb>`` runs the softfinger verbs (issue 28), where ros2cli is installed."""
from pathlib import Path
import shutil
import subprocess
import sys

import pytest


pytest.importorskip('ros2cli.cli')
ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ROOT / 'bags' / 'swing_sequence.mcap'
ROS2 = ([shutil.which('ros2')] if shutil.which('ros2') else
        [sys.executable, '-c', 'import sys; from ros2cli.cli import main; sys.exit(main())'])
SOFTFINGER = str(Path(sys.executable).parent / 'softfinger')


def _both(*args):
    ros2 = subprocess.run([*ROS2, 'softfinger', *map(str, args)], capture_output=True,
                          text=True, timeout=300)
    own = subprocess.run([SOFTFINGER, *map(str, args)], capture_output=True, text=True,
                         timeout=300)
    return ros2, own


@pytest.mark.parametrize('args', [('info', BUNDLED), ('info', '/nonexistent.mcap'),
                                  ('process', BUNDLED, BUNDLED)])
def test_ros2_softfinger_runs_the_softfinger_verbs(args):
    ros2, own = _both(*args)
    assert (ros2.returncode, ros2.stdout, ros2.stderr) == (own.returncode, own.stdout,
                                                           own.stderr)
    assert ros2.returncode == {'info': 1 if 'nonexistent' in str(args[1]) else 0,
                               'process': 2}[args[0]]


def test_ros2_lists_the_softfinger_command():
    listed = subprocess.run([*ROS2, '-h'], capture_output=True, text=True, timeout=300)
    assert listed.returncode == 0
    assert any(line.split()[:1] == ['softfinger'] for line in listed.stdout.splitlines())
