# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``softfinger plot``: PNG figures from an outputs bag (what process or a live recording wrote).

- ``fig10.png``: the paper's Fig. 10 -- (a) U against theta_obj, (b) d_l against d_r -- with the
  samples coloured by time (an outputs bag carries no phase);
- ``timeseries.png``: theta_obj, d_r, d_l, U and I_f against their header stamps (U, which has
  no header, takes the stamps of the displacements it was published with; the log time if the
  counts differ). I_f is the value of the first /diagnostics key naming ``I_f`` (the stability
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

import matplotlib


matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from softfinger_ros.io import cdr  # noqa: E402
from softfinger_ros.io.bag_reader import BagError, BagReader  # noqa: E402
from softfinger_ros.io.bag_topics import solver_topics  # noqa: E402
from softfinger_ros.logic.message_conversion import stamp_to_ns, yaw_from_quaternion  # noqa: E402
from softfinger_ros.logic.solver_statuses import parse_stamp, STATE_STAMP_KEY  # noqa: E402


_I_F = re.compile(r'\bI_f\b')      # e.g. "generable wrench I_f [N]" of the stability node


def read_series(path: str | Path, namespace: str | None = None
                ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Return name -> (stamp [s since the first stamp], value) for theta_obj, d_r, d_l, U, I_f."""
    series: dict[str, tuple[list, list]] = {k: ([], [])
                                            for k in ('theta_obj', 'd_r', 'd_l', 'U', 'I_f')}

    def add(name, stamp_ns, value):
        series[name][0].append(stamp_ns)
        series[name][1].append(value)

    try:
        with BagReader(path) as reader:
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
                elif topic == 'potential_energy':
                    add('U', msg.log_time, cdr.decode_float64(msg.data))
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
    if not series['U'][0]:
        raise BagError(f'{path}: no {prefix}potential_energy: not an outputs bag (run softfinger '
                       f'process)')
    if len(series['U'][0]) == len(series['d_r'][0]):
        # Float64 has no header: the solver publishes energy and displacements for the same
        # inputs in the same order, so the k-th energy has the k-th displacement's stamp
        series['U'] = (list(series['d_r'][0]), series['U'][1])
    start = min(min(t) for t, _ in series.values() if t)
    return {k: ((np.array(t, dtype=np.int64) - start) / 1e9, np.array(v))
            for k, (t, v) in series.items()}


def _matched(series, a: str, b: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the samples of ``a`` and ``b`` at the stamps both have."""
    ta, va = series[a]
    tb, vb = series[b]
    common, ia, ib = np.intersect1d(ta, tb, return_indices=True)
    return common, va[ia], vb[ib]


def plot_outputs(path: str | Path, out_dir: str | Path = '.', namespace: str | None = None
                 ) -> list[Path]:
    """Write fig10.png and timeseries.png into ``out_dir``; return their paths."""
    series = read_series(path, namespace)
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
            ax.plot(t, scale(v), lw=1.2, marker='.' if len(t) < 100 else None)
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
