# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Real robot set-ups and hostile input (issue 10).

Other drivers' joints, duplicate names, absurd angles, unbounded reasons, non-finite values, a late
status subscriber, several grippers, and -p over the shipped params file.
"""
import math
from pathlib import Path

from conftest import NodeCounts
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import pytest
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from softfinger_ros.core.gripper import QuasiStaticSolver
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.core.text_limits import REASON_LIMIT, truncate
from softfinger_ros.logic.solver_pipeline import InputCase, JointMapping, SolverPipeline
from softfinger_ros.logic.solver_statuses import solver_status_message
from softfinger_ros.nodes.solver_node import SolverNode
from softfinger_ros.nodes.stability_node import StabilityNode
from test_nodes_bad_input import _baseline, _malformed, GOOD, Rig
from test_nodes_solver import joint_state


OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
YAML = Path(__file__).resolve().parents[1] / 'config' / 'softfinger.yaml'
JOINTS = ('right_finger_joint', 'left_finger_joint')
ARM = ('shoulder_joint', 'elbow_joint', 'wrist_joint')
R = math.radians


def _msg(stamp, names, positions):
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10**9)
    msg.name = list(names)
    msg.position = [float(p) for p in positions]
    return msg


# ---- 1: several publishers on /joint_states --------------------------------------------------
def test_messages_for_other_joints_are_counted_and_change_nothing():
    pipeline = SolverPipeline(paper_gripper())
    first = pipeline.handle(joint_state(10, *GOOD))
    arm = pipeline.handle(_msg(5, ARM, (0.1, 0.2)))      # other stamps, other lengths: not ours
    assert arm.case is InputCase.OTHER_JOINTS and not arm.new_episode and not arm.restarted
    assert arm.outputs == (None, None, None) and arm.reason == ''
    assert pipeline.last_case is InputCase.OK and pipeline.last_stamp_ns == 10
    assert (pipeline.counters['other joints only'] == 1
            and pipeline.counters['inputs received'] == 2)
    assert pipeline.counters['stamp went backwards'] == 0
    level = solver_status_message(pipeline, 's', 'h', 0).status[0].level
    assert first.case is InputCase.OK and level == OK
    # naming one finger but not the other is still an error
    one = pipeline.handle(_msg(11, ('right_finger_joint', 'elbow_joint'), (0.1, 0.2)))
    assert one.case is InputCase.MISSING_JOINT and 'left_finger_joint' in one.reason


def status_counts(solver):
    return NodeCounts(solver, solver.publish_status, solver.status_pub)   # ticks: heartbeats


def test_two_interleaved_publishers_keep_the_solver_ok(ros):
    rig = Rig(ros)
    _baseline(rig)
    statuses = []
    rig.driver.create_subscription(DiagnosticArray, 'solver_status', statuses.append, QoSProfile(
        depth=10, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    arm = rig.driver.create_publisher(JointState, 'joint_states', 10)   # an arm's broadcaster
    ros.wait_matched(arm, rig.solver.status_pub)
    assert ros.spin_until(lambda: len(statuses) >= 1)
    counts = status_counts(rig.solver)
    since = len(rig.diagnostics)         # stability_node's statuses from here (STALE before data)
    n = 25
    for i in range(n):
        arm.publish(_msg(2 * 10**9 + i, ARM, (0.1 * i, 0.2, 0.3)))
        rig.send(joint_state(2 * 10**9 + i, R(10.0 + 0.1 * i), R(10.0)))
        assert ros.spin_until(lambda: len(rig.rec.poses) >= 2 + i), i
    assert ros.spin_until(lambda: rig.solver.pipeline.counters['other joints only'] == n)
    assert rig.solver.pipeline.counters['solved ok'] == 1 + n
    # heartbeats only, not a status per message (nor per switch between the publishers)
    assert len(counts.published) == counts.ticks
    rig.wait_status('solver', lambda s, v: v.get('other joints only') == str(n))
    assert rig.status('solver').level == OK
    levels = [s.level for a in statuses for s in a.status]
    assert set(levels) == {OK}, levels            # no ERROR, no flapping between cases
    assert {s.level for a in rig.diagnostics[since:] for s in a.status
            if s.name == 'stability_node: solver'} == {OK}


# ---- 10, 11: duplicate names, absurd angles --------------------------------------------------
def test_duplicate_joint_names_are_refused():
    pipeline = SolverPipeline(paper_gripper())
    result = pipeline.handle(_msg(1, JOINTS + ('right_finger_joint',), (0.1, 0.1, 0.3)))
    assert result.case is InputCase.DUPLICATE_JOINT and result.state is None
    assert 'right_finger_joint' in result.reason and result.outputs == (None, None, None)
    assert solver_status_message(pipeline, 's', 'h', 0).status[0].level == ERROR


def test_duplicate_joint_names_on_the_node(ros):
    _malformed(ros, _msg(2_000_000_000, JOINTS + ('right_finger_joint',), (*GOOD, 0.3)),
               'duplicate joint name')


@pytest.mark.parametrize('positions', [(1e308, GOOD[1]), (GOOD[0], -1e308), (R(91.0), GOOD[1])])
def test_angles_outside_the_physical_range_are_refused(ros, positions):
    _malformed(ros, _msg(2_000_000_000, JOINTS, positions), 'angle out of range')


def test_the_angle_range_applies_after_the_mapping_and_is_a_parameter(ros):
    mapping = JointMapping(right_sign=-1, right_offset=1.0)     # theta_r = -(p - 1)
    assert mapping.angles(_msg(1, JOINTS, (1.0 - 1.5, 0.0)))[0] == pytest.approx(1.5)
    with pytest.raises(ValueError, match=r'outside \[-1.5708, 1.5708\]'):
        mapping.angles(_msg(1, JOINTS, (1.0 - 1.6, 0.0)))
    with pytest.raises(ValueError, match='min_angle'):
        JointMapping(min_angle=0.5, max_angle=0.1)
    solver = ros.add(SolverNode(context=ros.context))
    assert solver.set_parameters([Parameter('max_angle', value=R(5.0))])[0].successful
    assert solver.pipeline.handle(_msg(1, JOINTS, GOOD)).case is InputCase.ANGLE_OUT_OF_RANGE
    assert not solver.set_parameters([Parameter('min_angle', value=R(6.0))])[0].successful


# ---- 12: bounded reasons ---------------------------------------------------------------------
def test_bounded_reasons_say_how_much_was_cut():
    assert truncate('x' * 10) == 'x' * 10
    text = truncate('y' * 1000)
    assert text.startswith('y' * REASON_LIMIT) and '800 more characters cut' in text
    assert len(text) < REASON_LIMIT + 40


def test_a_megabyte_name_list_gives_a_bounded_reason_everywhere(ros):
    rig = Rig(ros)
    _baseline(rig)
    names = ['right_finger_joint'] + [f'joint_{i:06d}_' + 'n' * 40 for i in range(20000)]
    msg = _msg(2_000_000_000, names, [0.1] * len(names))
    assert sum(map(len, names)) > 10**6
    result = SolverPipeline(paper_gripper()).handle(msg)      # what the node logs
    assert result.case is InputCase.MISSING_JOINT and len(result.reason) < REASON_LIMIT + 40
    rig.send(msg)
    rig.wait_status('solver', lambda s, v: v.get('missing finger joint') == '1')
    problem = rig.values('solver')['last problem']
    assert 'left_finger_joint' in problem and len(problem) < REASON_LIMIT + 40
    assert len(rig.solver.pipeline.last_reason) < REASON_LIMIT + 40
    assert all(len(s.message) <= REASON_LIMIT + 40 and all(len(kv.value) < 1000 for kv in s.values)
               for a in rig.diagnostics for s in a.status)


# ---- 9: bounded lengths, nothing non-finite published ----------------------------------------
@pytest.mark.parametrize('node_class', [SolverNode, StabilityNode])
def test_an_absurd_object_offset_is_refused(ros, node_class):
    node = ros.add(node_class(context=ros.context))
    for offset in ([1.797e308, -1.797e308], [5.5, 0.0], [0.0, float('inf')]):
        result = node.set_parameters([Parameter('object_offset', value=offset)])[0]
        assert not result.successful and 'object_offset' in result.reason
    assert node.set_parameters([Parameter('object_offset', value=[-0.015, 0.001])])[0].successful
    with pytest.raises(ValueError, match='object_offset'):
        node_class(context=ros.context, parameter_overrides=[
            Parameter('object_offset', value=[1.797e308, -1.797e308])])


def test_a_non_finite_solution_is_counted_and_not_published(monkeypatch):
    pipeline = SolverPipeline(paper_gripper())
    real = QuasiStaticSolver(paper_gripper()).solve(*GOOD)
    monkeypatch.setattr(pipeline.solver, 'solve',
                        lambda right, left: real._replace(x=math.inf, energy=math.nan))
    result = pipeline.handle(joint_state(1, *GOOD))
    assert result.case is InputCase.NON_FINITE_OUTPUT and result.outputs == (None, None, None)
    assert result.state is None and 'not finite' in result.reason
    assert pipeline.counters['non-finite output'] == 1
    assert solver_status_message(pipeline, 's', 'h', 0).status[0].level == ERROR


# ---- 8: a late subscriber of solver_status reads only the latest status ----------------------
def test_a_late_status_subscriber_gets_only_the_latest(ros):
    solver = ros.add(SolverNode(context=ros.context, parameter_overrides=[
        Parameter('status_period', value=0.02)]))
    counts = status_counts(solver)
    watcher = ros.node('watcher')
    latched = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    early = []
    watcher.create_subscription(DiagnosticArray, 'solver_status', early.append, latched)
    assert ros.spin_until(lambda: len(early) >= 5, timeout=20.0)
    # the solver's callbacks stop (its DDS writer serves late subscribers on its own): what a
    # late subscriber gets now can only come from the durability
    ros.executor.remove_node(solver)
    newest = counts.published[-1]
    late = []
    watcher.create_subscription(DiagnosticArray, 'solver_status', late.append, latched)
    assert ros.spin_until(lambda: len(late) >= 1, timeout=20.0), 'nothing latched'
    assert counts.published[-1] is newest
    ros.executor.add_node(solver)
    solver.publish_status()      # a sentinel: all that was latched arrives before it
    sentinel = counts.published[-1]
    assert ros.spin_until(lambda: late[-1].header.stamp == sentinel.header.stamp, timeout=20.0)
    assert [m.header.stamp for m in late] == [newest.header.stamp, sentinel.header.stamp]
    assert solver.status_pub.qos_profile.depth == 1


# ---- 7: several grippers ---------------------------------------------------------------------
def test_two_namespaced_grippers_publish_distinct_statuses(ros):
    names = {}
    for ns in ('/left_hand', '/right_hand'):
        stability = ros.add(StabilityNode(context=ros.context, namespace=ns))
        solver = ros.add(SolverNode(context=ros.context, namespace=ns))
        names[ns] = ({s.name for s in stability.evaluate().status},
                     solver_status_message(solver.pipeline, solver._status_name, 'h', 0)
                     .status[0].name)
    left, right = names['/left_hand'], names['/right_hand']
    assert 'left_hand/stability_node: energy well' in left[0] and len(left[0]) == 7
    assert not left[0] & right[0]
    assert (left[1], right[1]) == (
        'left_hand/solver_node: solver', 'right_hand/solver_node: solver')
    root = ros.add(StabilityNode(context=ros.context))
    assert 'stability_node: energy well' in {s.name for s in root.evaluate().status}


# ---- 2: -p wins over the shipped params file -------------------------------------------------
def test_command_line_parameters_win_over_the_shipped_file(ros_factory):
    ros = ros_factory(['--ros-args', '--params-file', str(YAML), '-p', 'frame_id:=cli_frame',
                       '-p', 'young_modulus:=500000.0', '-p', 'diagnostics_rate:=4.0',
                       '-p', 'hardware_id:=cli_gripper'])
    solver = ros.add(SolverNode(context=ros.context))
    stability = ros.add(StabilityNode(context=ros.context))
    assert solver.get_parameter('frame_id').value == 'cli_frame'      # solver_node only
    assert solver.pipeline.frame_id == 'cli_frame'
    assert stability.get_parameter('diagnostics_rate').value == 4.0      # stability_node only
    for node in (solver, stability):                                  # shared
        assert node.get_parameter('young_modulus').value == 500000.0
        assert node.get_parameter('hardware_id').value == 'cli_gripper'
    assert solver.pipeline.gripper.fingertip.young_modulus == 500000.0
    # what -p does not set still comes from the file
    assert stability.get_parameter('stale_timeout').value == 3.0
    assert solver.get_parameter('status_period').value == 1.0


def test_node_specific_command_line_parameters_win_too(ros_factory):
    ros = ros_factory(['--ros-args', '--params-file', str(YAML),
                       '-p', 'solver_node:frame_id:=node_frame', '-p', 'stability_node:gravity:='
                       '[0.0, -9.81, 0.0]'])
    solver = ros.add(SolverNode(context=ros.context))
    stability = ros.add(StabilityNode(context=ros.context))
    assert solver.pipeline.frame_id == 'node_frame'
    assert stability.family_config.params.gravity == (0.0, -9.81, 0.0)


def test_a_foreign_huge_reason_and_a_huge_parameter_are_bounded_too(ros):
    from softfinger_ros.logic.solver_statuses import LAST_REASON, SolverStatusCheck
    from softfinger_ros.logic.status_reporting import EvaluationContext
    report = SolverStatusCheck('sig')(EvaluationContext(gripper=paper_gripper(),
                                                        solver={LAST_REASON: 'z' * 10**6}))
    assert len(dict(report.values)[LAST_REASON]) < REASON_LIMIT + 40
    solver = ros.add(SolverNode(context=ros.context))
    result = solver.set_parameters([Parameter('object_offset', value=[0.0] * 100000)])[0]
    assert not result.successful and len(result.reason) < REASON_LIMIT + 40
