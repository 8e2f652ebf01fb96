# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Bags written by the package, read back by rosbags and mcap; process vs the core; bad inputs."""
import io
import math
from pathlib import Path
import subprocess
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores
from softfinger_ros.contract import QosSpec
from softfinger_ros.core.gripper import GraspStatus, QuasiStaticSolver
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.core.swing import swing_sequence
from softfinger_ros.io import cdr, msg_schemas
from softfinger_ros.io.bag_reader import BagReader, BagTruncated
from softfinger_ros.io.bag_writer import BagWriter
from softfinger_ros.io.qos_yaml import dump_profiles, parse_profiles
from softfinger_ros.tools.cli import main
from softfinger_ros.tools.make_bag import DEFAULT_START_NS, make_swing_bag
from softfinger_ros.tools.process import process_bag
import yaml


ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ROOT / 'bags' / 'swing_sequence.mcap'
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
JOINTS = ('right_finger_joint', 'left_finger_joint')


def rosbags_messages(path):
    """(topic, log time, message) of every message, read by rosbags."""
    with AnyReader([Path(path)], default_typestore=TYPESTORE) as reader:
        return [(c.topic, t, reader.deserialize(raw, c.msgtype))
                for c, t, raw in reader.messages()]


def mcap_decoded(path):
    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header, summary = reader.get_header(), reader.get_summary()
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        messages = [(ch.topic, sch.name, msg.log_time, msg.publish_time, dec)
                    for sch, ch, msg, dec in reader.iter_decoded_messages()]
    return header, summary, metadata, messages


def test_bundled_bag_is_the_output_of_make_bag(tmp_path):
    assert main(['make-bag', str(tmp_path / 'swing_sequence.mcap')]) == 0
    assert (tmp_path / 'swing_sequence.mcap').read_bytes() == BUNDLED.read_bytes()


def test_make_bag_is_reproducible_and_takes_rate_and_swings(tmp_path):
    (tmp_path / 'a').mkdir(), (tmp_path / 'b').mkdir()
    # the name is in the metadata
    a, b = tmp_path / 'a' / 'swing.mcap', tmp_path / 'b' / 'swing.mcap'
    assert make_swing_bag(a, rate_hz=50, swings=1) == make_swing_bag(b, rate_hz=50, swings=1)
    assert a.read_bytes() == b.read_bytes()
    assert len(rosbags_messages(a)) == len(swing_sequence(rate_hz=50, swings=1))


def test_bundled_bag_read_by_rosbags_has_the_swing_sequence():
    seq = swing_sequence(rate_hz=100, swings=3)
    messages = rosbags_messages(BUNDLED)
    assert len(messages) == len(seq) > 1000
    for i, (topic, log_time, msg) in enumerate(messages):
        stamp = DEFAULT_START_NS + round(seq.t[i] * 1e9)
        assert topic == '/joint_states' and log_time == stamp
        assert msg.__msgtype__ == msg_schemas.JOINT_STATE
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == stamp
        assert list(msg.name) == list(JOINTS)
        assert list(msg.position) == [seq.theta_r[i], seq.theta_l[i]]


def test_bundled_bag_read_by_mcap_has_rosbag2s_records():
    header, summary, metadata, messages = mcap_decoded(BUNDLED)
    assert header.profile == 'ros2'
    [schema] = summary.schemas.values()
    assert (schema.name, schema.encoding) == (msg_schemas.JOINT_STATE, 'ros2msg')
    assert schema.data.decode() == msg_schemas.definition(msg_schemas.JOINT_STATE)
    [channel] = summary.channels.values()
    assert (channel.topic, channel.message_encoding) == ('/joint_states', 'cdr')
    assert parse_profiles(channel.metadata['offered_qos_profiles']) == [QosSpec()]
    assert channel.metadata['topic_type_hash'] == msg_schemas.TYPE_HASHES[msg_schemas.JOINT_STATE]
    assert summary.statistics.message_count == len(messages)
    assert all(log == pub for _, _, log, pub, _ in messages)
    assert messages[5][4].position[0] == pytest.approx(messages[5][4].position[1])
    meta = yaml.safe_load(metadata['rosbag2']['serialized_metadata'])
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    assert meta['ros_distro'] == 'jazzy' and meta['relative_file_paths'] == ['swing_sequence.mcap']
    assert meta['message_count'] == len(messages)
    assert meta['starting_time']['nanoseconds_since_epoch'] == messages[0][2]
    assert meta['duration']['nanoseconds'] == messages[-1][2] - messages[0][2]
    [topic] = meta['topics_with_message_count']
    assert topic['message_count'] == len(messages)
    assert topic['topic_metadata']['offered_qos_profiles'] == yaml.safe_load(
        channel.metadata['offered_qos_profiles'])
    assert meta['files'][0]['message_count'] == len(messages)


