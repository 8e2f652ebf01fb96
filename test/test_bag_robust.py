# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Bags outside the demo (issue 10).

QoS the nodes offer, mcap fallback, hostile files, rosbag2 directories, namespaced recordings.
"""
from pathlib import Path

import pytest
from softfinger_ros.io import cdr, msg_schemas
from softfinger_ros.io.bag_reader import BagReader
from softfinger_ros.io.bag_writer import BagWriter
from softfinger_ros.io.qos_yaml import parse_profiles
from softfinger_ros.tools.cli import main
from softfinger_ros.tools.process import process_bag


ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ROOT / 'bags' / 'swing_sequence.mcap'
JOINTS = ('right_finger_joint', 'left_finger_joint')


def _run(capsys, *args):
    status = main([str(a) for a in args])
    captured = capsys.readouterr()
    return status, captured.out, captured.err.strip()


def _channels(path):
    with BagReader(path) as reader:
        for _ in reader.messages(check_order=False):
            pass
        return {c.topic: c for c in reader.channels.values()}


# ---- item 17: process records what the live nodes offer --------------------------------------

def test_process_records_solver_status_with_the_qos_the_live_node_offers(tmp_path, ros):
    from softfinger_ros.nodes.rclpy_qos import offered_profile
    from softfinger_ros.nodes.solver_node import SolverNode

    ros.add(SolverNode(context=ros.context))
    probe = ros.node('qos_probe')
    assert ros.spin_until(lambda: probe.get_publishers_info_by_topic('/solver_status'))
    offers = {topic: [offered_profile(i.qos_profile)
                      for i in probe.get_publishers_info_by_topic(topic)]
              for topic in ('/solver_status', '/object_pose', '/fingertip_displacements',
                            '/potential_energy')}
    out = tmp_path / 'out.mcap'
    process_bag(BUNDLED, out)
    channels = _channels(out)
    for topic, offered in offers.items():
        recorded = parse_profiles(channels[topic].metadata['offered_qos_profiles'])
        assert [(p.reliability, p.durability, p.history, p.depth) for p in recorded] == \
            [(p.reliability, p.durability, p.history, p.depth) for p in offered], topic
    [status] = parse_profiles(channels['/solver_status'].metadata['offered_qos_profiles'])
    assert (status.reliability, status.durability) == ('reliable', 'transient_local')


# ---- item 16: hostile files ------------------------------------------------------------------

def _joint_bag(path, count=30, chunk_size=1 << 20, compression='none', start=10**9):
    with BagWriter(path, compression=compression, chunk_size=chunk_size) as bag:
        bag.add_topic('/joint_states', msg_schemas.JOINT_STATE)
        for i in range(count):
            t = start + i * 10**7
            header = cdr.Header(cdr.Time(*divmod(t, 10**9)), '')
            bag.write('/joint_states', cdr.encode_joint_state(
                cdr.JointState(header, JOINTS, (0.05 + 0.001 * i, 0.05), (), ())), t)
    return path


def _with_chunk_crcs(data: bytes) -> bytes:
    """
    Return ``data`` with the CRC of every uncompressed chunk recomputed.

    For use after an edit inside one.
    """
    import struct
    import zlib
    out, pos = bytearray(data), 8
    while pos + 9 <= len(out):
        opcode, length = struct.unpack_from('<BQ', out, pos)
        if opcode == 0x02:          # footer
            break
        if opcode == 0x06:
            body = pos + 9
            (size,) = struct.unpack_from('<I', out, body + 28)
            assert size == 0, 'only uncompressed chunks'
            (records_length,) = struct.unpack_from('<Q', out, body + 32)
            records = bytes(out[body + 40:body + 40 + records_length])
            struct.pack_into('<I', out, body + 24, zlib.crc32(records))
        pos += 9 + length
    return bytes(out)


def _summary(path):
    from mcap.reader import make_reader
    with open(path, 'rb') as f:
        return make_reader(f).get_summary()


def _summary_start(data: bytes) -> int:
    import struct
    return struct.unpack_from('<Q', data, len(data) - 8 - 20)[0]


@pytest.mark.parametrize('command', ['info', 'process', 'plot'])
def test_a_record_that_is_not_utf8_names_the_file_and_the_record(tmp_path, capsys, command):
    bag = _joint_bag(tmp_path / 'latin1.mcap')
    data = bytearray(bag.read_bytes())
    at = data.index(b'/joint_states')        # the data section's channel record
    data[at + 1] = 0xE9                      # 'é' in Latin-1: not UTF-8
    bag.write_bytes(_with_chunk_crcs(bytes(data)))
    args = [command, bag] + ([tmp_path / 'out.mcap'] if command == 'process' else []) + (
        ['--out', tmp_path] if command == 'plot' else [])
    status, _, err = _run(capsys, *args)
    assert status == 1 and err.count('\n') == 0
    assert err.startswith(f'softfinger: error: {bag}: malformed channel record')
    assert 'not UTF-8' in err and 'codec' not in err


def test_info_detects_a_duplicated_chunk_like_process(tmp_path, capsys):
    bag = _joint_bag(tmp_path / 'full.mcap', count=100, chunk_size=800)
    chunks = sorted(_summary(bag).chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(chunks) >= 4
    second = chunks[1]
    data = bag.read_bytes()
    copy = data[second.chunk_start_offset:second.chunk_start_offset + second.chunk_length]
    end = second.chunk_start_offset + second.chunk_length
    # the chunk written twice (its message index records follow the copy: skip them too)
    doubled = tmp_path / 'doubled.mcap'
    doubled.write_bytes(data[:end] + copy + data[end:])
    status, out, err = _run(capsys, 'info', doubled)
    assert status == 1 and err.count('\n') == 0 and 'out of order' in err and str(doubled) in err
    with BagReader(bag) as reader:
        before = sum(1 for m in reader.messages() if m.log_time <= second.message_end_time)
    assert f'Count: {before} ' in out          # what precedes the damage, never a message twice
    status, _, process_err = _run(capsys, 'process', doubled, tmp_path / 'out.mcap')
    assert status == 1 and 'out of order' in process_err


def test_a_corrupted_summary_is_not_trusted(tmp_path, capsys):
    bag = _joint_bag(tmp_path / 'bag.mcap')
    data = bytearray(bag.read_bytes())
    at = data.index(b'sensor_msgs/msg/JointState', _summary_start(bytes(data)))
    data[at + 24:at + 26] = b'\0\0'           # the summary's schema name ends in NULs
    bad = tmp_path / 'zeroed_summary.mcap'
    bad.write_bytes(bytes(data))
    status, out, err = _run(capsys, 'info', bad)
    assert status == 0 and err == ''
    assert 'Type: sensor_msgs/msg/JointState |' in out and '\0' not in out
    assert 'Count: 30 ' in out and 'summary section' in out and 'CRC mismatch' in out
    with BagReader(bad) as reader:
        assert reader.summary_channels() is None         # play falls back to the data
        [channel] = reader.all_channels()
        assert (channel.topic, channel.type_name) == ('/joint_states', msg_schemas.JOINT_STATE)
    with BagReader(bag) as reader:
        [channel] = reader.summary_channels()
        assert (channel.topic, channel.type_name) == ('/joint_states', msg_schemas.JOINT_STATE)


def test_cdr_string_overflow_has_the_malformed_type_prefix():
    good = cdr.encode_joint_state(cdr.JointState(cdr.Header(cdr.Time(1, 2), 'base'), JOINTS,
                                                 (0.1, 0.1), (), ()))
    bad = bytearray(good)
    bad[12:16] = (10**6).to_bytes(4, 'little')       # frame_id claims a megabyte
    with pytest.raises(cdr.CdrError, match=r'^malformed sensor_msgs/msg/JointState: string of '
                                           r'1000000 bytes .* runs past the end'):
        cdr.decode_joint_state(bytes(bad))
    with pytest.raises(cdr.CdrError, match=r'^malformed diagnostic_msgs/msg/DiagnosticArray: '):
        cdr.decode_diagnostic_array(bytes(bad))


def test_a_failed_process_leaves_no_output_and_keeps_an_earlier_one(tmp_path, capsys):
    bag = _joint_bag(tmp_path / 'in.mcap', count=50)
    data = bytearray(bag.read_bytes())
    bad = bytearray(data)
    at = data.rindex(b'right_finger_joint', 0, _summary_start(bytes(data)))   # the last message
    bad[at - 4:at] = (10**6).to_bytes(4, 'little')
    broken = tmp_path / 'broken.mcap'
    broken.write_bytes(_with_chunk_crcs(bytes(bad)))
    out = tmp_path / 'out.mcap'
    out.write_bytes(b'an earlier result')
    status, stdout, err = _run(capsys, 'process', broken, out)
    assert status == 1 and err.count('\n') == 0
    assert f'{broken}: message on /joint_states at log time' in err
    assert 'malformed sensor_msgs/msg/JointState: string of 1000000 bytes' in err
    assert out.read_bytes() == b'an earlier result'          # not clobbered by a partial
    partial = tmp_path / 'out.partial.mcap'
    assert f'wrote {partial}' in stdout
    with BagReader(partial) as reader:
        assert sum(1 for m in reader.messages({'/potential_energy'})) == 49
    assert sorted(p.name for p in tmp_path.iterdir()) == ['broken.mcap', 'in.mcap', 'out.mcap',
                                                          'out.partial.mcap']   # no temporary
    # bad input that yields nothing: no partial either
    status, _, err = _run(capsys, 'process', BUNDLED, tmp_path / 'none.mcap', '--topic', '/nope')
    assert status == 1 and 'no messages on /nope' in err
    assert not list(tmp_path.glob('none*')) and not list(tmp_path.glob('.none*'))
    assert main(['process', str(bag), str(out)]) == 0 and out.read_bytes()[:8] == b'\x89MCAP0\r\n'


# ---- item 5: `ros2 bag record` directories -------------------------------------------------

def _rosbag2_directory(directory, source, splits=3, with_metadata=True):
    """
    Split ``source``'s messages into ``splits`` files as ``ros2 bag record -s mcap`` lays them out.

    The layout: ``<dir>/<dir>_0.mcap`` ... and ``metadata.yaml`` (rosbag2_bagfile_information,
    v9).
    """
    import yaml

    directory.mkdir()
    with BagReader(source) as reader:
        messages = [(m.channel, m.log_time, m.publish_time, bytes(m.data))
                    for m in reader.messages()]
    size = -(-len(messages) // splits)
    files, names = [], []
    for k in range(splits):
        name = f'{directory.name}_{k}.mcap'
        with BagWriter(directory / name, chunk_size=1 << 14) as bag:
            for channel, log_time, publish_time, data in messages[k * size:(k + 1) * size]:
                if not bag.has_topic(channel.topic):
                    bag.add_topic(channel.topic, channel.type_name)
                bag.write(channel.topic, data, log_time, publish_time)
            files.append(yaml.safe_load(bag.serialized_metadata()))
        names.append(name)
    if with_metadata:
        info = files[0]
        info['relative_file_paths'] = names
        info['files'] = [f['files'][0] for f in files]
        info['message_count'] = len(messages)
        info['starting_time'] = files[0]['starting_time']
        info['duration'] = {'nanoseconds': messages[-1][1] - messages[0][1]}
        counts = {}
        for channel, *_ in messages:
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
        for entry in info['topics_with_message_count']:
            entry['message_count'] = counts[entry['topic_metadata']['name']]
        (directory / 'metadata.yaml').write_text(
            yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False))
    return directory


def _payloads(path, topics=None):
    with BagReader(path) as reader:
        return [(m.channel.topic, m.log_time, bytes(m.data)) for m in reader.messages(topics)]


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """
    Return the bundled swing as a rosbag2 directory, and process's outputs of it.

    The directory holds three files.
    """
    root = tmp_path_factory.mktemp('recorded')
    directory = _rosbag2_directory(root / 'rosbag2_2025_12_06-05_33_20', BUNDLED)
    outputs = root / 'outputs.mcap'
    process_bag(BUNDLED, outputs)
    return directory, outputs


def test_test_directory_is_what_rosbag2_readers_accept(recorded):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores

    directory, _ = recorded
    with AnyReader([directory], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert reader.message_count == 1191
        assert sum(1 for _ in reader.messages()) == 1191


def test_process_info_and_plot_take_a_rosbag2_directory(recorded, tmp_path, capsys):
    directory, outputs = recorded
    assert _payloads(directory) == _payloads(BUNDLED)       # three files, one bag, in order
    out = tmp_path / 'from_directory.mcap'
    status, stdout, err = _run(capsys, 'process', directory, out)
    assert status == 0, err
    assert 'read 1191 JointState messages' in stdout
    assert _payloads(out) == _payloads(outputs)             # the same outputs as the single file
    status, stdout, err = _run(capsys, 'info', directory)
    assert status == 0, err
    assert 'Count: 1191 ' in stdout and 'Messages:          1191' in stdout
    assert 'rosbag2 metadata:  yes' in stdout
    for k in range(3):
        assert f'{directory.name}_{k}.mcap' in stdout
    # an outputs bag recorded as a directory plots like the file
    outputs_dir = _rosbag2_directory(tmp_path / 'outputs_dir', outputs, splits=2)
    status, stdout, err = _run(capsys, 'plot', outputs_dir, '--out', tmp_path / 'png')
    assert status == 0, err
    assert (tmp_path / 'png' / 'fig10.png').stat().st_size > 10_000


def test_directory_without_metadata_is_read_in_split_order(tmp_path, capsys):
    source = _joint_bag(tmp_path / 'src.mcap', count=120)
    directory = _rosbag2_directory(tmp_path / 'killed', source, splits=12, with_metadata=False)
    assert _payloads(directory) == _payloads(source)        # killed_2 before killed_10
    status, stdout, _ = _run(capsys, 'info', directory)
    assert status == 0 and 'Count: 120 ' in stdout and 'rosbag2 metadata:  yes' in stdout


def test_bad_directories_are_one_line_errors(tmp_path, capsys):
    empty = tmp_path / 'empty'
    empty.mkdir()
    status, _, err = _run(capsys, 'info', empty)
    assert status == 1 and err == f'softfinger: error: {empty}: a directory with neither ' \
                                  f'metadata.yaml nor *.mcap files'
    source = _joint_bag(tmp_path / 'src.mcap')
    directory = _rosbag2_directory(tmp_path / 'lost', source, splits=2)
    (directory / 'lost_1.mcap').unlink()
    status, _, err = _run(capsys, 'process', directory, tmp_path / 'out.mcap')
    assert status == 1 and err == (f"softfinger: error: {directory / 'metadata.yaml'}: lists "
                                   f'lost_1.mcap, which is missing')
    sqlite = tmp_path / 'sqlite'
    sqlite.mkdir()
    (sqlite / 'metadata.yaml').write_text('rosbag2_bagfile_information:\n  storage_identifier: '
                                          'sqlite3\n  relative_file_paths: [sqlite_0.db3]\n')
    status, _, err = _run(capsys, 'info', sqlite)
    assert status == 1 and "storage 'sqlite3', not mcap" in err


# ---- item 4: recordings of namespaced set-ups --------------------------------------------------

def _namespaced(path, outputs, namespaces):
    """
    Write ``outputs`` to ``path`` as recorded from solver nodes in ``namespaces``.

    The nodes run as with ``__ns:=/gripper``: their relative topics under each namespace,
    /diagnostics global, /joint_states remapped global.
    """
    with BagReader(outputs) as reader, BagWriter(path) as writer:
        for msg in reader.messages():
            for namespace in namespaces:
                topic = msg.channel.topic
                if topic != '/diagnostics':
                    topic = namespace + topic
                elif namespace != namespaces[0]:
                    continue
                if not writer.has_topic(topic):
                    writer.add_topic(topic, msg.channel.type_name)
                writer.write(topic, bytes(msg.data), msg.log_time)
        return path


def test_plot_and_info_find_the_solver_topics_in_a_namespace(recorded, tmp_path, capsys):
    import numpy as np
    from softfinger_ros.tools.plot import read_series

    _, outputs = recorded
    gripper = _namespaced(tmp_path / 'gripper.mcap', outputs, ['/gripper'])
    root, namespaced = read_series(outputs), read_series(gripper)
    for name in ('theta_obj', 'd_r', 'd_l', 'U', 'I_f'):
        assert len(root[name][0]) > 10, name
        np.testing.assert_array_equal(namespaced[name][0], root[name][0])
        np.testing.assert_array_equal(namespaced[name][1], root[name][1])
    status, stdout, err = _run(capsys, 'plot', gripper, '--out', tmp_path / 'png')
    assert status == 0, err
    assert (tmp_path / 'png' / 'fig10.png').stat().st_size > 10_000
    status, stdout, _ = _run(capsys, 'info', gripper)
    assert status == 0 and 'Solver topics in:  /gripper/\n' in stdout
    status, stdout, _ = _run(capsys, 'info', outputs)
    assert status == 0 and 'Solver topics in:  /\n' in stdout


def test_two_grippers_need_a_namespace(recorded, tmp_path, capsys):
    import numpy as np
    from softfinger_ros.io.bag_topics import solver_topics
    from softfinger_ros.tools.plot import read_series

    _, outputs = recorded
    both = _namespaced(tmp_path / 'two.mcap', outputs, ['/left_hand', '/right_hand'])
    status, _, err = _run(capsys, 'plot', both, '--out', tmp_path)
    assert status == 1 and err == (f'softfinger: error: {both}: solver topics in several '
                                   f'namespaces (/left_hand/, /right_hand/): choose one with '
                                   f'--namespace')
    status, _, err = _run(capsys, 'plot', both, '--out', tmp_path / 'png', '--namespace',
                          'right_hand')
    assert status == 0, err
    np.testing.assert_array_equal(read_series(both, '/left_hand/')['d_r'][1],
                                  read_series(outputs)['d_r'][1])
    with BagReader(both) as reader:
        prefix, topics = solver_topics(reader.all_channels(), '/right_hand')
    assert prefix == '/right_hand/' and topics == {
        'object_pose': '/right_hand/object_pose',
        'fingertip_displacements': '/right_hand/fingertip_displacements',
        'potential_energy': '/right_hand/potential_energy',
        'solver_status': '/right_hand/solver_status', 'diagnostics': '/diagnostics'}
    status, _, err = _run(capsys, 'plot', both, '--out', tmp_path, '--namespace', '/nobody')
    assert status == 1 and 'no /nobody/potential_energy: not an outputs bag' in err
    status, stdout, _ = _run(capsys, 'info', both)
    assert 'Solver topics in:  /left_hand/, /right_hand/\n' in stdout


def test_a_camera_object_pose_is_no_solver_namespace(recorded, tmp_path, capsys):
    """The solver is known by its set of topics, not by any object_pose (issue 28)."""
    _, outputs = recorded
    gripper = _namespaced(tmp_path / 'gripper.mcap', outputs, ['/gripper'])
    both = tmp_path / 'camera.mcap'
    with BagReader(gripper) as reader, BagWriter(both) as writer:
        for msg in reader.messages():
            for topic in ([msg.channel.topic, '/camera/object_pose']
                          if msg.channel.topic == '/gripper/object_pose' else [msg.channel.topic]):
                if not writer.has_topic(topic):
                    writer.add_topic(topic, msg.channel.type_name)
                writer.write(topic, bytes(msg.data), msg.log_time)
    status, stdout, _ = _run(capsys, 'info', both)
    assert status == 0 and 'Solver topics in:  /gripper/\n' in stdout
    assert '/camera/object_pose' in stdout
    status, stdout, err = _run(capsys, 'plot', both, '--out', tmp_path / 'png')
    assert status == 0, err
    assert (tmp_path / 'png' / 'timeseries.png').stat().st_size > 10_000
