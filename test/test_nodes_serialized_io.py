# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
solver_node and stability_node on serialized I/O against the message-object path.

Serialized I/O is ``io="serialized"`` (the default), the message-object path ``io="messages"``.
Fed the same bytes, every input case (test_bag_process_nodes' INPUTS, which must cover every
InputCase) plus odd and undecodable bytes only a raw publisher sends, both publish the same
outputs byte for byte and end in the same status and joined state.

Byte for byte up to the padding: the message path's bytes come from rmw_fastrtps, which leaves the
alignment padding uninitialised (it differs between two publications of one message), so its bytes
are compared with their padding zeroed, i.e. re-encoded from their exact decoding. The lengths and
every other byte must be equal.
"""
import math

import pytest
from softfinger_ros.io import cdr
from softfinger_ros.logic.solver_pipeline import InputCase, INPUTS_RECEIVED
from softfinger_ros.nodes.solver_node import SolverNode, STATUS_QOS
from softfinger_ros.nodes.stability_node import StabilityNode
from test_bag_process_nodes import _cdr_msg, BASE, INPUTS
from test_cdr_as_rmw_reads import _wire


IO_MODES = ('messages', 'serialized')
OUTPUTS = {'object_pose': (cdr.decode_pose_stamped, cdr.encode_pose_stamped),
           'fingertip_displacements': (cdr.decode_joint_state, cdr.encode_joint_state),
           'potential_energy': (cdr.decode_float64, cdr.encode_float64),
           'predicted_effort': (cdr.decode_joint_state, cdr.encode_joint_state)}
FINGERS = (b'right_finger_joint\x00', b'left_finger_joint\x00')
NON_FINITE_AT = (0.1234, 0.1234)   # [rad] the solvers are made to return a non-finite state here


def _inputs():
    """
    Return (bytes, counted) pairs: the shared cases as the codec encodes them, then raw bytes.

    The raw bytes are those only a raw publisher may send; ``counted`` is False for bytes the
    middleware cannot deserialise (no input at all).
    """
    wire = [(cdr.encode_joint_state(_cdr_msg(BASE + offset * 10**6, names, positions)), True)
            for offset, names, positions in INPUTS]
    return wire + [
        (_wire(pad=b'\xa5', position=(0.1, 0.1)), True),                    # dirty padding
        (_wire(names=(b'\xff\xfe_joint\x00', FINGERS[1])), True),            # invalid UTF-8 name
        (_wire(frame_id=b'', names=(b'right_finger_joint', FINGERS[1])), True),  # no NUL
        (_wire(names=(b'right_finger_joint\x00x', FINGERS[1])), True),       # embedded NUL
        (_wire()[:40], False),                                              # truncated
        (b'\x00\x00\x00\x00' + _wire()[4:], False),                         # big-endian header
        (_wire(position=NON_FINITE_AT), True),                              # non-finite output
        (_wire(position=(0.12, 0.12)), True),
    ]


def _non_finite_at(solver):
    """Make ``solver`` return a non-finite solution at NON_FINITE_AT (the model gives none)."""
    solve = solver.solve

    def patched(theta_r, theta_l):
        state = solve(theta_r, theta_l)
        if (theta_r, theta_l) == NON_FINITE_AT:
            return state._replace(x=math.inf, energy=math.nan)
        return state
    solver.solve = patched


class Probe:
    """Raw subscriptions to one namespace's solver outputs and solver_status."""

    def __init__(self, node, ns):
        self.data = {topic: [] for topic in (*OUTPUTS, 'solver_status')}
        self.subs = [node.create_subscription(
            cdr_type, f'/{ns}/{topic}', self.data[topic].append,
            STATUS_QOS if topic == 'solver_status' else 1000, raw=True)
            for topic, cdr_type in _types().items()]


def _types():
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64
    return {'object_pose': PoseStamped, 'fingertip_displacements': JointState,
            'potential_energy': Float64, 'predicted_effort': JointState,
            'solver_status': DiagnosticArray}


def _canonical(topic, data):
    decode, encode = OUTPUTS[topic]
    return encode(decode(data))


def _status_values(data):
    status = cdr.decode_diagnostic_array(data).status[0]
    return status.level, status.message, status.values


