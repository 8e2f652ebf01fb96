"""PNG figures reproducing the paper's Fig. 5 and Fig. 10 (Inoue & Hirai 2005)."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .fingertip import HemisphericalFingertip  # noqa: E402

# phase -> (colour, line width): phase 3 retraces phase 2's path, so phase 2 is drawn wider below it
PHASE_STYLES = {1: ("tab:blue", 2.0), 2: ("tab:orange", 5.0), 3: ("tab:green", 1.5)}


def plot_fig5(fingertip: HemisphericalFingertip, path: Path,
              displacements_mm: Sequence[float] = (2.0, 4.0, 6.0, 8.0)) -> Path:
    """Fig. 5: U [1e-3 N m] against the orientation theta_obj in [-25, 25] deg for several d."""
    thetas_deg = np.linspace(-25.0, 25.0, 201)
    fig, ax = plt.subplots(figsize=(5.5, 4.0))
    for d_mm in displacements_mm:
        energy = fingertip.energy(d_mm * 1e-3, np.radians(thetas_deg))
        ax.plot(thetas_deg, energy * 1e3, label=f"d = {d_mm:.1f} mm")
    ax.set_xlabel("orientation angle θ_obj [deg]")
    ax.set_ylabel("potential energy [1e-3 N m]")
    ax.set_title(f"Fig. 5: local minimum of U (a = {fingertip.radius * 1e3:g} mm)")
    ax.legend()
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_fig10(theta_obj: np.ndarray, energy: np.ndarray, d_r: np.ndarray, d_l: np.ndarray,
               phase: np.ndarray, path: Path) -> Path:
    """Fig. 10: (a) U [N mm] against theta_obj [deg], (b) d_l against d_r [mm], by phase."""
    fig, (ax_u, ax_d) = plt.subplots(1, 2, figsize=(10.0, 4.0))
    for p, (colour, width) in PHASE_STYLES.items():
        # NaN between segments so a repeated phase is not joined to its previous occurrence
        mask = phase == p
        if not np.any(mask):
            continue
        breaks = np.where(mask, 0.0, np.nan)
        style = dict(color=colour, lw=width, label=f"phase {p}")
        ax_u.plot(np.degrees(theta_obj) + breaks, energy * 1e3 + breaks, **style)
        ax_d.plot(d_r * 1e3 + breaks, d_l * 1e3 + breaks, **style)
    ax_u.set_xlabel("θ_obj [deg]")
    ax_u.set_ylabel("potential energy [N mm]")
    ax_u.set_title("Fig. 10(a): potential energy")
    ax_d.set_xlabel("d_r [mm]")
    ax_d.set_ylabel("d_l [mm]")
    ax_d.set_title("Fig. 10(b): both displacements")
    ax_d.set_aspect("equal", adjustable="datalim")
    for ax in (ax_u, ax_d):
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
