# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``softfinger process`` solves and writes runs of inputs at once: the bytes of one at a time.

Each piece of the run path against the per-message code it stands for: ``cdr.pack_rows`` against
``struct.pack``, ``cdr.decode_joint_state_block`` against ``decode_joint_state``,
``McapWriter.add_rows`` against ``add_message`` (chunk ends included),
``converged_joint_torques`` against ``joint_torques``, ``SolverPipeline.handle_run`` against
``handle``; and the whole command against itself with runs off (``RUN_INPUTS`` 0), on bags that
change case every few milliseconds, go backwards, change shape and hold every input case.
"""
import io
import math

import numpy as np
import pytest
from softfinger_ros.core.gripper import QuasiStaticSolver
from softfinger_ros.core.joint_statics import converged_joint_torques, joint_torques
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.io import cdr, msg_schemas
from softfinger_ros.io.bag_writer import BagWriter, LIBRARY, McapWriter, MessageRows
from softfinger_ros.logic.solver_pipeline import InputCase, SolverPipeline
from softfinger_ros.tools import process


R = math.radians
JOINTS = ('right_finger_joint', 'left_finger_joint')
BASE = 1_765_000_000 * 10**9


def _joint_state(stamp_ns, positions, names=JOINTS, frame_id=''):
    return cdr.joint_state_bytes(*divmod(stamp_ns, 10**9), frame_id, tuple(names),
                                 tuple(float(p) for p in positions))


@pytest.mark.parametrize('layout, args', [
    (cdr.pose_stamped_layout('gripper_base')[0],
     [cdr.ENCAPSULATION, 'sec', 'nanosec', cdr.pose_stamped_layout('gripper_base')[1]]
     + ['f'] * 7),
    (cdr.grasp_state_layout('x')[0],
     [cdr.ENCAPSULATION, 'sec', 'nanosec', cdr.grasp_state_layout('x')[1]] + ['f'] * 18 + [3]),
    (cdr.FLOAT64_LAYOUT, [cdr.ENCAPSULATION, 'f']),
])
def test_pack_rows_holds_what_struct_packs(layout, args):
    rng = np.random.default_rng(7)
    count = 50
    columns = {'sec': rng.integers(-2**31, 2**31, count), 'nanosec': rng.integers(0, 10**9, count)}
    values = [columns[a] if isinstance(a, str) and a in columns
              else rng.normal(size=count) * 10.0 ** rng.integers(-300, 300, count)
              if a == 'f' else a for a in args]
    rows = cdr.pack_rows(layout, count, *values)
    for i in range(count):
        expected = layout.pack(*(v[i] if isinstance(v, np.ndarray) else v for v in values))
        assert rows[i].tobytes() == expected


def test_joint_state_rows_are_joint_state_bytes():
    rng = np.random.default_rng(3)
    sec, nanosec = rng.integers(0, 2**31, 20), rng.integers(0, 10**9, 20)
    efforts = rng.normal(size=(2, 20))
    rows = cdr.joint_state_rows(sec, nanosec, 'odd_frame', ('a', 'bb', 'ccc')[:2],
                                (), (), tuple(efforts))
    from rclpy.serialization import deserialize_message
    from rosbags.typesys import get_typestore, Stores
    from sensor_msgs.msg import JointState

    store = get_typestore(Stores.ROS2_JAZZY)         # another CDR serializer: rosbags'
    types = store.types
    for i in range(20):
        row = rows[i].tobytes()
        msg = JointState(name=['a', 'bb'], effort=efforts[:, i].tolist())
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(sec[i]), int(nanosec[i])
        msg.header.frame_id = 'odd_frame'
        assert deserialize_message(row, JointState) == msg          # the rmw reads the message
        theirs = types['sensor_msgs/msg/JointState'](
            header=types['std_msgs/msg/Header'](stamp=types['builtin_interfaces/msg/Time'](
                sec=int(sec[i]), nanosec=int(nanosec[i])), frame_id='odd_frame'),
            name=['a', 'bb'], position=np.zeros(0), velocity=np.zeros(0),
            effort=np.ascontiguousarray(efforts[:, i]))
        assert row == bytes(store.serialize_cdr(theirs, 'sensor_msgs/msg/JointState'))


def test_a_block_decodes_as_each_message_and_ends_at_another_shape():
    messages = [_joint_state(BASE + i * 10**6, (0.01 * i, -0.02 * i, 7.0), JOINTS + ('wrist',))
                for i in range(30)]
    # CDR padding is not data: writers may leave anything there (the position count ends at
    # byte 88, the doubles start at 92, 8-aligned from byte 4)
    assert messages[3][84:92] == b'\x03\x00\x00\x00\x00\x00\x00\x00'
    messages[3] = messages[3][:88] + b'\xab\xcd\xef\x01' + messages[3][92:]
    messages[20] = _joint_state(BASE, (0.1, 0.2, 0.3), ('right_finger_joint', 'left', 'wrist'))
    cdr.decode_joint_state(messages[0])           # the shape is learned by the decoder
    block = cdr.decode_joint_state_block(messages)
    assert len(block.position) == 20
    for i, data in enumerate(messages[:20]):
        msg = cdr.decode_joint_state(data)
        assert (block.sec[i], block.nanosec[i]) == tuple(msg.header.stamp)
        assert tuple(block.position[i]) == msg.position
    assert block.names == JOINTS + ('wrist',) and block.frame_id == ''
    big_endian = messages[5][:1] + b'\x00' + messages[5][2:]      # CDR_BE: not decoded here
    assert len(cdr.decode_joint_state_block(messages[:5] + [big_endian]).position) == 5
    assert len(cdr.decode_joint_state_block(messages[:7] + [messages[8][:-8]]).position) == 7
    assert cdr.decode_joint_state_block([_joint_state(BASE, (0.1, 0.2), ('never', 'seen'))]) \
        is None


def _written(rows_mode: bool, chunk_size: int, seed: int, mcaps: bool = False) -> bytes:
    """
    One random sequence of rows and single messages, written by add_rows or add_message.

    ``mcaps``: by mcap's own public Writer, one message at a time (an independent writer).
    """
    pose, block = cdr.pose_stamped_layout('world')
    rng = np.random.default_rng(seed)
    stream = io.BytesIO()
    if mcaps:
        from mcap.writer import CompressionType, Writer

        writer = Writer(stream, chunk_size=chunk_size, compression=CompressionType.NONE)
        writer.start(profile='ros2', library=LIBRARY)
    else:
        writer = McapWriter(stream, chunk_size=chunk_size, compression='none')
    schema = writer.register_schema('a', 'ros2msg', b'')
    first, second = (writer.register_channel(t, 'cdr', schema, {}) for t in ('/a', '/b'))
    t = 0
    for _ in range(25):
        count = int(rng.integers(0, 60))
        times = (t + np.arange(count)) * 1000
        t += count
        values = rng.normal(size=(8, count))
        cuts = sorted(rng.integers(0, count + 1, 3).tolist())
        poses = cdr.pack_rows(pose, count, cdr.ENCAPSULATION, times // 7, times % 7, block,
                              *values[:7])
        floats = cdr.pack_rows(cdr.FLOAT64_LAYOUT, count, cdr.ENCAPSULATION, values[7])
        if rows_mode:
            rows = MessageRows([second, first], [floats, poses], times)
            for start, stop in zip([0] + cuts, cuts + [count]):
                writer.add_rows(rows, start, stop)
        else:
            for i in range(count):
                writer.add_message(second, int(times[i]), floats[i].tobytes(), int(times[i]))
                writer.add_message(first, int(times[i]), poses[i].tobytes(), int(times[i]))
        writer.add_message(first, t * 1000, b'single', t * 1000)
    writer.finish()
    return stream.getvalue()


@pytest.mark.parametrize('chunk_size', [1, 150, 1000, 5000, 1 << 20])
def test_rows_are_written_as_message_by_message(chunk_size):
    for seed in (1, 2):
        assert _written(True, chunk_size, seed) == _written(False, chunk_size, seed, mcaps=True)


def test_converged_joint_torques_are_joint_torques_bit_for_bit():
    gripper = paper_gripper()
    solver = QuasiStaticSolver(gripper)
    states = [solver.solve(R(3.0 + 2.5 * math.sin(0.003 * i)) + 1e-4 * math.cos(i),
                           R(3.0 - 2.5 * math.sin(0.003 * i))) for i in range(5000)]
    states = [s for s in states if s.converged]
    assert len(states) > 4000
    theta_r, theta_l, theta_obj, d_r, d_l = (np.array([getattr(s, name) for s in states])
                                             for name in ('theta_r', 'theta_l', 'theta_obj',
                                                          'd_r', 'd_l'))
    tau_r, tau_l = converged_joint_torques(gripper, theta_r, theta_l, theta_obj, d_r, d_l)
    expected = np.array([joint_torques(gripper, s) for s in states])
    assert np.array_equal(tau_r, expected[:, 0]) and np.array_equal(tau_l, expected[:, 1])


# angles: valid grasps, open fingers, out of the validity domain, squeezed out, a NaN
CASE_ANGLES = {'ok': (R(4.0), R(4.0)), 'open': (R(-3.0), R(-3.0)), 'out': (R(20.0), R(20.0)),
               'squeezed': (0.0, R(56.0)), 'nan': (math.nan, 0.1)}


def _flapping_inputs():
    """(log time, data): 1 kHz, the case changing every few ms, with every irregularity."""
    inputs, stamp = [], BASE
    rng = np.random.default_rng(11)
    for i in range(3000):
        stamp += 10**6
        phase = i % 37
        if phase < 20:
            angles = (R(2.0 + math.sin(0.01 * i)), R(2.0 - math.sin(0.01 * i)))
        elif phase < 26:
            angles = CASE_ANGLES['open']
        else:
            angles = (R(1.0 + 0.1 * phase), R(1.0))
        if i % 401 == 400:
            angles = CASE_ANGLES[('out', 'squeezed', 'nan')[i % 3]]
        if phase == 26 and (i // 37) % 9 == 4:
            angles = CASE_ANGLES['squeezed']              # from open fingers: no minimum
        names, header_stamp = JOINTS, stamp
        if i % 977 == 976:
            header_stamp -= 5 * 10**6                      # the stamp goes backwards
        if 1500 <= i < 1600:
            names = ('wrist',) + JOINTS                    # another shape for a while
            angles = (0.3,) + angles
        if i % 613 == 612:
            names, angles = ('shoulder', 'elbow'), (0.1, 0.2)   # another driver's joints
        inputs.append((stamp + int(rng.integers(0, 3)), _joint_state(header_stamp, angles, names)))
    return inputs


def _outcome(result):
    return (result.case, result.stamp_ns, result.new_episode, result.restarted, result.reason,
            repr(result.state), result.outputs, result.effort, result.grasp)


def test_handle_run_gives_handle_s_results_and_counts():
    inputs = [data for _, data in _flapping_inputs()]
    one, runs = SolverPipeline(paper_gripper()), SolverPipeline(paper_gripper())
    cases, i, in_runs = set(), 0, 0
    while i < len(inputs):
        expected = one.handle(cdr.decode_joint_state(inputs[i]))
        assert _outcome(runs.handle(cdr.decode_joint_state(inputs[i]))) == _outcome(expected)
        assert runs.counters == one.counters
        cases.add(expected.case)
        i += 1
        block = cdr.decode_joint_state_block(inputs[i:i + 256]) if i < len(inputs) else None
        run = None if block is None else runs.handle_run(block)
        if run is None:
            continue
        rows = {contact: runs.encode_run(run, contact) for contact in (True, False)}
        for j in range(len(run)):
            expected = one.handle(cdr.decode_joint_state(inputs[i + j]))
            run.commit(j + 1)
            assert runs.counters == one.counters
            assert (runs.last_case, runs.last_stamp_ns) == (one.last_case, one.last_stamp_ns)
            assert expected.case in (InputCase.OK, InputCase.NO_CONTACT)
            assert bool(run.new_episode[j]) == expected.new_episode
            assert repr(run.states[j]) == repr(expected.state)
            wanted = (*expected.outputs, expected.effort, expected.grasp)
            assert [None if r is None else r[j].tobytes()
                    for r in rows[expected.case is InputCase.OK]] == list(wanted)
        in_runs += len(run)
        i += len(run)
    assert in_runs > 0.8 * len(inputs)
    assert cases >= {InputCase.OK, InputCase.NO_CONTACT, InputCase.OUT_OF_DOMAIN,
                     InputCase.NO_MINIMUM, InputCase.NON_FINITE, InputCase.OTHER_JOINTS}
    assert one.counters['stamp went backwards'] == 3


def _bag(path, inputs):
    with BagWriter(path) as writer:
        writer.add_topic('/joint_states', msg_schemas.JOINT_STATE)
        for log_time, data in inputs:
            writer.write('/joint_states', data, log_time)
    return path


@pytest.mark.parametrize('parallel', [False, True])
def test_process_in_runs_writes_what_it_writes_one_input_at_a_time(tmp_path, monkeypatch,
                                                                   parallel):
    bag = _bag(tmp_path / 'flapping.mcap', _flapping_inputs())
    (tmp_path / 'runs').mkdir()
    (tmp_path / 'one').mkdir()
    summary = process.process_bag(bag, tmp_path / 'runs' / 'out.mcap', parallel=parallel)
    monkeypatch.setattr(process, 'RUN_INPUTS', 0)
    assert process.process_bag(bag, tmp_path / 'one' / 'out.mcap', parallel=parallel) == summary
    assert (tmp_path / 'runs' / 'out.mcap').read_bytes() == \
        (tmp_path / 'one' / 'out.mcap').read_bytes()
    # the case changes every few ms: statuses held back by the 50 ms limit were flushed
    assert summary.written['/solver_status'] > 60 and summary.written['/grasp_markers'] > 80
