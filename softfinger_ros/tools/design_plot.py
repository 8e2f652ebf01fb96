# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``softfinger design-plot``: a heat map or a Pareto front from a sweep's ``designs.csv``.

- Heat map (``--x NAME --y NAME --metric NAME``): the metric over two varied parameters; where
  other parameters vary too, each cell shows the best value over them (the title says so);
  invalid designs are blank. A grid is drawn as cells, a sample as coloured points.
- Pareto front (``--pareto METRIC METRIC``): every valid design in the plane of the two metrics,
  the designs no other design beats in both (higher is better, peak_joint_torque lower) joined
  and listed.
No rclpy.
"""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib


matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from softfinger_ros.core.design_rating import LOWER_IS_BETTER, METRICS  # noqa: E402
from softfinger_ros.io.bounded_input import check_output  # noqa: E402
from softfinger_ros.tools.design import CSV_NAME, read_csv, UsageError  # noqa: E402


def read_table(directory: Path) -> tuple[dict[str, str], list[dict[str, str]]]:
    """
    Return ({name: column header}, rows as {header: cell}) of ``DIR/designs.csv``.

    UsageError (exit status 2, naming the file) for a binary file or a CSV that is not a sweep's.
    """
    path = Path(directory) / CSV_NAME
    table = read_csv(path)
    header = table[0] if table else []
    if header[:1] != ['design'] or 'valid' not in header:
        raise UsageError(f'{path}: not a designs.csv of softfinger design (its header has no '
                         "'design' and 'valid' columns)")
    rows = [dict(zip(header, cells)) for cells in table[1:] if len(cells) == len(header)]
    if not rows:
        raise ValueError(f'{path}: no designs')
    return {column.split(' [')[0]: column for column in header}, rows


_FIXED = ('design', 'clear_when_open', 'rated_states', 'valid', 'reason')


def _column(columns: dict[str, str], name: str, what: str) -> str:
    if name not in columns or name in _FIXED:
        numeric = [n for n in columns if n not in _FIXED]
        raise ValueError(f'{what} {name!r} is not a column of the sweep (columns: '
                         f"{', '.join(numeric)})")
    return columns[name]


def _better(metric: str, a: float, b: float) -> bool:
    return a < b if metric in LOWER_IS_BETTER else a > b


def heat_map(directory: Path, x: str, y: str, metric: str, out: Path | None = None) -> Path:
    """Draw ``metric`` over the varied ``x`` and ``y``; return the PNG's path."""
    columns, rows = read_table(directory)
    cx, cy, cm = (_column(columns, x, '--x'), _column(columns, y, '--y'),
                  _column(columns, metric, '--metric'))
    best: dict[tuple[float, float], float] = {}
    for row in rows:
        key, value = (float(row[cx]), float(row[cy])), float(row[cm])
        if row['valid'] != 'true' or not math.isfinite(value):
            best.setdefault(key, math.nan)
            continue
        if not math.isfinite(best.get(key, math.nan)) or _better(metric, value, best[key]):
            best[key] = value
    xs, ys = sorted({k[0] for k in best}), sorted({k[1] for k in best})
    others = len([n for n in columns if n not in METRICS and n not in _FIXED]) > 2
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    log_x, log_y = _logarithmic(xs), _logarithmic(ys)
    if len(xs) * len(ys) == len(best) and len(xs) > 1 and len(ys) > 1:
        grid = np.array([[best[(vx, vy)] for vx in xs] for vy in ys])
        mesh = ax.pcolormesh(_edges(xs, log_x), _edges(ys, log_y), np.ma.masked_invalid(grid),
                             shading='flat')
    else:
        points = np.array([(k[0], k[1], v) for k, v in best.items()])
        mesh = ax.scatter(points[:, 0], points[:, 1], c=points[:, 2], s=25)
    fig.colorbar(mesh, ax=ax, label=cm)
    ax.set_xscale('log' if log_x else 'linear')
    ax.set_yscale('log' if log_y else 'linear')
    ax.set_xlabel(cx)
    ax.set_ylabel(cy)
    title = f'{metric} over {x} and {y}'
    if others:
        title += '\n(best over the other varied parameters; blank: no valid design)'
    ax.set_title(title, fontsize=9)
    path = Path(out) if out is not None else Path(directory) / f'heatmap_{metric}.png'
    check_output(path)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _logarithmic(values: list[float]) -> bool:
    """Return whether positive values span more than a decade (drawn on a log axis)."""
    return len(values) > 1 and values[0] > 0.0 and values[-1] / values[0] > 10.0


def _edges(values: list[float], log: bool) -> np.ndarray:
    """Return the cell edges around sorted centres (midpoints, geometric on a log axis)."""
    centres = np.log(values) if log else np.asarray(values, dtype=float)
    middle = 0.5 * (centres[1:] + centres[:-1])
    edges = np.concatenate(([2 * centres[0] - middle[0]], middle, [2 * centres[-1] - middle[-1]]))
    return np.exp(edges) if log else edges


def pareto_front(points: np.ndarray, lower_better: tuple[bool, bool]) -> np.ndarray:
    """Return the indices of the rows of ``points`` (N x 2) that no other row dominates."""
    signed = np.where(lower_better, -points, points)          # both to maximise
    keep = []
    for i, p in enumerate(signed):
        dominated = np.any(np.all(signed >= p, axis=1) & np.any(signed > p, axis=1))
        if not dominated:
            keep.append(i)
    return np.array(keep, dtype=int)


def pareto_plot(directory: Path, first: str, second: str, out: Path | None = None
                ) -> tuple[Path, list[dict[str, str]]]:
    """Draw the valid designs in the plane of two metrics with their Pareto front."""
    columns, rows = read_table(directory)
    ca, cb = _column(columns, first, '--pareto'), _column(columns, second, '--pareto')
    valid = [row for row in rows if row['valid'] == 'true'
             and math.isfinite(float(row[ca])) and math.isfinite(float(row[cb]))]
    if not valid:
        raise ValueError(f'{Path(directory) / CSV_NAME}: no valid design with both metrics')
    points = np.array([(float(row[ca]), float(row[cb])) for row in valid])
    front = pareto_front(points, (first in LOWER_IS_BETTER, second in LOWER_IS_BETTER))
    front = front[np.argsort(points[front, 0])]
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    ax.scatter(points[:, 0], points[:, 1], s=12, color='0.6', label='valid designs')
    ax.plot(points[front, 0], points[front, 1], 'o-', color='C3', label='Pareto front')
    ax.set_xlabel(ca)
    ax.set_ylabel(cb)
    ax.legend(fontsize=8)
    ax.set_title(f'Pareto front of {first} and {second} ({len(front)} of {len(valid)} designs)',
                 fontsize=9)
    path = Path(out) if out is not None else Path(directory) / f'pareto_{first}_{second}.png'
    check_output(path)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path, [valid[i] for i in front]
