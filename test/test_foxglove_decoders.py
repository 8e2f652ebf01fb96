# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Foxglove reads process's bag: every message to its exact end, and the same markers as Python.

Its own MCAP reader (@mcap/core) and ROS 2 decoder (@foxglove/rosmsg +
@foxglove/rosmsg2-serialization) decode every message of every topic to its exact end, and the
markers they decode equal Python's decoding.

Runs under node (test/foxglove/read_bag.mjs) against the packages pinned by
test/foxglove/package-lock.json, which the suite installs once with ``npm ci`` into the venv
(``.venv/foxglove-check/``, reinstalled when the lock file changes; one worker installs while the
others wait on its lock). Without node and npm, or when ``npm ci`` fails, the test fails: it never
passes without having read the bag with Foxglove's code.
"""
import fcntl
import json
import math
import os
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


def foxglove_install(work: Path) -> None:
    """
    Install test/foxglove's pinned packages and reader into ``work``, unless already there.

    The install is complete when ``work/installed.lock`` holds the lock file it installed; an
    exclusive lock on ``work.lock`` keeps concurrent test processes from installing at once.
    """
    for tool in ('node', 'npm'):
        assert shutil.which(tool), f'{tool} is not installed: the Foxglove check needs Node.js'
    lock = (HERE / 'package-lock.json').read_text()
    work.parent.mkdir(parents=True, exist_ok=True)
    with open(work.with_name(work.name + '.lock'), 'w') as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        stamp = work / 'installed.lock'
        if stamp.is_file() and stamp.read_text() == lock:
            _place(HERE / 'read_bag.mjs', work / 'read_bag.mjs')
            return
        shutil.rmtree(work, ignore_errors=True)
        work.mkdir(parents=True)
        for name in ('package.json', 'package-lock.json'):
            shutil.copy(HERE / name, work / name)
        done = subprocess.run(['npm', 'ci', '--no-audit', '--no-fund'], cwd=work,
                              capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, f'npm ci failed: {done.stderr.strip()[-1000:]}'
        stamp.write_text(lock)
        _place(HERE / 'read_bag.mjs', work / 'read_bag.mjs')


def _place(source: Path, target: Path) -> None:
    """Put ``source`` at ``target`` at once (a reader elsewhere sees the old or the new file)."""
    if not target.is_file() or target.read_bytes() != source.read_bytes():
        part = target.with_name(f'{target.name}.{os.getpid()}.part')
        shutil.copy(source, part)
        os.replace(part, target)


@pytest.fixture(scope='module')
def foxglove_reader():
    work = Path(sys.prefix) / 'foxglove-check'
    foxglove_install(work)
    script = work / 'read_bag.mjs'

    def read(path):
        done = subprocess.run(['node', str(script), str(path)], capture_output=True,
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
