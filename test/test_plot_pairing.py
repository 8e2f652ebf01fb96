# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``softfinger plot`` of a live recording pairs potential_energy with the displacements it came with.

A live recording starts and stops its topics at different messages (3,815 potential_energy
against 3,822 fingertip_displacements in issue 18), so the k-th energy is not the k-th
displacement's: each energy is paired with the displacements published right before it (publish
time), the rest is left out with a warning that gives the counts.
"""
from pathlib import Path

import numpy as np
import pytest
from softfinger_ros.io.bag_reader import BagReader
from softfinger_ros.io.bag_writer import BagWriter
from softfinger_ros.tools.cli import main
from softfinger_ros.tools.plot import pair_energies, read_series
from softfinger_ros.tools.process import process_bag


BUNDLED = Path(__file__).resolve().parents[1] / 'bags' / 'swing_sequence.mcap'
DROPPED_DISPLACEMENTS, DROPPED_ENERGIES = 3, 5     # recording edges: first and last messages


@pytest.fixture(scope='module')
def recordings(tmp_path_factory):
    """(offline outputs bag, a live-like recording of it with its edges cut)."""
    directory = tmp_path_factory.mktemp('pairing')
    offline = directory / 'offline.mcap'
    process_bag(BUNDLED, offline)
    live = directory / 'live.mcap'
    with BagReader(offline) as reader, BagWriter(live) as writer:
        counts = {}
        messages = list(reader.messages(check_order=False))
        totals = {}
        for msg in messages:
            totals[msg.channel.topic] = totals.get(msg.channel.topic, 0) + 1
        for msg in messages:
            topic = msg.channel.topic
            if not writer.has_topic(topic):
                writer.add_topic(topic, msg.channel.type_name)
            k = counts[topic] = counts.get(topic, -1) + 1
            total = totals[topic]
            if topic == '/fingertip_displacements' and k < DROPPED_DISPLACEMENTS:
                continue
            if topic == '/potential_energy' and k >= total - DROPPED_ENERGIES:
                continue
            # as a recorder sees them: each input's displacements published, then its energy
            # 20 us later; received (log time) in another order across topics
            publish = 10**18 + k * 10**6 + (20_000 if topic == '/potential_energy' else 0)
            log = publish + (900_000 if topic == '/potential_energy' else 300_000)
            writer.write(topic, msg.data, log, publish)
    return offline, live


def test_energies_are_paired_with_their_displacements_by_publish_time(recordings, capsys):
    offline, live = recordings
    reference, series = read_series(offline), read_series(live)
    t_ref, u_ref = reference['U']
    n = len(u_ref)
    kept = slice(DROPPED_DISPLACEMENTS, n - DROPPED_ENERGIES)
    t, u = series['U']
    # read_series gives seconds since each bag's first stamp: the same first stamp here (the
    # poses are all kept)
    np.testing.assert_array_equal(u, u_ref[kept])
    np.testing.assert_allclose(t, t_ref[kept], atol=1e-9)
    err = capsys.readouterr().err
    assert (f'{n - DROPPED_ENERGIES} /potential_energy against {n - DROPPED_DISPLACEMENTS} '
            f'/fingertip_displacements; {n - DROPPED_ENERGIES - DROPPED_DISPLACEMENTS} paired by '
            f'publish time, {DROPPED_DISPLACEMENTS} energies and {DROPPED_ENERGIES} displacements '
            'without a partner left out') in err, err


def test_plot_of_the_recording_fills_fig10a_and_warns_once(recordings, tmp_path, capsys):
    _, live = recordings
    assert main(['plot', str(live), '--out', str(tmp_path)]) == 0
    captured = capsys.readouterr()
    assert captured.err.count('softfinger plot: ') == 1
    assert 'paired by publish time' in captured.err
    assert (tmp_path / 'fig10.png').stat().st_size > 20_000


def test_pairing_by_hand():
    # displacements at 10, 20, 30 (stamps 1, 2, 3); energies at 11, 31 and one at 5 before all
    stamps, values, lone_u, lone_d = pair_energies([(10, 1), (20, 2), (30, 3)],
                                                   [(5, -1.0), (11, 0.1), (31, 0.3)])
    assert (stamps, values, lone_u, lone_d) == ([1, 3], [0.1, 0.3], 1, 1)