def test_qos_yaml_round_trip_and_jazzy_layout():
    profile = QosSpec(history='keep_last', depth=7, reliability='best_effort',
                      durability='transient_local', deadline=(1, 5))
    text = dump_profiles([profile, QosSpec()])
    assert text.splitlines()[:5] == ['- history: keep_last', '  depth: 7',
                                     '  reliability: best_effort', '  durability: transient_local',
                                     '  deadline:']
    assert parse_profiles(text) == [profile, QosSpec()]
    # metadata version <= 8 stored rmw enum values
    old = [{'history': 1, 'depth': 3, 'reliability': 2, 'durability': 1, 'liveliness': 1,
            'deadline': {'sec': 0, 'nsec': 0}}]
    assert parse_profiles(old)[0].reliability == 'best_effort'


def test_process_of_the_bundled_bag_matches_the_core_solver(tmp_path):
    out = tmp_path / 'outputs.mcap'
    summary = process_bag(BUNDLED, out)
    seq = swing_sequence(rate_hz=100, swings=3)
    solver = QuasiStaticSolver(paper_gripper())
    states = [solver.solve(r, l) for r, l in zip(seq.theta_r.tolist(), seq.theta_l.tolist())]
    stamps = [DEFAULT_START_NS + round(t * 1e9) for t in seq.t]
    by_topic = {}
    for topic, log_time, msg in rosbags_messages(out):
        stamp = msg.header.stamp.sec * 10**9 + \
            msg.header.stamp.nanosec if hasattr(msg, 'header') else log_time
        assert stamp == log_time
        by_topic.setdefault(topic, []).append((stamp, msg))
    ok = [(s, st) for s, st in zip(stamps, states) if st.status is GraspStatus.OK]
    assert len(ok) > 1000 and summary.solved == len(seq)
    poses = by_topic['/object_pose']
    assert [s for s, _ in poses] == [s for s, _ in ok]
    for (_, msg), (_, st) in zip(poses, ok):
        assert msg.header.frame_id == 'gripper_base'
        assert (msg.pose.position.x, msg.pose.position.y) == (st.x, st.y)
        assert 2 * math.atan2(msg.pose.orientation.z,
                              msg.pose.orientation.w) == pytest.approx(st.theta_obj, abs=1e-15)
    shown = [(s, st) for s, st in zip(stamps, states)
             if st.status in (GraspStatus.OK, GraspStatus.NO_CONTACT)]
    disp = by_topic['/fingertip_displacements']
    energy = by_topic['/potential_energy']
    assert [s for s, _ in disp] == [s for s, _ in shown] == [s for s, _ in energy]
    for (_, d), (_, e), (_, st) in zip(disp, energy, shown):
        assert list(d.name) == ['right_fingertip', 'left_fingertip']
        assert list(d.position) == [st.d_r, st.d_l]
        assert e.data == st.energy
        if st.status is GraspStatus.OK:
            assert list(d.effort) == [st.force_r, st.force_l]
    assert max(e.data for _, e in energy) > 0
    # deterministic
    (tmp_path / 'again').mkdir()
    process_bag(BUNDLED, tmp_path / 'again' / out.name)
    assert (tmp_path / 'again' / out.name).read_bytes() == out.read_bytes()


