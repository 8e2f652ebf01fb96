# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
stability_node: REP-107 statuses and the task plug-in mechanism.

Levels, STALE after the timeout, values equal to the core's Hessian for the state the solver
published.
"""
import math
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
import pytest
from rclpy.parameter import Parameter
from softfinger_ros.core.energy_well import energy_well
from softfinger_ros.core.gripper import GraspStatus, QuasiStaticSolver
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.core.swing import swing_sequence
from softfinger_ros.logic.solver_statuses import energy_well_status, EnergyWellThresholds
from softfinger_ros.logic.status_reporting import (CheckReport, ERROR, EvaluationContext, OK,
                                                   STALE, StatusCheck, StatusReporter, WARN)
from softfinger_ros.nodes.solver_node import SolverNode
from softfinger_ros.nodes.stability_node import StabilityNode
from test_nodes_bad_input import Rig
from test_nodes_solver import joint_state


R = math.radians


def _floats(values, *keys):
    return [float(values[k]) for k in keys]


def test_status_names_levels_hardware_id_and_hessian_values(ros):
    rig = Rig(ros)
    seq = swing_sequence(rate_hz=50.0, swings=1)
    core = QuasiStaticSolver(paper_gripper())
    k = int(np.argmax(seq.phase == 2)) + 20          # well inside phase 2: tilted, d_l > d_r
    for i in range(k + 1):
        state = core.solve(float(seq.theta_r[i]), float(seq.theta_l[i]))
        rig.send(joint_state(10**9 + i * 20_000_000, seq.theta_r[i], seq.theta_l[i]))
    assert state.status is GraspStatus.OK and state.d_l > state.d_r
    stamp = 10**9 + k * 20_000_000
    rig.wait_status('energy well', lambda s, v: v.get(
        'state stamp [s]') == f'{stamp // 10**9}.{stamp % 10**9:09d}')

    array = rig.diagnostics[-1]
    names = [s.name for s in array.status]
    assert names[:2] == ['stability_node: energy well', 'stability_node: solver']
    for s in array.status:
        assert isinstance(s.level, bytes) and s.hardware_id == 'softfinger_gripper'
        assert all(isinstance(kv.value, str) for kv in s.values)
    well_status = rig.status('energy well')
    assert well_status.level == OK and well_status.message == 'stable local minimum'
    v = rig.values('energy well')
    # independent values: finite differences of eq. 27 and of its reduced form U*(theta_obj)
    # (docs/model.md), written out here; the margins from their definitions (a - d, and the tilt
    # limit atan((a - d) / sqrt(2ad - d^2)) less |phi|)
    gripper = paper_gripper()
    a, young = gripper.fingertip.radius, gripper.fingertip.young_modulus
    tr, tl, length = state.theta_r, state.theta_l, gripper.finger_length
    dx = gripper.finger_spacing - length * (math.sin(tr) + math.sin(tl))
    dy = length * (math.cos(tr) - math.cos(tl))

    def depth(theta):
        return 2 * a + gripper.object_width - dx * math.cos(theta) - dy * math.sin(theta)

    def energy(x):
        d_r, theta = x
        return math.pi * young / 3 * (d_r ** 3 / math.cos(theta - tr) ** 2
                                      + (depth(theta) - d_r) ** 3 / math.cos(theta + tl) ** 2)

    def reduced(theta):
        return (math.pi * young / 3 * depth(theta) ** 3
                / (math.cos(theta - tr) + math.cos(theta + tl)) ** 2)

    def hessian(steps):
        x, h = np.array([state.d_r, state.theta_obj]), np.zeros((2, 2))
        for i, j in np.ndindex(2, 2):
            e_i, e_j = np.eye(2)[i] * steps[i], np.eye(2)[j] * steps[j]
            h[i, j] = (energy(x + e_i + e_j) - energy(x + e_i - e_j) - energy(x - e_i + e_j)
                       + energy(x - e_i - e_j)) / (4 * steps[i] * steps[j])
        return h
    h = (4 * hessian([5e-7, 5e-5]) - hessian([1e-6, 1e-4])) / 3            # Richardson
    assert _floats(v, 'hessian d_r d_r [N/m]', 'hessian d_r theta_obj [N/rad]',
                   'hessian theta_obj theta_obj [N m/rad^2]') == pytest.approx(
        [h[0, 0], h[0, 1], h[1, 1]], rel=1e-6)
    assert _floats(v, 'hessian eigenvalue min [SI]',
                   'hessian eigenvalue max [SI]') == pytest.approx(
        list(np.linalg.eigvalsh(h)), rel=1e-6)
    step, th = 1e-4, state.theta_obj
    assert float(v['rotational stiffness [N m/rad]']) == pytest.approx(
        (reduced(th + step) - 2 * reduced(th) + reduced(th - step)) / step ** 2, rel=1e-6)
    assert float(v['normal stiffness [N/m]']) == pytest.approx(h[0, 0], rel=1e-6)
    assert _floats(v, 'depth margin right [m]',
                   'depth margin left [m]') == pytest.approx([a - state.d_r, a - state.d_l])
    limits = [math.atan((a - d) / math.sqrt(2 * a * d - d * d)) for d in (state.d_r, state.d_l)]
    assert _floats(v, 'tilt margin right [rad]', 'tilt margin left [rad]') == pytest.approx(
        [limits[0] - abs(th - tr), limits[1] - abs(th + tl)])
    assert v['minimum exists'] == 'true'
    assert float(v['energy [J]']) == pytest.approx(state.energy, rel=1e-9)
    assert 'evaluation time [ms]' in v
    # counters follow with the solver_status heartbeat (status_period)
    rig.wait_status('energy well', lambda s, v: v.get('solver inputs received') == str(k + 1))
    v = rig.values('energy well')
    assert float(v['hessian d_r d_r [N/m]']) == pytest.approx(h[0, 0], rel=1e-6)
    assert 'evaluation time [ms]' in v
    solver_values = rig.values('solver')
    assert solver_values['model matches solver'] == 'true'
    assert solver_values['inputs received'] == str(k + 1)


def test_stale_before_data_and_after_the_timeout(ros):
    solver = ros.add(SolverNode(context=ros.context))
    stability = ros.add(StabilityNode(context=ros.context, parameter_overrides=[
        Parameter('diagnostics_rate', value=20.0), Parameter('stale_timeout', value=0.5)]))
    driver = ros.node('driver')
    from sensor_msgs.msg import JointState
    pub = driver.create_publisher(JointState, 'joint_states', 10)
    diags = []
    sub = driver.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 50)
    ros.wait_matched(pub, sub, solver.grasp_pub, *stability.subscriptions, *solver.subscriptions)

    def status(task):
        for a in reversed(diags):
            for s in a.status:
                if s.name == f'stability_node: {task}':
                    return s
        return None

    def level(task):
        s = status(task)
        return None if s is None else s.level

    assert ros.spin_until(lambda: level('energy well') is not None)
    assert level('energy well') == STALE              # nothing solved yet
    assert status('energy well').message == 'no solver output yet'
    pub.publish(joint_state(1, R(10.0), R(10.0)))
    assert ros.spin_until(lambda: level('energy well') == OK and level('solver') == OK)
    # the driver stops: after stale_timeout both statuses go STALE
    assert ros.spin_until(lambda: level('energy well') == STALE and level('solver') == STALE,
                          timeout=5.0)
    assert status('energy well').message.startswith('no solver output for ')
    pub.publish(joint_state(2, R(10.0), R(10.0)))
    assert ros.spin_until(lambda: level('energy well') == OK)


def test_stability_node_follows_the_solvers_model(ros):
    solver = ros.add(SolverNode(context=ros.context, parameter_overrides=[
        Parameter('young_modulus', value=0.5e6)]))
    stability = ros.add(StabilityNode(context=ros.context, parameter_overrides=[
        Parameter('diagnostics_rate', value=20.0), Parameter('stale_timeout', value=60.0)]))
    driver = ros.node('driver')
    diags = []
    sub = driver.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 50)
    from sensor_msgs.msg import JointState
    pub = driver.create_publisher(JointState, 'joint_states', 10)
    ros.wait_matched(sub, pub, solver.status_pub, *stability.subscriptions, *solver.subscriptions)
    pub.publish(joint_state(1, R(10.0), R(10.0)))

    def solver_status():
        for a in reversed(diags):
            for s in a.status:
                if s.name == 'stability_node: solver':
                    return s
    # the start-up value 304000 is replaced by the solver's at once: never a model mismatch
    ok = ros.spin_until(lambda: solver_status() is not None and solver_status().level == OK)
    assert ok, (solver_status(), [(s.level, s.message) for a in diags[-3:] for s in a.status])
    assert stability.get_parameter('young_modulus').value == 0.5e6
    assert stability.gripper.fingertip.young_modulus == 0.5e6
    assert all(s.level != ERROR for a in diags for s in a.status if s.name.endswith('solver'))
    assert {kv.key: kv.value for kv in solver_status().values}['model matches solver'] == 'true'
    # the model is set on the solver only: a change here is refused, naming the solver
    result = stability.set_parameters([Parameter('young_modulus', value=0.4e6)])[0]
    assert not result.successful and 'follows /solver_node' in result.reason
    assert 'ros2 param set /solver_node young_modulus' in result.reason
    assert stability.set_parameters([Parameter('young_modulus', value=0.5e6)])[0].successful
    # ... and a change on the solver reaches it
    assert solver.set_parameters([Parameter('object_width', value=0.032)])[0].successful
    assert ros.spin_until(lambda: stability.get_parameter('object_width').value == 0.032)
    assert stability.gripper.object_width == 0.032


def test_a_solver_status_of_another_model_without_its_values_is_an_error(ros):
    from softfinger_ros.logic.status_reporting import CheckReport, make_status
    stability = ros.add(StabilityNode(
        context=ros.context, namespace='/other', parameter_overrides=[
            Parameter('diagnostics_rate', value=20.0), Parameter('stale_timeout', value=60.0)]))
    foreign = ros.node('foreign')
    latched = next(s.qos_profile for s in stability.subscriptions
                   if s.topic_name == '/other/solver_status')
    status_pub = foreign.create_publisher(DiagnosticArray, '/other/solver_status', latched)
    diags = []
    sub = foreign.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 50)
    ros.wait_matched(status_pub, sub)
    for inputs in (1, 2):        # progress: the solver is alive, not STALE
        report = CheckReport().add('last input case', 'OK').add('inputs received', inputs)
        status_pub.publish(DiagnosticArray(status=[make_status(
            'other/solver_node: solver', 'h', report.add('model', 'E=1.0 a=2.0'))]))
        assert ros.spin_until(
            lambda: stability.solver_values.get('inputs received') == str(inputs))

    def solver_status():
        return next((s for a in reversed(diags) for s in a.status
                     if s.name == 'other/stability_node: solver'), None)
    assert ros.spin_until(lambda: solver_status() is not None and solver_status().level == ERROR)
    assert 'different model' in solver_status().message
    assert stability.get_parameter('young_modulus').value == 304000.0     # nothing to follow


def test_energy_well_levels_node_free():
    g = paper_gripper()
    s = QuasiStaticSolver(g)
    ok = s.solve(R(10.0), R(10.0))
    status = energy_well_status(g, ok, {'no contact': 2}, EnergyWellThresholds(),
                                'stability_node: energy well', 'hw')
    assert isinstance(
        status, DiagnosticStatus) and status.level == OK and status.hardware_id == 'hw'
    assert {kv.key: kv.value for kv in status.values}['solver no contact'] == '2'
    # tighter thresholds: the same state is close to the validity limit -> WARN
    strict = EnergyWellThresholds(depth_margin_ratio=0.99)
    assert energy_well_status(g, ok, None, strict, 'n', 'hw').level == WARN
    assert energy_well_status(g, ok, None, EnergyWellThresholds(rotational_stiffness=1e3),
                              'n', 'hw').level == WARN
    s.reset()
    ood = s.solve(R(20.0), R(20.0))
    assert ood.status is GraspStatus.OUT_OF_DOMAIN
    out = energy_well_status(g, ood, None, EnergyWellThresholds(), 'n', 'hw')
    assert out.level == ERROR
    values = {kv.key: kv.value for kv in out.values}
    assert float(values['hessian d_r d_r [N/m]']) == pytest.approx(g.energy_hessian(ood)[0, 0])
    assert energy_well(g, ood).within_domain is False
    assert energy_well_status(g, None, None, EnergyWellThresholds(), 'n', 'hw').level == STALE


def test_task_plugins_rate_limit_timing_and_isolation():
    now = [0.0]
    calls = []

    def heavy(ctx):
        calls.append(now[0])
        return CheckReport(WARN, 'heavy').add('value [m]', 0.5)

    def broken(ctx):
        raise RuntimeError('boom')

    updater = StatusReporter('stability_node', 'hw', clock=lambda: now[0])
    updater.add(StatusCheck('heavy', heavy, min_period=1.0))
    updater.add(StatusCheck('broken', broken))
    updater.add(StatusCheck('independent', lambda ctx: CheckReport(OK, 'fine'), needs_state=False))
    with pytest.raises(ValueError):
        updater.add(StatusCheck('heavy', heavy))
    ctx = EvaluationContext(gripper=paper_gripper())
    for t in (0.0, 0.3, 0.95, 1.05, 1.5, 2.1):         # 0.05 s or more from each period's end
        now[0] = t
        statuses = updater.evaluate(ctx)
    assert calls == [0.0, 1.05, 2.1]                    # at most once per min_period
    by_name = {s.name: s for s in statuses}
    assert set(by_name) == {'stability_node: heavy', 'stability_node: broken',
                            'stability_node: independent'}
    heavy_values = {kv.key: kv.value for kv in by_name['stability_node: heavy'].values}
    assert heavy_values['value [m]'] == '0.5' and 'evaluation time [ms]' in heavy_values
    assert by_name['stability_node: broken'].level == ERROR
    assert 'boom' in by_name['stability_node: broken'].message
    ctx.stale, ctx.silence = True, 9.0
    statuses = {s.name: s for s in updater.evaluate(ctx)}
    assert statuses['stability_node: heavy'].level == STALE
    assert statuses['stability_node: independent'].level == OK


def test_a_change_outside_the_model_keeps_the_last_state(ros):
    """
    A threshold or rate change re-evaluates the last grasp_state.

    A model change drops it.
    """
    rig = Rig(ros)
    rig.send_good(10**9)
    rig.wait_status('energy well', lambda s, v: s.level == OK)
    assert rig.stability.latest is not None
    assert rig.stability.set_parameters([
        Parameter('diagnostics_rate', value=25.0),
        Parameter('warn_depth_margin_ratio', value=0.99)])[0].successful
    assert rig.stability.latest is not None
    rig.wait_status('energy well', lambda s, v: s.level == WARN and 'compressed' in s.message
                    and v.get('state stamp [s]') == '1.000000000')
    # the model is set on the solver; the stability node follows it and drops the last state
    assert rig.solver.set_parameters([Parameter('finger_length', value=0.052)])[0].successful
    assert rig.ros.spin_until(lambda: rig.stability.gripper.finger_length == 0.052)
    assert rig.stability.latest is None


def _status_values(diags, name):
    """Return the latest (status, {key: value}) named ``name`` in the arrays ``diags``."""
    for array in reversed(diags):
        for s in array.status:
            if s.name == name:
                return s, {kv.key: kv.value for kv in s.values}
    return None, {}


def test_stability_node_fed_only_grasp_state_gives_its_statuses(ros):
    """Through DDS, the console script: a GraspState alone is the state every family evaluates."""
    from softfinger_msgs.msg import GraspState as GraspStateMsg
    from softfinger_ros.core.joint_statics import joint_torques
    from softfinger_ros.logic.grasp_state_message import grasp_state_bytes
    from test_bag_live import BIN, Proc

    g = paper_gripper()
    core = QuasiStaticSolver(g)
    state = core.solve(R(12.0), R(4.0))          # tilted: theta_obj, d_r != d_l
    assert state.status is GraspStatus.OK and abs(state.theta_obj) > 1e-3
    node = Proc(BIN / 'stability_node', '--ros-args', '-r', '__ns:=/only', '-p',
                'diagnostics_rate:=20.0', '-p', 'stale_timeout:=60.0')
    try:
        probe = ros.node('probe')
        diags = []
        probe.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 100)
        pub = probe.create_publisher(GraspStateMsg, '/only/grasp_state', 10)
        ros.wait_matched(pub, timeout=60.0)
        # nothing else is fed (no joint_states, no solver), and no other solver output is read
        for topic in ('/only/object_pose', '/only/fingertip_displacements',
                      '/only/potential_energy'):
            assert probe.get_subscriptions_info_by_topic(topic) == [], topic
        pub.publish(grasp_state_bytes(state, joint_torques(g, state), 5 * 10**9 + 17,
                                      'gripper_base'))

        def well():
            return _status_values(diags, 'only/stability_node: energy well')
        assert ros.spin_until(lambda: well()[1].get('state stamp [s]') == '5.000000017', 60.0), \
            well()
        status, v = well()
        assert status.level == OK and status.message == 'stable local minimum'
        assert v['theta_obj [rad]'] == repr(state.theta_obj)      # the solver's, exactly
        assert (float(v['theta_r [rad]']), float(v['theta_l [rad]'])) == (R(12.0), R(4.0))
        assert float(v['energy [J]']) == state.energy
        expected = energy_well(g, state)
        assert float(v['rotational stiffness [N m/rad]']) == pytest.approx(
            expected.rotational_stiffness, rel=1e-9)
        assert float(v['rotational stiffness [N m/rad]']) == pytest.approx(
            state.rotational_stiffness, rel=1e-9)
        assert float(v['hessian d_r d_r [N/m]']) == pytest.approx(expected.hessian[0, 0],
                                                                  rel=1e-9)
        for family in ('contact stiffness', 'slip/roll', 'manipulability', 'generable wrench'):
            s, values = _status_values(diags, f'only/stability_node: {family}')
            assert s is not None and s.level == OK, (family, s)
            assert values['state stamp [s]'] == '5.000000017', family
        # a later input without a minimum: the statuses say so, with the solver's NaN values
        core.reset()
        lost = core.solve(0.0, R(56.0))
        assert lost.status is GraspStatus.NO_MINIMUM
        pub.publish(grasp_state_bytes(lost, joint_torques(g, lost), 6 * 10**9, 'gripper_base'))
        assert ros.spin_until(lambda: well()[1].get('state stamp [s]') == '6.000000000', 60.0)
        status, v = well()
        assert status.level == ERROR and 'no local minimum' in status.message
        assert v['grasp status'] == 'no_minimum' and v['d_r [m]'] == 'nan'
        s, _ = _status_values(diags, 'only/stability_node: contact stiffness')
        assert s.level == ERROR
    finally:
        assert node.stop() == 0


def test_a_held_up_stability_node_never_calls_the_solver_silent(ros):
    """
    stability_node held up for 1.5 s (not spun) while grasp states arrive: never STALE.

    On waking its timer runs before the grasp states waiting in its queue (rclpy takes a node's
    timers first); that tick is passed over. Silence after it is still STALE.
    """
    from softfinger_msgs.msg import GraspState as GraspStateMsg
    from softfinger_ros.core.joint_statics import joint_torques
    from softfinger_ros.logic.grasp_state_message import grasp_state_bytes

    g = paper_gripper()
    state = QuasiStaticSolver(g).solve(R(10.0), R(10.0))
    ros.add(StabilityNode(context=ros.context, parameter_overrides=[
        Parameter('diagnostics_rate', value=20.0), Parameter('stale_timeout', value=1.0)]))
    probe = ros.node('probe')
    diags = []
    sub = probe.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 100)
    pub = probe.create_publisher(GraspStateMsg, 'grasp_state', 10)
    ros.wait_matched(pub, sub)
    sent = []

    def feed():                         # one grasp state, as solver_node publishes it
        sent.append(len(sent) + 1)
        pub.publish(grasp_state_bytes(state, joint_torques(g, state), sent[-1] * 10**7,
                                      'gripper_base'))

    def levels(since):
        return [s.level for a in diags[since:] for s in a.status
                if s.name == 'stability_node: energy well']

    feed()
    assert ros.spin_until(lambda: OK in levels(0))
    for _ in range(75):                 # 1.5 s at 50 Hz, the node not spun
        feed()
        time.sleep(0.02)
    woke = len(diags)
    ros.spin_until(lambda: feed() and False, 0.5)       # it wakes; the grasp states go on
    assert OK in levels(woke) and STALE not in levels(woke), levels(woke)
    silent = len(diags)                 # nothing more is fed: STALE after stale_timeout
    assert ros.spin_until(lambda: STALE in levels(silent), 5.0)
