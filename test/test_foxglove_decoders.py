# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Foxglove reads process's bag: every message to its exact end, and the same markers as Python.

Its own MCAP reader (@mcap/core) and ROS 2 decoder (@foxglove/rosmsg +
@foxglove/rosmsg2-serialization) decode every message of every topic to its exact end, and the
markers they decode equal Python's decoding.

Runs under node (test/foxglove/read_bag.mjs, packages pinned by test/foxglove/package-lock.json
and installed once with ``npm ci`` into the venv, ``.venv/foxglove-check/``); skipped when node
or npm is missing or the npm packages cannot be installed.
"""
import json
import math
from pathlib import Path
import shutil
import subprocess
import sys

from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
import pytest
from softfinger_ros.io import msg_schemas
from softfinger_ros.io.bag_reader import BagReader
from softfinger_ros.tools.make_bag import make_swing_bag
from softfinger_ros.tools.process import MARKER_TOPIC, process_bag


HERE = Path(__file__).resolve().parent / 'foxglove'


@pytest.fixture(scope='module')
def foxglove_reader():
    if shutil.which('node') is None or shutil.which('npm') is None:
        pytest.skip('node/npm not installed')
    work = Path(sys.prefix) / 'foxglove-check'
    lock = (HERE / 'package-lock.json').read_text()
    if not (work / 'node_modules').is_dir() or (work / 'package-lock.json').read_text() != lock:
        shutil.rmtree(work, ignore_errors=True)
        work.mkdir(parents=True)
        for name in ('package.json', 'package-lock.json'):
            shutil.copy(HERE / name, work / name)
        done = subprocess.run(['npm', 'ci', '--no-audit', '--no-fund'], cwd=work,
                              capture_output=True, text=True, timeout=600)
        if done.returncode != 0:
            shutil.rmtree(work / 'node_modules', ignore_errors=True)
            pytest.skip(f'npm ci failed: {done.stderr.strip()[-300:]}')
    shutil.copy(HERE / 'read_bag.mjs', work / 'read_bag.mjs')

    def read(path):
        done = subprocess.run(['node', str(work / 'read_bag.mjs'), str(path)], capture_output=True,
                              text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        return json.loads(done.stdout)
    return read


@pytest.mark.parametrize('compression', ['zstd', 'lz4'])
def test_foxglove_decodes_every_message_and_the_same_markers(tmp_path, foxglove_reader,
                                                             compression):
    inp, out = tmp_path / 'in.mcap', tmp_path / 'out.mcap'
    make_swing_bag(inp, rate_hz=50.0, swings=1)
    summary = process_bag(inp, out, compression=compression)
    seen = foxglove_reader(out)
    assert seen['done']
    counts, last = {}, None
    with BagReader(out) as reader:
        for m in reader.messages():
            counts[m.channel.topic] = counts.get(m.channel.topic, 0) + 1
            if m.channel.topic == MARKER_TOPIC:
                last = bytes(m.data)
    assert {t: v['count'] for t, v in seen['topics'].items()} == counts == summary.written
    assert all(v['exact'] and v['encoding'] == 'ros2msg/cdr' for v in seen['topics'].values())
    assert seen['topics'][MARKER_TOPIC]['schema'] == msg_schemas.MARKER_ARRAY

    decode = DecoderFactory().decoder_for('cdr', Schema(
        id=1, name=msg_schemas.MARKER_ARRAY, encoding='ros2msg',
        data=msg_schemas.definition(msg_schemas.MARKER_ARRAY).encode()))
    ours = decode(last).markers
    assert len(seen['lastMarkers']) == len(ours) == 7
    for theirs, m in zip(seen['lastMarkers'], ours):
        assert (theirs['ns'], theirs['id'], theirs['type'], theirs['action'], theirs['frame_id']) \
            == (m.ns, m.id, m.type, m.action, m.header.frame_id)
        assert theirs['stamp'] == [m.header.stamp.sec, m.header.stamp.nanosec]
        p, q, s, c = m.pose.position, m.pose.orientation, m.scale, m.color
        assert theirs['position'] == [p.x, p.y, p.z]
        assert theirs['orientation'] == [q.x, q.y, q.z, q.w]
        assert theirs['scale'] == [s.x, s.y, s.z]
        assert theirs['color'] == [c.r, c.g, c.b, c.a]
        assert theirs['points'] == len(m.points) and theirs['text'] == m.text
        if m.points:
            assert theirs['first_point'] == [m.points[0].x, m.points[0].y, m.points[0].z]
            assert all(math.isfinite(v) for v in theirs['first_point'])
    assert 'U = ' in seen['lastMarkers'][-1]['text']
