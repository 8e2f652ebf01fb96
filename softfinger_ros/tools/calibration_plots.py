# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The plots of ``softfinger fit --plot`` and ``softfinger compare --plot``.

- ``measured_vs_predicted.png``: every measured channel (orientation, the centre's x and y,
  the fingertip forces, the joint efforts) against time, the measurements as dots and each
  prediction (before and after a fit, or the model compared) as a line along the whole path;
- ``residuals.png``: measured minus predicted of every channel against time, per prediction.

Time is the JointState stamps' since the first one. No rclpy.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib


matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
from softfinger_ros.core.calibration import PathPrediction, residuals  # noqa: E402
from softfinger_ros.core.sensor_model import CHANNELS  # noqa: E402
from softfinger_ros.tools.recording import Recording, shown  # noqa: E402


COLOURS = ('tab:orange', 'tab:blue', 'tab:green')


def _channels(recording: Recording):
    """Yield (kind, channel index, channel name, [measurement sets]) of every measured channel."""
    for kind, names in CHANNELS.items():
        sets = [m for m in recording.measurements if m.kind == kind]
        for c, name in enumerate(names):
            mine = [m for m in sets if (m.channel == c).any()]
            if mine:
                yield kind, c, name, mine


def plot_recording(out_dir: str | Path, recording: Recording,
                   predictions: list[tuple[str, PathPrediction]], fitted=()) -> list[Path]:
    """
    Write the two figures into ``out_dir`` (created); return their paths.

    ``fitted``: the parameters a fit was asked for (efforts are in N m unless a scale is one).
    """
    out_dir = Path(out_dir)
    channels = list(_channels(recording))
    stamps = recording.path.stamps_ns
    t = (stamps - stamps.min()) / 1e9
    figures = {name: plt.subplots(len(channels), 1, figsize=(10, 2.2 * len(channels) + 0.6),
                                  sharex=True, squeeze=False)
               for name in ('measured_vs_predicted', 'residuals')}
    for row, (kind, c, name, sets) in enumerate(channels):
        factor, unit = shown(kind, recording, fitted)
        measured_ax = figures['measured_vs_predicted'][1][row, 0]
        residual_ax = figures['residuals'][1][row, 0]
        for m in sets:
            mine = m.channel == c
            measured_ax.plot(t[m.index[mine]], m.value[mine] * factor, '.', color='0.6',
                             markersize=2.5, label='measured' if m is sets[0] else None)
        for (label, prediction), colour in zip(predictions, COLOURS):
            measured_ax.plot(t, prediction.channels(kind)[:, c] * factor, color=colour,
                             linewidth=1.0, label=label)
            for m in sets:
                mine = m.channel == c
                r = residuals(m, prediction)[mine]
                residual_ax.plot(t[m.index[mine]], r * factor, '.', color=colour, markersize=2,
                                 label=label if m is sets[0] else None)
        residual_ax.axhline(0.0, color='0.3', linewidth=0.6)
        for ax, what in ((measured_ax, ''), (residual_ax, 'residual ')):
            ax.set_ylabel(f'{what}{kind} {name}\n[{unit}]', fontsize=8)
            ax.grid(alpha=0.3)
        if row == 0:
            measured_ax.legend(loc='upper right', fontsize=8, ncols=1 + len(predictions))
            residual_ax.legend(loc='upper right', fontsize=8, markerscale=4,
                               ncols=len(predictions))
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    titles = {'measured_vs_predicted': 'measured (dots) and predicted',
              'residuals': 'measured - predicted'}
    for name, (figure, axes) in figures.items():
        axes[-1, 0].set_xlabel('t [s] (JointState stamps)')
        figure.suptitle(f'{recording.bag.name}: {titles[name]}')
        figure.tight_layout()
        path = out_dir / f'{name}.png'
        figure.savefig(path, dpi=110)
        plt.close(figure)
        written.append(path)
    return written