def test_process_output_read_by_mcap_has_types_and_metadata(tmp_path):
    out = tmp_path / 'outputs.mcap'
    process_bag(BUNDLED, out)
    _, summary, metadata, messages = mcap_decoded(out)
    types = {ch.topic: summary.schemas[ch.schema_id].name for ch in summary.channels.values()}
    assert types == {'/object_pose': msg_schemas.POSE_STAMPED,
                     '/fingertip_displacements': msg_schemas.JOINT_STATE,
                     '/potential_energy': msg_schemas.FLOAT64,
                     '/predicted_effort': msg_schemas.JOINT_STATE,
                     '/solver_status': msg_schemas.DIAGNOSTIC_ARRAY,
                     '/diagnostics': msg_schemas.DIAGNOSTIC_ARRAY,
                     '/grasp_markers': msg_schemas.MARKER_ARRAY,
                     '/grasp_state': msg_schemas.GRASP_STATE}
    meta = yaml.safe_load(metadata['rosbag2']['serialized_metadata'])
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    assert counts == {t: sum(1 for m in messages if m[0] == t) for t in types}


def test_process_diagnostics_report_the_solver_state_at_their_stamp(tmp_path):
    out = tmp_path / 'outputs.mcap'
    process_bag(BUNDLED, out, params_file=ROOT / 'config' / 'softfinger.yaml')
    seq = swing_sequence(rate_hz=100, swings=3)
    solver = QuasiStaticSolver(paper_gripper())
    energy_at = {DEFAULT_START_NS + round(t * 1e9): solver.solve(r, l).energy
                 for t, r, l in zip(seq.t, seq.theta_r.tolist(), seq.theta_l.tolist())}
    diagnostics = [(t, m) for topic, t, m in rosbags_messages(out) if topic == '/diagnostics']
    # diagnostics_rate 1 Hz of bag time over 11.9 s
    assert len(diagnostics) == 12
    assert [t for t, _ in diagnostics] == [DEFAULT_START_NS + k * 10**9 for k in range(12)]
    levels = []
    for t, msg in diagnostics:
        by_name = {s.name: s for s in msg.status}
        assert list(by_name) == ['stability_node: energy well', 'stability_node: solver',
                                 'stability_node: contact stiffness', 'stability_node: slip/roll',
                                 'stability_node: manipulability',
                                 'stability_node: generable wrench',
                                 'stability_node: model residual']     # the node's order
        well = by_name['stability_node: energy well']
        assert {s.hardware_id for s in msg.status} == {'softfinger_gripper'}
        assert not any('time [ms]' in kv.key for s in msg.status for kv in s.values)
        values = {kv.key: kv.value for kv in well.values}
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        assert stamp == t and float(values['energy [J]']) == energy_at[stamp]
        assert 'evaluation time [ms]' not in values      # wall clock: left out offline
        assert values['report age [s]'] == '0.0'          # evaluated at every publication
        levels.append((well.level, values['grasp status']))
    # no contact at t = 0 (an open gripper is OK, not a warning), then stable
    assert levels[0] == (0, 'no_contact') and set(levels[1:]) == {(0, 'ok')}


