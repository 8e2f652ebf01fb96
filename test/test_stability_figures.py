# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Figs. 7-8 of Watanabe are written as PNG files."""
import numpy as np
from softfinger_ros.core.stability.paper_example import SECOND_CONTACT_AS_PRINTED
from softfinger_ros.tools.stability_figures import write_figures


def test_figures_are_written_as_png(tmp_path):
    paths = write_figures(tmp_path / 'figs', SECOND_CONTACT_AS_PRINTED, np.array([1e4, 1e5]))
    assert [p.name for p in paths] == ['fig7_manipulability.png', 'fig8_generable_wrench.png']
    for path in paths:
        assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and path.stat().st_size > 5000
