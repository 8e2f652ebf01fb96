# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
PNG of the fingertip model's Fig. 5 (Inoue & Hirai 2005).

Fig. 10 comes from an outputs bag (:mod:`softfinger_ros.tools.plot`).
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import matplotlib


matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from softfinger_ros.core.fingertip import HemisphericalFingertip  # noqa: E402


def plot_fig5(fingertip: HemisphericalFingertip, path: Path,
              displacements_mm: Sequence[float] = (2.0, 4.0, 6.0, 8.0)) -> Path:
    """
    Plot Fig. 5: U [1e-3 N m] against the orientation theta_obj in [-25, 25] deg for several d.

    Points outside the model's validity domain (d >= a, or |theta| > max_tilt(d)) are left out.
    """
    thetas_deg = np.linspace(-25.0, 25.0, 201)
    thetas = np.radians(thetas_deg)
    fig, ax = plt.subplots(figsize=(5.5, 4.0))
    for d_mm in displacements_mm:
        d = d_mm * 1e-3
        energy = np.where(fingertip.in_domain(d, thetas), fingertip.energy(d, thetas), np.nan)
        ax.plot(thetas_deg, energy * 1e3, label=f'd = {d_mm:.1f} mm')
    ax.set_xlabel('orientation angle θ_obj [deg]')
    ax.set_ylabel('potential energy [1e-3 N m]')
    ax.set_title(f'Fig. 5: local minimum of U (a = {fingertip.radius * 1e3:g} mm)')
    ax.legend()
    ax.grid(alpha=0.3)
    return _save(fig, path)


def _save(fig, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