def test_console_script_runs(tmp_path):
    result = subprocess.run(
        [str(Path(sys.executable).parent / 'softfinger'), 'info', str(BUNDLED)],
        capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert '/joint_states' in result.stdout and 'sensor_msgs/msg/JointState' in result.stdout
    assert 'Count: 1191' in result.stdout


# ---- bad input -------------------------------------------------------------------------------

def _joint_bag(path, messages, type_name=msg_schemas.JOINT_STATE, chunk_size=1 << 20,
               compression='zstd', definition=None):
    """Messages: (log_time, names, positions)."""
    with BagWriter(path, compression=compression, chunk_size=chunk_size) as bag:
        bag.add_topic('/joint_states', type_name, definition=definition)
        for t, names, pos in messages:
            header = cdr.Header(cdr.Time(*divmod(t, 10**9)), '')
            bag.write('/joint_states',
                      cdr.encode_joint_state(cdr.JointState(header, names, pos, (), ())), t)


def _run(capsys, *args):
    status = main([str(a) for a in args])
    captured = capsys.readouterr()
    return status, captured.err.strip()


def test_unwritable_output_is_file_colon_reason(tmp_path, capsys):
    out = tmp_path / 'no_such_dir' / 'out.mcap'
    status, err = _run(capsys, 'process', BUNDLED, out)
    assert status == 1 and err == f'softfinger: error: {out}: No such file or directory'


def test_not_mcap(tmp_path, capsys):
    bad = tmp_path / 'notes.mcap'
    bad.write_text('this is not a bag\n')
    status, err = _run(capsys, 'process', bad, tmp_path / 'out.mcap')
    assert status == 1 and err.count('\n') == 0
    assert str(bad) in err and 'not an MCAP file' in err


@pytest.mark.parametrize('compression', ['none', 'zstd'])
def test_truncated_mid_chunk_processes_everything_before_the_damage(tmp_path, capsys, compression):
    full = tmp_path / 'full.mcap'
    seq = swing_sequence(rate_hz=100, swings=1)
    _joint_bag(full, [(10**9 + i * 10**7, JOINTS, (r, l)) for i, (r, l) in
                      enumerate(zip(seq.theta_r.tolist(), seq.theta_l.tolist()))],
               chunk_size=8192, compression=compression)
    with open(full, 'rb') as f:
        chunks = sorted(make_reader(f).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)
    assert len(chunks) >= 3
    third = chunks[2]
    cut = third.chunk_start_offset + third.chunk_length // 2
    cut_bag = tmp_path / 'cut.mcap'
    cut_bag.write_bytes(full.read_bytes()[:cut])
    status, err = _run(capsys, 'process', cut_bag, tmp_path / 'out.mcap')
    assert status == 1 and err.count('\n') == 0
    assert str(cut_bag) in err and 'truncated' in err and 'chunk' in err
    assert not (tmp_path / 'out.mcap').exists()         # a failed run writes no OUT ...
    energies = [m for m in rosbags_messages(tmp_path / 'out.partial.mcap')    # ... but keeps this
                if m[0] == '/potential_energy']
    with open(full, 'rb') as f:
        before = sum(1 for _, _, msg in make_reader(f).iter_messages()
                     if msg.log_time <= chunks[1].message_end_time)
    assert before <= len(energies) < len(seq)
    if compression == 'none':   # the complete records at the start of the cut chunk too
        assert len(energies) > before
    # each one, in order, is the minimum over theta_obj of the reduced energy (docs/model.md)
    # U* = pi E D^3 / (3 (cos phi_r + cos phi_l)^2), found here by scipy, not by the solver
    from scipy import optimize

    gripper = paper_gripper()
    tip, length, spacing = gripper.fingertip, gripper.finger_length, gripper.finger_spacing
    span = 2 * tip.radius + gripper.object_width

    def reduced(theta, right, left):
        dx = spacing - length * math.sin(right) - length * math.sin(left)
        dy = length * math.cos(right) - length * math.cos(left)
        depth = max(span - dx * math.cos(theta) - dy * math.sin(theta), 0.0)
        return (math.pi * tip.young_modulus * depth ** 3
                / (3 * (math.cos(theta - right) + math.cos(theta + left)) ** 2))
    expect = []
    for right, left in zip(seq.theta_r.tolist()[:len(energies)],
                           seq.theta_l.tolist()[:len(energies)]):
        gap = math.hypot(spacing - length * (math.sin(right) + math.sin(left)),
                         length * (math.cos(right) - math.cos(left)))
        expect.append(0.0 if span <= gap else optimize.minimize_scalar(     # open: no contact
            reduced, bounds=(-0.5, 0.5), args=(right, left), method='bounded',
            options={'xatol': 1e-12}).fun)
    assert sum(e > 0 for e in expect) > 10
    assert [m[2].data for m in energies] == pytest.approx(expect, rel=1e-9, abs=1e-15)


@pytest.mark.parametrize('compression', ['zstd', 'lz4'])
def test_cut_compressed_chunk_yields_its_complete_blocks(tmp_path, compression):
    """
    A 1 MiB chunk is several zstd (128 KiB) or lz4 (64 KiB) blocks.

    Those before the cut are read.
    """
    full = tmp_path / 'full.mcap'
    make_swing_bag(full, rate_hz=1000, swings=3, compression=compression)
    with open(full, 'rb') as f:
        reader = make_reader(f)
        chunks = sorted(reader.get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
        times = [msg.log_time for _, _, msg in reader.iter_messages()]
    assert len(chunks) >= 2 and chunks[0].uncompressed_size > 4 * 128 * 1024
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(full.read_bytes()[
                    :chunks[0].chunk_start_offset + chunks[0].chunk_length * 3 // 4])
    got = []
    with BagReader(cut) as reader, pytest.raises(BagTruncated, match='inside a chunk'):
        for msg in reader.messages():
            got.append(msg.log_time)
    assert 0 < len(got) and got == times[:len(got)]
    assert times[len(got) - 1] < chunks[0].message_end_time       # only part of the cut chunk


def test_unknown_schema(tmp_path, capsys):
    bag = tmp_path / 'weird.mcap'
    _joint_bag(bag, [(1, JOINTS, (0.1, 0.1))], type_name='my_msgs/msg/FingerAngles',
               definition='float64 right\nfloat64 left\n')
    status, err = _run(capsys, 'process', bag, tmp_path / 'out.mcap')
    assert status == 1 and str(bag) in err and "unknown schema 'my_msgs/msg/FingerAngles'" in err


def test_joint_state_with_a_different_definition_is_an_unknown_schema(tmp_path, capsys):
    bag = tmp_path / 'other.mcap'
    _joint_bag(bag, [(1, JOINTS, (0.1, 0.1))], definition='float64[] position\n')
    status, err = _run(capsys, 'process', bag, tmp_path / 'out.mcap')
    assert status == 1 and str(bag) in err and 'unknown schema' in err


def test_no_finger_joints(tmp_path, capsys):
    bag = tmp_path / 'arm.mcap'
    _joint_bag(bag, [(i, ('shoulder', 'elbow'), (0.1, 0.2)) for i in range(1, 5)])
    status, err = _run(capsys, 'process', bag, tmp_path / 'out.mcap')
    assert status == 1 and str(bag) in err and 'no finger joints' in err


def test_out_of_order_messages(tmp_path, capsys):
    bag = tmp_path / 'shuffled.mcap'
    times = [10, 20, 30, 25, 40]
    _joint_bag(bag, [(t * 10**6, JOINTS, (0.1, 0.1)) for t in times])
    status, err = _run(capsys, 'process', bag, tmp_path / 'out.mcap')
    assert status == 1 and err.count('\n') == 0 and str(bag) in err and 'out of order' in err
    assert 'at log time 25000000 ns comes after /joint_states at 30000000 ns' in err
    # the messages before it are processed, into a complete bag beside OUT, not OUT
    assert not (tmp_path / 'out.mcap').exists()
    energies = [t for topic, t, _ in rosbags_messages(tmp_path / 'out.partial.mcap')
                if topic == '/potential_energy']
    assert energies == [t * 10**6 for t in times[:3]]


def test_corrupted_chunk_is_reported_and_the_chunks_before_it_processed(tmp_path, capsys):
    full = tmp_path / 'full.mcap'
    seq = swing_sequence(rate_hz=100, swings=1)
    _joint_bag(full, [(10**9 + i * 10**7, JOINTS, (r, l)) for i, (r, l) in
                      enumerate(zip(seq.theta_r.tolist(), seq.theta_l.tolist()))],
               chunk_size=8192, compression='none')
    with open(full, 'rb') as f:
        chunks = sorted(make_reader(f).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)
    data = bytearray(full.read_bytes())
    second = chunks[1]
    data[second.chunk_start_offset + second.chunk_length // 2] ^= 0xFF    # one byte of a position
    bad = tmp_path / 'corrupted.mcap'
    bad.write_bytes(bytes(data))
    status, err = _run(capsys, 'process', bad, tmp_path / 'out.mcap')
    assert status == 1 and err.count('\n') == 0
    assert err == (f'softfinger: error: {bad}: chunk at byte {second.chunk_start_offset} is '
                   f'corrupted (size or CRC mismatch)')
    assert not (tmp_path / 'out.mcap').exists()
    energies = [t for topic, t, _ in rosbags_messages(tmp_path / 'out.partial.mcap')
                if topic == '/potential_energy']
    assert energies and energies[-1] == chunks[0].message_end_time


def test_malformed_message_names_the_file_and_keeps_what_precedes_it(tmp_path, capsys):
    bag, out = tmp_path / 'garbled.mcap', tmp_path / 'out.mcap'
    with BagWriter(bag) as writer:
        writer.add_topic('/joint_states', msg_schemas.JOINT_STATE)
        for i in range(3):
            header = cdr.Header(cdr.Time(1, i), '')
            writer.write('/joint_states', cdr.encode_joint_state(
                cdr.JointState(header, JOINTS, (0.1, 0.1), (), ())), 10 + i)
        writer.write('/joint_states', b'\x00\x01\x00\x00\x01\x02', 20)
    status, err = _run(capsys, 'process', bag, out)
    assert status == 1 and err.count('\n') == 0
    assert str(bag) in err and 'malformed sensor_msgs/msg/JointState' in err and '20 ns' in err
    assert not out.exists()
    partial = tmp_path / 'out.partial.mcap'
    assert sum(1 for m in rosbags_messages(partial) if m[0] == '/potential_energy') == 3


@pytest.mark.parametrize('text, what', [('solver_node:\n  ros__parameters:\n    right_sign: 3\n',
                                         'right_sign must be in -1..1 in steps of 2'),
                                        ('solver_node: [\n', 'not a ROS 2 params file'),
                                        ('- 1\n', 'not a ROS 2 params file')])
def test_bad_params_file_names_the_file(tmp_path, capsys, text, what):
    params = tmp_path / 'params.yaml'
    params.write_text(text)
    status, err = _run(capsys, 'process', BUNDLED, tmp_path / 'out.mcap', '--params-file', params)
    assert status == 1 and err.count('\n') == 0
    assert err.startswith(f'softfinger: error: {params}: ') and what in err


def test_reader_salvages_and_reports_a_file_cut_after_the_data(tmp_path):
    full = tmp_path / 'full.mcap'
    _joint_bag(full, [(i, JOINTS, (0.1, 0.1)) for i in range(1, 11)])
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(full.read_bytes()[:-30])
    with BagReader(cut) as reader:
        got = []
        with pytest.raises(BagTruncated, match='truncated') as error:
            for msg in reader.messages():
                got.append(msg.log_time)
    assert got == list(range(1, 11))
    assert str(error.value).startswith(f'{cut}: ')


def _write_mcap(writer_class, compression, chunk_size):
    """Write one call sequence with ``writer_class``'s public methods; return the bytes."""
    from mcap.writer import CompressionType, Writer

    buf = io.BytesIO()
    if writer_class is Writer:
        w = Writer(buf, chunk_size=chunk_size, compression={
            'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
            'none': CompressionType.NONE}[compression])
        w.start(profile='ros2', library='test')
    else:
        w = writer_class(buf, chunk_size=chunk_size, compression=compression, profile='ros2',
                         library='test')
    schema = w.register_schema('a/msg/B', 'ros2msg', b'float64 x\n')
    channels = [w.register_channel(f'/t{i}', 'cdr', schema, {'k': 'v', 'q': 'w' * i})
                for i in range(3)]
    for i in range(500):    # several chunks, interleaved channels, a log time going back
        t = 1000 + i * 7 - (50 if i == 300 else 0)
        w.add_message(channels[i % 3], t, bytes([i % 256]) * (i % 40), t + 1, sequence=i)
        if i == 120:
            w.flush()
        if i == 200:        # a channel and a schema registered between messages
            other = w.register_schema('c/msg/D', 'ros2msg', b'int32 y\n')
            channels.append(w.register_channel('/late', 'cdr', other, {}))
        if i == 250:
            w.add_metadata('halfway', {'a': 'b'})
    w.register_channel('/never', 'cdr', schema, {})     # after the last message
    w.add_metadata('rosbag2', {'serialized_metadata': 'version: 9'})
    w.finish()
    return buf.getvalue()


@pytest.mark.parametrize('compression', ['none', 'zstd', 'lz4'])
@pytest.mark.parametrize('chunk_size', [700, 1 << 20])
def test_own_chunk_writer_writes_what_mcaps_public_writer_writes(compression, chunk_size):
    from mcap.writer import Writer
    from softfinger_ros.io.bag_writer import McapWriter

    ours = _write_mcap(McapWriter, compression, chunk_size)
    assert ours == _write_mcap(Writer, compression, chunk_size)
    reader = make_reader(io.BytesIO(ours))      # and mcap's reader takes it, summary and all
    summary = reader.get_summary()
    assert summary.statistics.message_count == 500
    assert summary.statistics.chunk_count > (10 if chunk_size == 700 else 1)
    assert len(list(reader.iter_messages())) == 500


def test_info_of_a_cut_bag_reports_what_it_read_and_fails(tmp_path, capsys):
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(BUNDLED.read_bytes()[:20_000])
    status = main(['info', str(cut)])
    captured = capsys.readouterr()
    assert status == 1 and str(cut) in captured.err and 'truncated' in captured.err
    assert '/joint_states' in captured.out


def test_reading_writing_and_processing_never_import_rclpy():
    code = ('import sys\n'
            'import softfinger_ros.tools.process, softfinger_ros.tools.info, '
            'softfinger_ros.tools.plot\n'
            'import softfinger_ros.tools.make_bag, softfinger_ros.tools.cli\n'
            "assert 'rclpy' not in sys.modules, sorted(m for m in sys.modules if 'rclpy' in m)\n")
    subprocess.run([sys.executable, '-c', code], check=True, timeout=60)


def test_process_streams_in_bounded_memory(tmp_path):
    """
    The peak does not grow with the bag beyond what is in flight by design.

    In flight: the chunk being written and the ``PENDING_CHUNKS`` handed to the writing thread
    (1 MiB each), and up to twice ``MAX_HELD`` behind the worker. How much of it is alive at the
    peak depends on how far those threads lag (a loaded machine: 3.2 MiB more for 24k messages
    than for 4k), so the long bag is long enough that keeping 120 bytes per message would show.
    """
    import tracemalloc
    from softfinger_ros.io.bag_writer import PENDING_CHUNKS
    from softfinger_ros.tools.output_worker import MAX_HELD

    in_flight = (PENDING_CHUNKS + 1) * 2**20 + 2 * MAX_HELD
    peaks = []
    for swings in (1, 12):      # ~4k and ~48k messages at 1 kHz
        bag = tmp_path / f'swing_{swings}.mcap'
        make_swing_bag(bag, rate_hz=1000, swings=swings)
        tracemalloc.start()
        process_bag(bag, tmp_path / f'out_{swings}.mcap')
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
    print(f'peaks {peaks[0] / 2**20:.1f} and {peaks[1] / 2**20:.1f} MiB')
    assert (tmp_path / 'out_12.mcap').stat().st_size > 2 * in_flight      # more than is held
    assert peaks[1] < peaks[0] + in_flight and peaks[1] < 16 * 2**20


def test_params_file_sections_match_nodes_as_ros_does(tmp_path):
    """
    ``process`` reads a params file's sections the way rcl matches them to the nodes.

    The nodes are /solver_node and /stability_node; the rules: wildcards, plain names in the
    root namespace, later sections win.
    """
    from softfinger_ros.logic.params_file import section_matches
    from softfinger_ros.tools.process import load_parameters

    assert section_matches(
        '/**', '/solver_node') and section_matches('solver_node', '/solver_node')
    assert section_matches('/**/solver_node', '/solver_node')
    assert section_matches('/*/solver_node', '/gripper/solver_node')
    assert not section_matches('/gripper/solver_node', '/solver_node')
    assert not section_matches('/**/stability_node', '/solver_node')
    path = tmp_path / 'p.yaml'
    path.write_text('/**:\n  ros__parameters:\n    frame_id: a\n    diagnostics_rate: 2.0\n'
                    '/**/solver_node:\n  ros__parameters:\n    frame_id: b\n'
                    '/gripper/stability_node:\n  ros__parameters:\n    diagnostics_rate: 9.0\n'
                    'stability_node:\n  ros__parameters:\n    stale_timeout: 7.0\n')
    solver, stability = load_parameters(path)
    assert solver['frame_id'] == 'b'
    assert stability['diagnostics_rate'] == 2.0 and stability['stale_timeout'] == 7.0
    shipped = (ROOT / 'config' / 'softfinger.yaml').read_text()
    edited = shipped.replace('frame_id: gripper_base', 'frame_id: left_hand_base')
    path.write_text(edited.replace('diagnostics_rate: 1.0', 'diagnostics_rate: 4.0'))
    solver, stability = load_parameters(path)
    assert solver['frame_id'] == 'left_hand_base' and stability['diagnostics_rate'] == 4.0
