# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The four stability-index statuses: contact stiffness, slip/roll, manipulability, generable wrench.

Values equal to the library's for the same state, levels for crafted states, the wrench task's
rate limit, parameters, and the live stability_node publishing all seven statuses (the grasp's six
and the model residual).
"""
import math
from pathlib import Path

import numpy as np
import pytest
from rclpy.parameter import Parameter
from softfinger_ros.core.gripper import GraspState, GraspStatus, QuasiStaticSolver
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.core.stability import (evaluate_manipulability, evaluate_slip_roll,
                                           evaluate_stiffness, evaluate_wrench, StabilityParams)
from softfinger_ros.core.swing import swing_sequence
from softfinger_ros.logic import parameter_specs
from softfinger_ros.logic.stability_statuses import (FAMILY_STATUS_NAMES, FamilyConfig,
                                                     FamilyThresholds, load_force,
                                                     manipulability_report, slip_roll_report,
                                                     stability_family_checks, stiffness_report,
                                                     wrench_report)
from softfinger_ros.logic.status_reporting import (ERROR, EvaluationContext, OK, STALE,
                                                   StatusReporter, WARN)
from softfinger_ros.nodes.stability_node import StabilityNode
from test_nodes_bad_input import Rig
from test_nodes_solver import joint_state


R = math.radians
GRIPPER = paper_gripper()
DEFAULTS = {spec.name: spec.default for spec in parameter_specs.STABILITY_PARAMETERS}
REPORTS = (stiffness_report, slip_roll_report, manipulability_report, wrench_report)


def _values(report):
    return dict(report.values)


def _stamp(stamp_ns):
    return f'{stamp_ns // 10**9}.{stamp_ns % 10**9:09d}'


def _rotated(degrees, step=0.5):
    """
    Return the tracked state with both fingers rotated counter-clockwise by ``degrees``.

    The rotation is past the 8-deg closing (phase 2 of the swing goes to 20 deg).
    """
    solver = QuasiStaticSolver(GRIPPER)
    for rot in np.append(np.arange(0.0, degrees, step), degrees):
        state = solver.solve(R(8.0 + rot), R(8.0 - rot))
    assert state.status is GraspStatus.OK
    return state


PHASE2 = _rotated(6.0)          # tilted, d_l > d_r, well inside the model


def _config(**overrides):
    return FamilyConfig.from_values({**DEFAULTS, **overrides})


def test_defaults_of_the_parameters_are_the_librarys():
    config = _config()
    assert config.params == StabilityParams()
    assert config.thresholds == FamilyThresholds()
    assert config == FamilyConfig()


def test_each_report_carries_the_librarys_values_for_the_state():
    params = StabilityParams()
    v = _values(stiffness_report(GRIPPER, PHASE2, FamilyConfig(), 7))
    k = evaluate_stiffness(GRIPPER, PHASE2, params).stiffness
    assert v['state stamp [s]'] == _stamp(7) and v['grasp status'] == 'ok'
    assert [float(v[key]) for key in ('stiffness x x [N/m]', 'stiffness y y [N/m]',
                                      'stiffness gamma gamma [N m/rad]', 'stiffness x y [N/m]',
                                      'stiffness x gamma [N/rad]', 'stiffness y gamma [N/rad]')] \
        == [k.matrix[0, 0], k.matrix[1, 1], k.matrix[2, 2], k.matrix[0, 1], k.matrix[0, 2],
            k.matrix[1, 2]]
    assert float(v['stiffness eigenvalue min [SI]']) == k.eigenvalues[0]
    assert float(v['grasp hessian eigenvalue min [SI]']) == pytest.approx(
        np.linalg.eigvalsh(k.hessian)[0])
    assert float(v['energy rotational stiffness [N m/rad]']) == PHASE2.rotational_stiffness
    assert v['stable'] == 'true'

    v = _values(slip_roll_report(GRIPPER, PHASE2))
    sr = evaluate_slip_roll(GRIPPER, PHASE2, params)
    assert float(v['slip margin [1]']) == sr.slip_margin and float(
        v['roll margin [1]']) == sr.roll_margin
    for key, unit, pair in (('shear capacity', 'N', sr.shear_capacity),
                            ('tangential load', 'N', sr.tangential_load),
                            ('torsion capacity', 'N m', sr.torsion_capacity),
                            ('torsion load', 'N m', sr.torsion_load),
                            ('normal force change', 'N', sr.normal_force_change),
                            ('roll limit', 'N m', sr.roll_limit),
                            ('bending moment', 'N m', sr.bending_moment)):
        assert (float(v[f'{key} right [{unit}]']), float(v[f'{key} left [{unit}]'])) == pair

    v = _values(manipulability_report(GRIPPER, PHASE2))
    assert float(v['manipulability I_m [1]']) == evaluate_manipulability(GRIPPER, PHASE2).index

    v = _values(wrench_report(GRIPPER, PHASE2))
    w = evaluate_wrench(GRIPPER, PHASE2, params)
    assert float(v['generable wrench I_f [N]']) == w.index and v['force closure'] == 'true'
    assert ([float(x) for x in v['weakest direction (F, T/rho) [1]'].split()]
            == list(w.weakest_direction))
    assert int(v['hull points']) == w.hull_points
    assert float(v['load force [N]']) == pytest.approx(0.05 * 9.81)
    for build in REPORTS:
        report = build(GRIPPER, PHASE2)
        assert report.level == OK, (build.__name__, report.message)
        assert float(_values(report)['index computation time [ms]']) > 0.0


@pytest.mark.parametrize('state, level', [
    (QuasiStaticSolver(GRIPPER).solve(0.0, R(-3.0)), OK),          # fingers open: idle, no grasp
    (GraspState(R(30.0), R(30.0), GraspStatus.NO_MINIMUM), ERROR),
    (GraspState(R(20.0), R(20.0), GraspStatus.OUT_OF_DOMAIN), ERROR),  # no values at all
    (QuasiStaticSolver(GRIPPER).solve(R(20.0), R(20.0)), ERROR),   # the solved one (grasp_state)
    (None, STALE),
])
def test_states_without_a_grasp_are_answered_with_a_level(state, level):
    for build in REPORTS:
        report = build(GRIPPER, state, FamilyConfig(), 5)
        assert report.level == level, (build.__name__, report.message)
        if state is not None:
            assert _values(report)['grasp status'] == state.status.value


def test_slip_margin_levels_follow_the_objects_mass():
    margin = evaluate_slip_roll(GRIPPER, PHASE2).slip_margin
    assert margin > 2.0
    for target, level in ((3.0, OK), (1.5, WARN), (0.5, ERROR)):
        config = _config(object_mass=0.05 * margin / target)
        got = evaluate_slip_roll(GRIPPER, PHASE2, config.params).slip_margin
        assert got == pytest.approx(target, rel=1e-6)      # loads scale with the weight
        report = slip_roll_report(GRIPPER, PHASE2, config)
        assert report.level == level and float(_values(report)['slip margin [1]']) == got
    # a stricter threshold warns on the default load
    assert slip_roll_report(GRIPPER, PHASE2, _config(warn_slip_margin=2 * margin)).level == WARN


def test_an_external_force_that_pulls_a_fingertip_off_is_an_error():
    # along the faces' normal with 3x the grip: shared by the two contacts, one would have to pull
    pull = -3.0 * PHASE2.force_l * \
        np.array([math.cos(PHASE2.theta_obj), math.sin(PHASE2.theta_obj), 0])
    report = slip_roll_report(GRIPPER, PHASE2, _config(external_force=list(pull)))
    assert report.level == ERROR and 'lift a fingertip off' in report.message
    assert float(_values(report)['slip margin [1]']) == 0.0


def test_roll_margin_levels_over_a_swing_beyond_the_papers():
    margins = {rot: evaluate_slip_roll(GRIPPER, _rotated(
        rot)).roll_margin for rot in (20.0, 24.0, 36.0)}
    assert margins[20.0] > 1.5 > margins[24.0] > 1.0 > margins[36.0]
    levels = {rot: slip_roll_report(GRIPPER, _rotated(rot)).level for rot in margins}
    assert levels == {20.0: OK, 24.0: WARN, 36.0: ERROR}


def test_soft_fingers_make_the_grasp_stiffness_an_error():
    """A laterally compliant finger lets the preload turn the object (grasp_stiffness module)."""
    weak = _config(finger_stiffness_b=100.0)
    assert not evaluate_stiffness(GRIPPER, PHASE2, weak.params).stiffness.stable
    report = stiffness_report(GRIPPER, PHASE2, weak)
    assert report.level == ERROR and _values(report)['stable'] == 'false'
    assert stiffness_report(GRIPPER, PHASE2, _config(finger_stiffness_b=1e4)).level == OK


def test_no_force_closure_is_an_error_and_a_weak_grasp_a_warning():
    one_sided = PHASE2._replace(force_l=0.0)       # the left fingertip carries no force
    report = wrench_report(GRIPPER, one_sided)
    assert report.level == ERROR and _values(report)['force closure'] == 'false'
    index = evaluate_wrench(GRIPPER, PHASE2).index
    assert index > load_force(StabilityParams())
    heavy = _config(object_mass=1.2 * index / 9.81)
    report = wrench_report(GRIPPER, PHASE2, heavy)
    assert report.level == WARN and 'weak grasp' in report.message
    assert wrench_report(GRIPPER, PHASE2, _config(object_mass=0.8 * index / 9.81)).level == OK
    # an external force counts towards the load, in any direction
    pushed = _config(external_force=[0.0, 0.0, 1.2 * index])
    assert wrench_report(GRIPPER, PHASE2, pushed).level == WARN
    assert wrench_report(GRIPPER, PHASE2, _config(object_mass=1.2 * index / 9.81,
                                                  warn_wrench_load_ratio=0.0)).level == OK


def test_manipulability_threshold():
    index = evaluate_manipulability(GRIPPER, PHASE2).index
    assert manipulability_report(GRIPPER, PHASE2).level == OK
    report = manipulability_report(GRIPPER, PHASE2, _config(warn_manipulability=1.01 * index))
    assert report.level == WARN and 'low manipulability' in report.message


@pytest.mark.parametrize('name, value, reason', [
    ('gravity', [0.0, -9.81], '3 finite elements'),
    ('external_force', [0.0, math.nan, 0.0], '3 finite elements'),
    ('moment_segments', 1, 'moment_segments'),
    ('tangential_segments', 8.0, 'integer'),
    ('tau_slip', 0.0, 'tau_slip'),
    ('finger_stiffness_b', -1.0, 'k_b'),
])
def test_bad_family_values_are_rejected_with_a_reason(name, value, reason):
    with pytest.raises(ValueError, match=reason):
        stability_family_checks({**DEFAULTS, name: value})


def test_the_wrench_task_is_rate_limited_and_its_older_report_republished():
    now = [0.0]
    tasks = stability_family_checks({**DEFAULTS, 'wrench_period': 1.0})
    assert [t.name for t in tasks] == list(FAMILY_STATUS_NAMES)
    updater = StatusReporter('stability_node', 'hw', tasks, clock=lambda: now[0])
    later = _rotated(10.0)

    def publish(t, state, stamp_ns):
        now[0] = t
        ctx = EvaluationContext(gripper=GRIPPER, state=state, stamp_ns=stamp_ns)
        return {s.name.split(': ')[1]: {kv.key: kv.value for kv in s.values}
                for s in updater.evaluate(ctx)}

    first = publish(0.0, PHASE2, 1)
    assert {v['state stamp [s]'] for v in first.values()} == {_stamp(1)}
    second = publish(0.4, later, 2)
    wrench = second['generable wrench']
    assert wrench['state stamp [s]'] == _stamp(1) and wrench['report age [s]'] == '0.4'
    assert (wrench['generable wrench I_f [N]']
            == first['generable wrench']['generable wrench I_f [N]'])
    for name in FAMILY_STATUS_NAMES[:3]:                    # the cheap ones follow every state
        assert (second[name]['state stamp [s]'] == _stamp(2)
                and second[name]['report age [s]'] == '0.0')
    assert publish(0.95, later, 3)['generable wrench']['state stamp [s]'] == _stamp(1)
    third = publish(1.05, later, 3)['generable wrench']           # 0.05 s past its period
    assert third['state stamp [s]'] == _stamp(3) and third['report age [s]'] == '0.0'
    assert float(third['generable wrench I_f [N]']) == evaluate_wrench(GRIPPER, later).index


def test_the_live_node_publishes_all_seven_statuses(ros):
    rig = Rig(ros)
    seq = swing_sequence(rate_hz=50.0, swings=1)
    core = QuasiStaticSolver(paper_gripper())
    k = int(np.argmax(seq.phase == 2)) + 20
    for i in range(k + 1):
        state = core.solve(float(seq.theta_r[i]), float(seq.theta_l[i]))
        rig.send(joint_state(10**9 + i * 20_000_000, seq.theta_r[i], seq.theta_l[i]))
    stamp = _stamp(10**9 + k * 20_000_000)
    for name in FAMILY_STATUS_NAMES:
        rig.wait_status(name, lambda s, v: v.get('state stamp [s]') == stamp)
    names = [s.name for s in rig.diagnostics[-1].status]
    assert names == [f'stability_node: {n}' for n in (
        'energy well', 'solver', *FAMILY_STATUS_NAMES, 'model residual')]
    for name in ('energy well', 'solver', *FAMILY_STATUS_NAMES, 'model residual'):
        assert rig.status(name).level == OK, (name, rig.status(name).message)
    assert float(rig.values('slip/roll')['slip margin [1]']) == pytest.approx(
        evaluate_slip_roll(GRIPPER, state).slip_margin, rel=1e-9)
    assert float(rig.values('generable wrench')['generable wrench I_f [N]']) == pytest.approx(
        evaluate_wrench(GRIPPER, state).index, rel=1e-9)
    assert float(rig.values('manipulability')['manipulability I_m [1]']) == pytest.approx(
        evaluate_manipulability(GRIPPER, state).index, rel=1e-9)

    # bad family parameters are rejected with a reason, the tasks stay as they were
    config_before = rig.stability.family_config
    for param, reason in ((Parameter('moment_segments', value=1), 'out of range'),
                          (Parameter('external_force', value=[1.0]), '3 finite elements'),
                          (Parameter('finger_stiffness_a', value=-1.0), 'out of range')):
        result = rig.stability.set_parameters([param])[0]
        assert not result.successful and reason in result.reason, result.reason
    assert rig.stability.family_config is config_before
    # a valid change rebuilds the tasks: a heavy object slips
    margin = evaluate_slip_roll(GRIPPER, state).slip_margin
    assert rig.stability.set_parameters(
        [Parameter('object_mass', value=0.1 * margin)])[0].successful
    rig.send_good(3 * 10**9, (float(seq.theta_r[k]), float(seq.theta_l[k])))
    rig.wait_status('slip/roll', lambda s, v: v.get('state stamp [s]') == _stamp(3 * 10**9)
                    and s.level == ERROR)


def test_the_shipped_yaml_gives_the_default_config_rigid_fingers_included(ros_factory):
    yaml = Path(__file__).resolve().parents[1] / 'config' / 'softfinger.yaml'
    ros = ros_factory(['--ros-args', '--params-file', str(yaml)])
    node = ros.add(StabilityNode(context=ros.context))
    assert node.get_parameter('finger_stiffness_alpha').value == math.inf
    assert node.get_parameter('moment_segments').value == 9
    assert node.family_config == FamilyConfig()
    d = node.describe_parameter('tangential_segments')
    assert (d.integer_range[0].from_value, d.integer_range[0].to_value) == (3, 16)
    for spec in parameter_specs.STABILITY_INDEX_PARAMETERS:
        assert '[' in node.describe_parameter(spec.name).description, spec.name
