# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
ament_flake8 over the package, the tests and the benchmarks.

As ``ros2 pkg create`` sets it up.
"""

from pathlib import Path

import pytest

ament_flake8 = pytest.importorskip('ament_flake8.main')

ROOT = Path(__file__).resolve().parents[1]
LINTED = ['softfinger_ros', 'test', 'bench', 'launch', 'setup.py']


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(monkeypatch):
    monkeypatch.chdir(ROOT)
    rc, errors = ament_flake8.main_with_errors(argv=LINTED)
    assert rc == 0, f'Found {len(errors)} code style errors / warnings:\n' + '\n'.join(errors)
