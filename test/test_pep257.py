# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""ament_pep257 (pydocstyle, the ament convention) over the package, tests and benchmarks."""

from pathlib import Path

import pytest

ament_pep257 = pytest.importorskip('ament_pep257.main')

ROOT = Path(__file__).resolve().parents[1]
LINTED = ['softfinger_ros', 'test', 'bench', 'launch', 'setup.py']


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257(monkeypatch):
    monkeypatch.chdir(ROOT)
    rc = ament_pep257.main(argv=LINTED)
    assert rc == 0, 'Found code style errors / warnings'
