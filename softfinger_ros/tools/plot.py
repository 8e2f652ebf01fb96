# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``softfinger plot``: PNG figures from an outputs bag (what process or a live recording wrote).

- ``fig10.png``: the paper's Fig. 10 -- (a) U against theta_obj, (b) d_l against d_r -- with the
  samples coloured by time (an outputs bag carries no phase);
- ``timeseries.png``: theta_obj, d_r, d_l, U and I_f against their header stamps, each line
  broken where its data stop (:func:`with_gaps`) (U, which has
  no header, takes the stamp of the displacements it was published with, :func:`pair_energies`;
  what has no partner is left out, with a warning that gives the counts). I_f is the value of
  the first /diagnostics key naming ``I_f`` (the stability
  node's generable-wrench index, e.g. ``generable wrench I_f [N]``); the panel says
  so when the bag has none. I_f is placed at its status's ``state stamp [s]``: a live
  stability node stamps /diagnostics with its own clock.

The topics are found by type and name (:func:`~softfinger_ros.io.bag_topics.solver_topics`),
so a recording of a namespaced set-up (``/gripper/object_pose`` ...) plots too; ``namespace``
picks one of several. Streams the bag once; keeps one float per sample and series. No rclpy.
"""
from __future__ import annotations

from pathlib import Path
import re
import sys

import matplotlib


matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from softfinger_ros.core.frames import yaw_from_quaternion  # noqa: E402
from softfinger_ros.io import cdr  # noqa: E402
from softfinger_ros.io.bag_reader import BagError, BagReader, MAX_CHUNK_BYTES  # noqa: E402
from softfinger_ros.io.bag_topics import solver_topics  # noqa: E402
from softfinger_ros.logic.message_conversion import stamp_to_ns  # noqa: E402
from softfinger_ros.logic.solver_statuses import parse_stamp, STATE_STAMP_KEY  # noqa: E402


_I_F = re.compile(r'\bI_f\b')      # e.g. "generable wrench I_f [N]" of the stability node


def pair_energies(displacements: list[tuple[int, int]], energies: list[tuple[int, float]]
                  ) -> tuple[list[int], list[float], int, int]:
    """
    Return the stamps and values of the energies paired with their displacements, and the misses.

    ``displacements`` are (publish time, header stamp), ``energies`` (publish time, value), each
    in the bag's order. solver_node publishes an input's displacements and then its energy in one
    callback, so in publish-time order each energy follows its own displacements and precedes the
    next input's: an energy takes the stamp of the displacements right before it. A recording
    that starts or stops between the two leaves one without a partner: returned are the counts of
    energies and of displacements left out. A message recorded twice (a chunk written twice: the
    same publish time and content) is one message.
    """
    merged = sorted([(t, 0, i) for i, (t, _) in enumerate(displacements)]
                    + [(t, 1, i) for i, (t, _) in enumerate(energies)])
    stamps, values, pending, lone_energies, lone_displacements = [], [], None, 0, 0
    last = None             # the latest message taken, (kind, publish time, content)
    for t, kind, i in merged:
        record = (kind, t, (displacements if kind == 0 else energies)[i][1])
        if record == last:
            continue
        last = record
        if kind == 0:
            lone_displacements += pending is not None
            pending = displacements[i][1]
        elif pending is None:
            lone_energies += 1
        else:
            stamps.append(pending)
            values.append(energies[i][1])
            pending = None
    return stamps, values, lone_energies, lone_displacements + (pending is not None)


def read_series(path: str | Path, namespace: str | None = None,
                max_chunk_bytes: int = MAX_CHUNK_BYTES
                ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """
    Return name -> (stamp [s since the first stamp], value) for theta_obj, d_r, d_l, U, I_f.

    In file order (see :func:`in_stamp_order`).
    """
    series: dict[str, tuple[list, list]] = {k: ([], [])
                                            for k in ('theta_obj', 'd_r', 'd_l', 'U', 'I_f')}

    def add(name, stamp_ns, value):
        series[name][0].append(stamp_ns)
        series[name][1].append(value)
    displacements, energies = [], []      # (publish time, stamp or value): paired below

    try:
        with BagReader(path, max_chunk_bytes) as reader:
            prefix, topics = solver_topics(reader.all_channels(), namespace, path)
            role = {topic: name for name, topic in topics.items() if name != 'solver_status'}
            for msg in reader.messages(set(role), check_order=False):
                topic = role[msg.channel.topic]
                if topic == 'object_pose':
                    pose = cdr.decode_pose_stamped(msg.data)
                    add('theta_obj', stamp_to_ns(pose.header.stamp),
                        yaw_from_quaternion(*pose.pose.orientation))
                elif topic == 'fingertip_displacements':
                    disp = cdr.decode_joint_state(msg.data)
                    add('d_r', stamp_to_ns(disp.header.stamp), disp.position[0])
                    add('d_l', stamp_to_ns(disp.header.stamp), disp.position[1])
                    displacements.append((msg.publish_time, stamp_to_ns(disp.header.stamp)))
                elif topic == 'potential_energy':
                    energies.append((msg.publish_time, cdr.decode_float64(msg.data)))
                else:
                    diag = cdr.decode_diagnostic_array(msg.data)
                    for status in diag.status:
                        values = {kv.key: kv.value for kv in status.values}
                        value = next((v for k, v in values.items() if _I_F.search(k)), None)
                        if value is None:
                            continue
                        # the stamp of the evaluated state, not the header's (the live node's
                        # wall clock)
                        stamp = parse_stamp(values.get(STATE_STAMP_KEY, 'none'))
                        add('I_f', stamp_to_ns(diag.header.stamp)
                            if stamp is None else stamp, float(value))
                        break
    except cdr.CdrError as exc:     # a message that is not the type its channel says
        raise BagError(f'{path}: {exc}') from None
    if not energies:
        raise BagError(f'{path}: no {prefix}potential_energy: not an outputs bag (run softfinger '
                       f'process)')
    if len(energies) == len(displacements):
        # Float64 has no header: the solver publishes energy and displacements for the same
        # inputs in the same order, so the k-th energy has the k-th displacement's stamp
        series['U'] = ([s for _, s in displacements], [v for _, v in energies])
    else:                   # a live recording: its topics start and stop at other messages
        stamps, values, lone_u, lone_d = pair_energies(displacements, energies)
        series['U'] = (stamps, values)
        if lone_u or lone_d:
            print(f'softfinger plot: {path}: {len(energies)} {prefix}potential_energy against '
                  f'{len(displacements)} {prefix}fingertip_displacements; {len(values)} paired '
                  f'by publish time, {lone_u} energies and {lone_d} displacements without a '
                  'partner left out', file=sys.stderr)
        if not values:
            raise BagError(f'{path}: no {prefix}potential_energy pairs with a '
                           f'{prefix}fingertip_displacements message by publish time')
    start = min(min(t) for t, _ in series.values() if t)
    return {k: ((np.array(t, dtype=np.int64) - start) / 1e9, np.array(v))
            for k, (t, v) in series.items()}


def in_stamp_order(series, path) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], str]:
    """
    Return the series sorted by stamp, each repeated sample (same stamp, same value) once.

    And a warning when a series was not in order (e.g. a chunk written twice), else '' (the
    series as they are). A line drawn in file order would go back in time without a word.
    """
    unordered = [name for name, (t, _) in series.items() if (np.diff(t) < 0).any()]
    if not unordered:
        return series, ''
    ordered, repeated = {}, 0
    for name, (t, v) in series.items():
        order = np.lexsort((v, t))
        t, v = t[order], v[order]
        keep = np.ones(len(t), dtype=bool)
        keep[1:] = (np.diff(t) != 0) | (v[1:] != v[:-1])
        repeated += int(len(t) - keep.sum())
        ordered[name] = (t[keep], v[keep])
    return ordered, (f"{path}: the stamps of {', '.join(unordered)} go back in time (e.g. a "
                     f'chunk written twice): drawn in stamp order, {repeated} repeated samples '
                     'dropped')


GAP_STEPS = 10      # a line breaks where the stamps jump by more than this many median steps
MIN_GAP = 0.5       # [s] ... and by more than this (a live driver's jitter is no gap)


def with_gaps(t: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Return ``t``, ``v`` with a NaN between two samples where the data stop (the line breaks).

    A gap: a step of more than GAP_STEPS median steps and MIN_GAP seconds (56 s with the driver
    off is a gap in the line, not a slow linear change).
    """
    if len(t) < 2:
        return t, v
    steps = np.diff(t)
    limit = max(GAP_STEPS * float(np.median(steps)), MIN_GAP)
    cuts = np.flatnonzero(steps > limit) + 1
    return (np.insert(t.astype(float), cuts, np.nan),
            np.insert(v.astype(float), cuts, np.nan))


def _matched(series, a: str, b: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the samples of ``a`` and ``b`` at the stamps both have."""
    ta, va = series[a]
    tb, vb = series[b]
    common, ia, ib = np.intersect1d(ta, tb, return_indices=True)
    return common, va[ia], vb[ib]


def plot_outputs(path: str | Path, out_dir: str | Path = '.', namespace: str | None = None,
                 max_chunk_bytes: int = MAX_CHUNK_BYTES) -> list[Path]:
    """
    Write fig10.png and timeseries.png into ``out_dir``; return their paths.

    Series out of stamp order are sorted, with a warning on stderr (:func:`in_stamp_order`).
    """
    series, warning = in_stamp_order(read_series(path, namespace, max_chunk_bytes), path)
    if warning:
        print(f'softfinger plot: warning: {warning}', file=sys.stderr, flush=True)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)

    fig, (ax_u, ax_d) = plt.subplots(1, 2, figsize=(10.0, 4.2))
    t, theta, energy = _matched(series, 'theta_obj', 'U')
    points = ax_u.scatter(np.degrees(theta), energy * 1e3, c=t, s=4, cmap='viridis')
    ax_u.set(xlabel='θ_obj [deg]', ylabel='potential energy U [N mm]',
             title='Fig. 10(a): energy against orientation')
    t_d, d_r, d_l = _matched(series, 'd_r', 'd_l')
    ax_d.scatter(d_r * 1e3, d_l * 1e3, c=t_d, s=4, cmap='viridis')
    ax_d.set(xlabel='d_r [mm]', ylabel='d_l [mm]', title='Fig. 10(b): both displacements')
    ax_d.set_aspect('equal', adjustable='datalim')
    for ax in (ax_u, ax_d):
        ax.grid(alpha=0.3)
    fig.colorbar(points, ax=[ax_u, ax_d], label='time [s]')
    fig10 = out_dir / 'fig10.png'
    fig.savefig(fig10, dpi=120)
    plt.close(fig)

    panels = [('theta_obj', 'θ_obj [deg]', np.degrees), ('d_r', 'd_r [mm]', lambda v: v * 1e3),
              ('d_l', 'd_l [mm]', lambda v: v * 1e3), ('U', 'U [N mm]', lambda v: v * 1e3),
              ('I_f', 'I_f [N]', lambda v: v)]
    fig, axes = plt.subplots(len(panels), 1, figsize=(9.0, 10.0), sharex=True)
    for ax, (name, label, scale) in zip(axes, panels):
        t, v = series[name]
        if len(t):
            ax.plot(*with_gaps(t, scale(v)), lw=1.2, marker='.' if len(t) < 100 else None)
        else:
            ax.text(0.5, 0.5, f'no {name} in {Path(path).name}', ha='center', va='center',
                    transform=ax.transAxes, color='grey')
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel('time since the first stamp [s]')
    fig.suptitle(f'outputs of {Path(path).name}')
    fig.tight_layout()
    timeseries = out_dir / 'timeseries.png'
    fig.savefig(timeseries, dpi=120)
    plt.close(fig)
    return [fig10, timeseries]
