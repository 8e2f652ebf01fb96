# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Every source file opens with a copyright line and the SPDX identifier package.xml declares."""

from pathlib import Path
import re
import xml.etree.ElementTree as ElementTree

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCES = sorted(
    path for folder in ('softfinger_ros', 'test', 'bench', 'launch', 'scripts', '.ci')
    for path in (ROOT / folder).rglob('*')
    if path.is_file() and (path.suffix in ('.py', '.sh', '.mjs') or path.name == 'run')
    and 'node_modules' not in path.parts) + [ROOT / 'setup.py']


def _declared_license() -> str:
    return ElementTree.parse(ROOT / 'package.xml').getroot().findtext('license')


def test_package_declares_apache_2():
    assert _declared_license() == 'Apache-2.0'


@pytest.mark.copyright
@pytest.mark.linter
@pytest.mark.parametrize('path', SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_source_file_has_spdx_header(path):
    head = path.read_text().splitlines()[:4]
    comment = '//' if path.suffix == '.mjs' else '#'
    copyright_line = re.compile(rf'^{comment} Copyright \d{{4}} softfinger_ros developers$')
    spdx = f'{comment} SPDX-License-Identifier: {_declared_license()}'
    assert any(copyright_line.match(line) for line in head), f'{path}: no copyright line'
    assert spdx in head, f'{path}: no "{spdx}" line in its first lines'
