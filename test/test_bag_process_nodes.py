# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
process against the nodes' own node-free code.

SolverPipeline over every input case must publish exactly the messages built independently
(test_output_encoders: rclpy message objects, mcap-ros2-support's serialisation), and process must
write exactly what SolverPipeline.handle gives one input at a time.
"""
import math

from softfinger_ros.core.grasp_markers import MarkerStyle
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.io import cdr, msg_schemas
from softfinger_ros.io.bag_reader import BagReader
from softfinger_ros.io.bag_writer import BagWriter
from softfinger_ros.logic.message_conversion import grasp_marker_bytes
from softfinger_ros.logic.solver_pipeline import InputCase, JointMapping, SolverPipeline
from softfinger_ros.tools.process import MARKER_TOPIC, OUTPUT_TOPICS, process_bag
from test_output_encoders import _expected, _same


R = math.radians
JOINTS = ('right_finger_joint', 'left_finger_joint')
# (stamp offset [ms], names, positions): every input case, a stamp that goes backwards, recovery
INPUTS = ([(i, JOINTS, (R(0.1 * i), R(0.1 * i))) for i in range(0, 60)]
          + [(60, JOINTS, (R(20.0), R(20.0))),            # out of the validity domain
             (61, JOINTS, (R(20.0), R(20.0))),
             (62, JOINTS, (R(5.0), R(5.0))),
             (63, JOINTS, (0.0, 0.0)),
             (64, JOINTS, (0.0, R(56.0))),                 # squeezed out: no local minimum
             (65, JOINTS, (R(-5.0), R(-5.0))),             # open: no contact
             (66, ('right_finger_joint', 'wrist'), (0.1, 0.1)),
             (67, JOINTS, (0.1,)),                         # length mismatch
             (68, JOINTS, (float('nan'), 0.1)),
             (68, ('shoulder', 'elbow'), (0.1, 0.2)),       # another driver's joints: skipped
             (68, JOINTS + ('right_finger_joint',), (0.1, 0.1, 0.2)),   # duplicate name
             (68, JOINTS, (2.0, 0.1)),                     # beyond +-pi/2: angle out of range
             (30, JOINTS, (R(4.0), R(4.0))),               # stamp backwards: tracking restarts
             (69, JOINTS, (R(5.0), R(3.0)))]
          + [(70 + i, JOINTS, (R(6.0 + 0.5 * i), R(6.0 - 0.5 * i))) for i in range(20)])
BASE = 1_765_000_000 * 10**9


def _cdr_msg(stamp_ns, names, positions):
    return cdr.JointState(cdr.Header(cdr.Time(*divmod(stamp_ns, 10**9)), ''), tuple(names),
                          tuple(float(p) for p in positions), (), ())


def _handle(pipeline, stamp_ns, names, positions):
    """Return what ``pipeline`` makes of the wire bytes of one JointState, as solver_node."""
    return pipeline.handle(cdr.decode_joint_state(cdr.encode_joint_state(
        _cdr_msg(stamp_ns, names, positions))))


def test_pipeline_publishes_the_independently_built_messages_of_every_case():
    pipeline = SolverPipeline(paper_gripper())
    seen = set()
    for offset, names, positions in INPUTS:
        stamp = BASE + offset * 10**6
        got = _handle(pipeline, stamp, names, positions)
        seen.add(got.case)
        published = (*got.outputs, got.effort, got.grasp)
        if got.state is None:           # rejected or skipped: nothing at all
            assert published == (None,) * 5 and got.torques is None
            continue
        expected = _expected(got.state, stamp, 'gripper_base', JointMapping())
        assert [_same(g, e) for g, e in zip(published, expected)] == [True] * 5, got.case
        assert (got.effort is not None) == (got.case is InputCase.OK)
    # a non-finite solution is guarded against but the paper's gripper never produces one
    assert seen == set(InputCase) - {InputCase.NON_FINITE_OUTPUT}
    assert pipeline.counters['stamp went backwards'] == 1
    assert sum(pipeline.counters[case.value] for case in InputCase) == len(INPUTS)


def test_process_writes_exactly_the_nodes_outputs(tmp_path):
    bag, out = tmp_path / 'cases.mcap', tmp_path / 'out.mcap'
    with BagWriter(bag) as writer:
        writer.add_topic('/joint_states', msg_schemas.JOINT_STATE)
        for i, (offset, names, positions) in enumerate(INPUTS):
            writer.write('/joint_states', cdr.encode_joint_state(
                _cdr_msg(BASE + offset * 10**6, names, positions)), BASE + i * 10**6)
    summary = process_bag(bag, out)
    reference = SolverPipeline(paper_gripper())
    expected = {topic: [] for topic in OUTPUT_TOPICS}
    solved = []             # (log time, state, stamp) of every solved input
    for i, (offset, names, positions) in enumerate(INPUTS):
        result = _handle(reference, BASE + offset * 10**6, names, positions)
        if result.state is not None:
            solved.append((BASE + i * 10**6, result.state, result.stamp_ns))
        for topic, data in zip(['/object_pose', '/fingertip_displacements', '/potential_energy',
                                '/predicted_effort', '/grasp_state'],
                               (*result.outputs, result.effort, result.grasp)):
            if data is not None:
                expected[topic].append((BASE + i * 10**6, data))
    got = {topic: [] for topic in (*OUTPUT_TOPICS, MARKER_TOPIC)}
    with BagReader(out) as reader:
        for msg in reader.messages():
            got[msg.channel.topic].append((msg.log_time, bytes(msg.data)))
    for topic in ['/object_pose', '/fingertip_displacements', '/potential_energy',
                  '/predicted_effort', '/grasp_state']:
        assert got[topic] == expected[topic] and got[topic]
    # markers: the node's drawing of the latest solved state at each 30 Hz tick of bag time
    assert got[MARKER_TOPIC]
    for log_time, data in got[MARKER_TOPIC]:
        _, state, stamp = [s for s in solved if s[0] <= log_time][-1]
        assert data == grasp_marker_bytes(paper_gripper(), state, stamp, 'gripper_base',
                                          MarkerStyle())
    assert summary.cases == {k: v for k, v in reference.counters.items()
                             if k in {c.value for c in InputCase} and v}
    # solver statuses: every case change (inputs are 1 ms apart: at most one per 50 ms)
    times = [t for t, _ in got['/solver_status']]
    assert all(b - a >= 50_000_000 for a, b in zip(times, times[1:]))
    statuses = [cdr.decode_diagnostic_array(data).status[0] for _, data in got['/solver_status']]
    assert [s.name for s in statuses] == ['solver_node: solver'] * len(statuses)
    cases = [dict(s.values)['last input case'] for s in statuses]
    assert cases[0] == 'NO_CONTACT' and cases[-1] == 'OK'
    assert int(dict(statuses[-1].values)['stamp went backwards']) == 1


def test_solver_status_reports_each_case_change_when_inputs_are_slow(tmp_path):
    bag, out = tmp_path / 'slow.mcap', tmp_path / 'out.mcap'
    with BagWriter(bag) as writer:      # 100 ms apart: every change of case is reported at once
        writer.add_topic('/joint_states', msg_schemas.JOINT_STATE)
        for i, (offset, names, positions) in enumerate(INPUTS[58:72]):
            stamp = BASE + i * 10**8
            writer.write('/joint_states',
                         cdr.encode_joint_state(_cdr_msg(stamp, names, positions)), stamp)
    process_bag(bag, out)
    with BagReader(out) as reader:
        statuses = [cdr.decode_diagnostic_array(m.data).status[0]
                    for m in reader.messages({'/solver_status'})]
    cases = [dict(s.values)['last input case'] for s in statuses]
    assert {'OUT_OF_DOMAIN', 'NO_MINIMUM', 'NO_CONTACT', 'MISSING_JOINT', 'LENGTH_MISMATCH',
            'NON_FINITE', 'OK'} <= set(cases)


def test_a_driver_at_rest_is_drawn_once_as_solver_node_draws_it(tmp_path):
    """Markers of process: at marker_rate in bag time, only when the drawing changes."""
    import subprocess
    import sys
    from pathlib import Path

    from softfinger_ros.core.swing import swing_sequence

    seq = swing_sequence(rate_hz=100.0, swings=1)
    k = len(seq.t) // 3                 # in contact, turning
    moving = list(zip(seq.theta_r[k:k + 200], seq.theta_l[k:k + 200]))    # 2 s
    path = [moving[0]] * 400 + moving + [moving[-1]] * 400                # rest 4 s on each side
    bag, out = tmp_path / 'rest.mcap', tmp_path / 'out.mcap'
    with BagWriter(bag) as writer:
        writer.add_topic('/joint_states', msg_schemas.JOINT_STATE)
        for i, positions in enumerate(path):
            stamp = BASE + i * 10_000_000
            writer.write('/joint_states', cdr.joint_state_bytes(
                *divmod(stamp, 10**9), '', ('right_finger_joint', 'left_finger_joint'),
                tuple(float(p) for p in positions)), stamp)
    done = subprocess.run([str(Path(sys.executable).parent / 'softfinger'), 'process', str(bag),
                           str(out)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    with BagReader(out) as reader:
        times = [m.log_time for m in reader.messages({MARKER_TOPIC})]
    # the 30 Hz ticks of bag time that see a new drawing: the first input, every tick of the 2 s
    # of motion (60), the first tick of the last rest; a tick while at rest draws nothing (the
    # node's rule), where 30 Hz for all 10 s would be 300
    period = 1_000_000_000 // 30       # a tick is written at the first input at or after it
    ticks = [BASE + -(-(n * period) // 10**7) * 10**7 for n in range(300)]
    moving_ticks = [t for t in ticks if BASE + 400 * 10**7 < t <= BASE + 600 * 10**7]
    assert len(moving_ticks) in (59, 60, 61)
    assert times[0] == BASE and set(moving_ticks) <= set(times)
    assert len(times) <= 1 + 60 + 2, len(times)
    assert all(BASE + 400 * 10**7 < t <= BASE + 601 * 10**7 for t in times[1:])
