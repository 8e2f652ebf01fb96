# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Each bad input, one test each.

solver_node survives, publishes the right output or none, counts the case, and stability_node's
diagnostics change level.
"""
import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from softfinger_ros.core.gripper import GraspStatus, QuasiStaticSolver
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.logic.message_conversion import stamp_to_ns
from softfinger_ros.nodes.solver_node import SolverNode
from softfinger_ros.nodes.stability_node import StabilityNode
from test_nodes_solver import joint_state, Recorder


OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
R = math.radians
GOOD = (R(10.0), R(10.0))


class Rig:
    def __init__(self, ros):
        self.ros = ros
        self.solver = ros.add(SolverNode(context=ros.context))
        self.stability = ros.add(StabilityNode(context=ros.context, parameter_overrides=[
            Parameter('diagnostics_rate', value=20.0), Parameter('stale_timeout', value=60.0)]))
        self.driver = ros.node('driver')
        self.pub = self.driver.create_publisher(JointState, 'joint_states', 10)
        self.rec = Recorder(self.driver)
        self.diagnostics = []
        diag_sub = self.driver.create_subscription(DiagnosticArray, '/diagnostics',
                                                   self.diagnostics.append, 50)
        ros.wait_matched(self.pub, *self.rec.subs, diag_sub, self.solver.pose_pub,
                         self.solver.disp_pub, self.solver.status_pub)
        ros.wait_matched(*self.stability.subscriptions, *self.solver.subscriptions)

    def status(self, task):
        name = f'stability_node: {task}'
        for array in reversed(self.diagnostics):
            for s in array.status:
                if s.name == name:
                    return s
        return None

    def values(self, task):
        s = self.status(task)
        return {} if s is None else {kv.key: kv.value for kv in s.values}

    def wait_status(self, task, predicate, timeout=10.0):
        assert self.ros.spin_until(lambda: self.status(task) is not None
                                   and predicate(self.status(task), self.values(task)), timeout), \
            (self.status(task).level if self.status(task) else None, self.values(task))

    def send(self, msg):
        self.pub.publish(msg)

    def send_good(self, stamp_ns, angles=GOOD):
        """Publish a valid input and wait until all its outputs arrived and stability saw it."""
        self.send(joint_state(stamp_ns, *angles))
        assert self.ros.spin_until(lambda: any(stamp_to_ns(p.header.stamp) == stamp_ns
                                               for p in self.rec.poses))
        stamp = f'{stamp_ns // 10**9}.{stamp_ns % 10**9:09d}'
        self.wait_status('energy well', lambda s, v: v.get('state stamp [s]') == stamp)

    def stamps(self, messages):
        return [stamp_to_ns(m.header.stamp) for m in messages]

    def solver_counter(self, key):
        return int(self.values('solver').get(key, '-1'))


def _baseline(rig):
    rig.send_good(1_000_000_000)
    rig.wait_status('energy well', lambda s, v: s.level == OK)
    rig.wait_status('solver', lambda s, v: s.level == OK)


def _malformed(ros, msg, counter):
    rig = Rig(ros)
    _baseline(rig)
    before = rig.solver.pipeline.counters[counter]
    rig.send(msg)
    # the stability node sees the counter and the solver status goes to ERROR
    rig.wait_status('solver', lambda s, v: int(v.get(counter, -1))
                    == before + 1 and s.level == ERROR)
    assert rig.solver.pipeline.counters[counter] == before + 1
    # still alive: the next good input is solved and published; nothing for the bad stamp
    rig.send_good(3_000_000_000)
    bad = stamp_to_ns(msg.header.stamp)
    for outputs in (rig.rec.poses, rig.rec.disps):
        assert bad not in rig.stamps(outputs)
    assert len(rig.rec.energies) == 2
    rig.wait_status('solver', lambda s, v: s.level == OK)
    rig.wait_status('energy well', lambda s, v: s.level == OK)


def test_missing_finger_joint(ros):
    msg = joint_state(2_000_000_000, *GOOD, names=('right_finger_joint', 'elbow'))
    _malformed(ros, msg, 'missing finger joint')


def test_mismatched_array_lengths(ros):
    msg = joint_state(2_000_000_000, *GOOD)
    msg.position = [GOOD[0]]
    _malformed(ros, msg, 'length mismatch')


@pytest.mark.parametrize('bad', [float('nan'), float('inf')])
def test_non_finite_angle(ros, bad):
    _malformed(ros, joint_state(2_000_000_000, GOOD[0], bad), 'non-finite angle')


def test_stamp_backwards_restarts_tracking(ros):
    rig = Rig(ros)
    _baseline(rig)
    rig.send_good(5_000_000_000)
    angles = (R(12.0), R(7.0))
    rig.send_good(2_000_000_000, angles)        # a bag restarted: earlier stamp, still solved
    assert rig.solver.pipeline.counters['stamp went backwards'] == 1
    rig.wait_status('solver', lambda s, v: v.get('stamp went backwards') == '1')
    assert any(s.level == WARN and 'restarted' in s.message
               for a in rig.diagnostics for s in a.status if s.name == 'stability_node: solver')
    expected = QuasiStaticSolver(paper_gripper()).solve(*angles)
    disp = rig.rec.disps[-1]
    assert stamp_to_ns(disp.header.stamp) == 2_000_000_000
    assert list(disp.position) == pytest.approx([expected.d_r, expected.d_l], rel=1e-12)
    rig.wait_status('solver', lambda s, v: s.level == OK)   # a restart is transient


def test_fingers_open_no_contact(ros):
    rig = Rig(ros)
    _baseline(rig)
    rig.send(joint_state(2_000_000_000, 0.0, R(-5.0)))
    assert ros.spin_until(lambda: 2_000_000_000 in rig.stamps(rig.rec.disps)
                          and len(rig.rec.energies) == 2)
    disp = rig.rec.disps[-1]
    assert list(disp.position) == [0.0, 0.0] and list(disp.effort) == [0.0, 0.0]
    assert rig.rec.energies[-1].data == 0.0
    # an open, idle gripper is not a warning, for every family that needs a grasp
    for task in ('energy well', 'contact stiffness', 'slip/roll', 'manipulability',
                 'generable wrench'):
        rig.wait_status(task, lambda s, v: s.level == OK and v['grasp status'] == 'no_contact')
        assert 'no contact' in rig.status(task).message
    assert 2_000_000_000 not in rig.stamps(rig.rec.poses)
    assert rig.solver.pipeline.counters['no contact'] == 1
    rig.wait_status('solver', lambda s, v: v.get('no contact') == '1' and s.level == OK)
    rig.send_good(3_000_000_000)
    rig.wait_status('energy well', lambda s, v: s.level == OK)


def _no_valid_minimum(ros, prefix, angles, status, counter, message):
    rig = Rig(ros)
    _baseline(rig)
    core = QuasiStaticSolver(paper_gripper())
    core.solve(*GOOD)
    stamp = 2_000_000_000
    for a in prefix:
        rig.send(joint_state(stamp, *a))
        stamp += 1
        core.solve(*a)
    assert core.solve(*angles).status is status      # the core agrees this is the case
    bad = stamp
    rig.send(joint_state(bad, *angles))
    rig.wait_status('energy well', lambda s, v: s.level ==
                    ERROR and v['grasp status'] == status.value)
    assert message in rig.status('energy well').message
    assert rig.solver.pipeline.counters[counter] == 1
    rig.wait_status('solver', lambda s, v: v.get(counter) == '1' and s.level == WARN)
    rig.send_good(bad + 1_000_000_000)
    for outputs in (rig.rec.poses, rig.rec.disps):
        assert bad not in rig.stamps(outputs)
    rig.wait_status('energy well', lambda s, v: s.level == OK)


def test_outside_validity_domain(ros):
    _no_valid_minimum(ros, [], (R(20.0), R(20.0)), GraspStatus.OUT_OF_DOMAIN,
                      'out of validity domain', 'validity domain')


def test_no_local_minimum(ros):
    _no_valid_minimum(ros, [(0.0, 0.0)], (0.0, R(56.0)), GraspStatus.NO_MINIMUM,
                      'no local minimum', 'no local minimum')


def test_pipeline_counts_every_message_and_flags_episodes_once():
    """
    Node-free: a run of the same bad case is one episode, logged once.

    Every message of the run still counts.
    """
    from softfinger_ros.logic.solver_pipeline import InputCase, SolverPipeline
    pipeline = SolverPipeline(paper_gripper())
    bad = joint_state(1, *GOOD, names=('right_finger_joint', 'x'))
    results = [pipeline.handle(bad) for _ in range(3)]
    assert [r.case for r in results] == [InputCase.MISSING_JOINT] * 3
    assert [r.new_episode for r in results] == [True, False, False]
    assert all(r.outputs == (None, None, None) for r in results)
    good = pipeline.handle(joint_state(2, *GOOD))
    assert good.case is InputCase.OK and good.new_episode and good.outputs[0] is not None
    again = pipeline.handle(bad)
    assert again.new_episode
    assert (pipeline.counters['missing finger joint'] == 4
            and pipeline.counters['inputs received'] == 5)