def test_both_io_modes_publish_the_same_bytes_for_every_input(ros):
    from sensor_msgs.msg import JointState
    solvers = {io: ros.add(SolverNode(context=ros.context, namespace=io, io=io))
               for io in IO_MODES}
    for node in solvers.values():
        _non_finite_at(node.pipeline.solver)
    stabilities = {io: ros.add(StabilityNode(context=ros.context, namespace=io, io=io))
                   for io in IO_MODES}
    driver = ros.node('driver')
    pubs = [driver.create_publisher(JointState, f'/{io}/joint_states', 1000) for io in IO_MODES]
    probes = {io: Probe(driver, io) for io in IO_MODES}
    ros.wait_matched(*pubs, *(s for p in probes.values() for s in p.subs),
                     *(s for n in stabilities.values() for s in n.subscriptions))

    def received():
        return [solvers[io].pipeline.counters[INPUTS_RECEIVED] for io in IO_MODES]

    counted = 0
    for data, is_input in _inputs():
        for pub in pubs:
            pub.publish(data)
        counted += is_input
        if is_input:        # an undecodable one is shown dropped by the count of the next input
            assert ros.spin_until(lambda: min(received()) >= counted, timeout=20.0), received()
            assert received() == [counted, counted]

    counters = solvers['messages'].pipeline.counters
    assert all(counters[case.value] > 0 for case in InputCase), counters
    assert solvers['serialized'].pipeline.counters == counters
    expected = {'object_pose': counters[InputCase.OK.value],
                'fingertip_displacements': counters[InputCase.OK.value]
                + counters[InputCase.NO_CONTACT.value]}
    expected['potential_energy'] = expected['fingertip_displacements']
    expected['predicted_effort'] = expected['object_pose']      # a valid grasp only

    def all_outputs_in():
        return all(len(probes[io].data[t]) >= n for io in IO_MODES for t, n in expected.items())
    assert ros.spin_until(all_outputs_in, timeout=30.0)
    for topic, n in expected.items():
        by_messages = probes['messages'].data[topic]
        by_serialized = probes['serialized'].data[topic]
        assert len(by_messages) == len(by_serialized) == n
        assert [len(d) for d in by_messages] == [len(d) for d in by_serialized]
        assert [_canonical(topic, d) for d in by_messages] == by_serialized
        assert [_canonical(topic, d) for d in by_serialized] == by_serialized   # zero padding

    # solver_status: same counters, last case and reason once both reported the last input
    for node in solvers.values():
        node.publish_status()

    def final_statuses():
        return [_status_values(p.data['solver_status'][-1]) if p.data['solver_status'] else None
                for p in probes.values()]
    assert ros.spin_until(lambda: all(
        s and dict(s[2]).get(INPUTS_RECEIVED) == str(counted) for s in final_statuses()), 20.0)
    by_messages, by_serialized = final_statuses()
    assert by_messages == by_serialized

    # stability_node: the same state on both I/O modes (the last solved input's grasp_state)
    last_ok = cdr.decode_pose_stamped(probes['messages'].data['object_pose'][-1]).header.stamp
    last_ok_ns = last_ok.sec * 10**9 + last_ok.nanosec
    assert ros.spin_until(lambda: all(
        n.latest is not None and n.latest[1] == last_ok_ns
        for n in stabilities.values()), timeout=20.0)
    assert stabilities['messages'].latest == stabilities['serialized'].latest


@pytest.mark.parametrize('io', ['bytes', ''])
def test_unknown_io_mode_is_refused(ros, io):
    with pytest.raises(ValueError, match='io must be one of'):
        SolverNode(context=ros.context, io=io)
    with pytest.raises(ValueError, match='io must be one of'):
        StabilityNode(context=ros.context, io=io)


@pytest.mark.parametrize('node', ['solver_node', 'stability_node'])
def test_console_scripts_take_io_and_refuse_an_unknown_mode(node):
    from test_nodes_processes import _run
    assert '--io {serialized,messages}' in _run(node, '-h').stdout
    bad = _run(node, '--io', 'bytes')
    assert bad.returncode == 2 and "--io: invalid choice: 'bytes'" in bad.stderr
