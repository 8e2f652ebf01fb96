# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Every parameter of every node through the real parameter services, as ``ros2 param`` uses them.

The four console scripts run as processes in one namespace; a client node in this process lists,
gets and sets their parameters with rclpy's AsyncParameterClient (the client ``ros2 param``
uses): the dump-then-load round trip, a valid change of every writable parameter (taking
effect: logged ``name: old -> new``, and for the list parameters in the published values), a
refusal with a reason for bad values, read-only ones refused, the model set on solver_node
only, followed by stability_node and manipulation_node, and a period set at run time changing
the published rate.
"""
import math
from pathlib import Path
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
import pytest
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from sensor_msgs.msg import JointState
from softfinger_ros import contract
from softfinger_ros.logic import parameter_specs
from softfinger_ros.logic.message_conversion import stamp_to_ns
import yaml


BIN = Path(sys.executable).parent
YAML = Path(__file__).resolve().parents[1] / 'config' / 'softfinger.yaml'
NS = '/paramtest'
NODES = (contract.SOLVER_NODE, contract.STABILITY_NODE, contract.MANIPULATION_NODE,
         contract.GRIPPER_SIM)
FOLLOWERS = (contract.STABILITY_NODE, contract.MANIPULATION_NODE)    # of solver_node's model
RCLPY_OWN = {'use_sim_time', 'start_type_description_service'}   # every rclpy node has these
READ_ONLY_OWN = {'start_type_description_service'}
CLOSED = 0.14       # [rad] gripper_sim's joints: a symmetric grasp, theta_obj = 0

# A valid value other than the default for every writable parameter (a new one fails here)
CHANGED = {
    'young_modulus': 350000.0, 'fingertip_radius': 0.021, 'finger_length': 0.052,
    'finger_spacing': 0.071, 'object_width': 0.032, 'object_offset': [0.001, 0.0],
    'right_joint': 'r_joint', 'left_joint': 'l_joint', 'right_sign': -1, 'left_sign': -1,
    'right_offset': 0.1, 'left_offset': -0.1, 'min_angle': -1.0, 'max_angle': 1.0,
    'hardware_id': 'other_gripper', 'frame_id': 'other_base', 'status_period': 0.5,
    'marker_rate': 10.0, 'object_height': 0.04, 'object_depth': 0.02, 'diagnostics_rate': 2.0,
    'stale_timeout': 5.0, 'warn_depth_margin_ratio': 0.3, 'warn_tilt_margin': 0.2,
    'warn_rotational_stiffness': 0.001, 'object_mass': 0.1, 'gravity': [0.0, 0.0, -19.62],
    'external_force': [3.0, 4.0, 0.0], 'external_torque': [0.0, 0.0, 0.01],
    'tau_slip': 50000.0, 'roughness_shear_product': 300000.0, 'torsion_shape_constant': 0.5,
    'tangential_segments': 6, 'moment_segments': 5, 'finger_stiffness_a': 1000.0,
    'finger_stiffness_b': 1000.0, 'finger_stiffness_alpha': 10.0,
    'tangential_stiffness_ratio': 0.5, 'warn_slip_margin': 3.0, 'warn_roll_margin': 2.0,
    'warn_manipulability': 0.3, 'warn_wrench_load_ratio': 2.0, 'wrench_period': 1.0,
    'max_joint_velocity': 0.3, 'max_step': 0.005, 'joint_tolerance': 0.03,
    'divergence_timeout': 2.0, 'joint_state_timeout': 1.5, 'joint_state_rate': 200.0,
    'goal_tolerance_force': 1.0, 'goal_tolerance_yaw': 0.003, 'goal_time': 2.0,
    'pose_frame_id': 'camera_base', 'marker_offset': [0.001, 0.0, 0.1],
    'right_wrench_frame': 'right_sensor', 'left_wrench_frame': 'left_sensor',
    'right_wrench_axis': '-x', 'left_wrench_axis': '+y', 'use_effort': True,
    'right_effort_scale': 2.0, 'left_effort_scale': -1.0, 'stamp_tolerance': 0.01,
    'residual_window': 2.0, 'residual_warn_orientation': 0.02, 'residual_error_orientation': 0.06,
    'residual_warn_position': 0.002, 'residual_error_position': 0.004,
    'residual_warn_force': 2.0, 'residual_error_force': 4.0, 'residual_warn_torque': 0.1,
    'residual_error_torque': 0.2, 'publish_tf': False, 'object_frame_id': 'held_object',
}
# Values each node's own checks refuse (beyond the type and range every descriptor enforces)
SEMANTIC = {
    'object_offset': [([0.001], '2 elements'), ([9.0, 0.0], 'within +-5 m')],
    'right_joint': [('left_finger_joint', 'both'), ('', 'must not be empty')],
    'left_joint': [('right_finger_joint', 'both')],
    'min_angle': [(2.0, 'min_angle < max_angle')],
    'frame_id': [('', 'frame_id must not be empty')],
    'object_frame_id': [('', 'object_frame_id must not be empty'), ('gripper_base', 'frame_id')],
    'gravity': [([0.0, -9.81], '3'), ([math.nan, 0.0, 0.0], 'finite')],
    'external_force': [([0.0, 0.0], '3')],
    'external_torque': [([math.inf, 0.0, 0.0], 'finite')],
    'marker_offset': [([0.0], '3 finite elements')],
    'right_wrench_axis': [('+w', 'must be one of')],
    'left_wrench_axis': [('+w', 'must be one of')],
    'right_effort_scale': [(0.0, 'non-zero')],
    'residual_warn_force': [(5.0, 'must not exceed residual_error_force')],
}


def _wrong_type(value):
    """Return a value of another parameter type than ``value``'s."""
    return 1.5 if isinstance(value, (str, int, list)) and not isinstance(value, float) else 'x'


def _outside(spec):
    """Return a value outside the spec's range (None without a range)."""
    if spec.range is None:
        return None
    low, high, *_ = spec.range
    if isinstance(spec.default, int):
        return high + 2
    return -1.0 if low >= 0.0 else 2.0 * high


class Service:
    """Synchronous calls of one node's parameter services."""

    def __init__(self, ros, client_node, node_name):
        self.ros = ros
        self.name = f'{NS}/{node_name}'
        self.client = AsyncParameterClient(client_node, self.name)
        assert self.client.wait_for_services(timeout_sec=60.0), self.name

    def result(self, future):
        assert self.ros.spin_until(future.done, timeout=30.0), 'no answer'
        return future.result()

    def names(self):
        return list(self.result(self.client.list_parameters()).result.names)

    def get(self, names):
        values = self.result(self.client.get_parameters(names)).values
        assert len(values) == len(names), (self.name, names)
        return {n: parameter_value_to_python(v) for n, v in zip(names, values)}

    def set_each(self, parameters):
        """Set each parameter on its own (SetParameters, as ros2 param set and load do)."""
        return self.result(self.client.set_parameters(parameters)).results

    def set_one(self, name, value):
        [result] = self.set_each([Parameter(name, value=value)])
        return result


class Process:
    def __init__(self, tmp_path, name, *args):
        self.name = name
        self.log = tmp_path / f'{name}.log'
        self.file = self.log.open('w')
        self.popen = subprocess.Popen([str(BIN / name), '--ros-args', '-r', f'__ns:={NS}',
                                       '--params-file', str(YAML), *args],
                                      stdout=subprocess.DEVNULL, stderr=self.file)

    def text(self):
        return self.log.read_text()

    def stop(self):
        if self.popen.poll() is None:
            self.popen.terminate()
            try:
                self.popen.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
        self.file.close()


@pytest.fixture(scope='module')
def rig(tmp_path_factory):
    from conftest import RosHarness
    tmp_path = tmp_path_factory.mktemp('parameter_service')
    processes = {name: Process(tmp_path, name) for name in NODES[:3]}
    processes[contract.GRIPPER_SIM] = Process(
        tmp_path, contract.GRIPPER_SIM, '-p', f'initial_positions:=[{CLOSED}, {CLOSED}]')
    ros = RosHarness()
    try:
        client = ros.node('parameter_client')
        services = {name: Service(ros, client, name) for name in NODES}
        yield ros, client, services, processes
    finally:
        ros.close()
        for process in processes.values():
            process.stop()


def _specs(node_name):
    return {spec.name: spec for spec in parameter_specs.NODE_PARAMETERS[node_name]}


def _read_only(node_name):
    return {n for n, s in _specs(node_name).items() if s.read_only} | READ_ONLY_OWN


def _same(a, b):
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a)
                      and math.isnan(b))


def _wait_followed(ros, services, name, value):
    def followed():
        return all(services[n].get([name])[name] == value for n in FOLLOWERS)
    return ros.spin_until(followed, timeout=30.0)


@pytest.mark.parametrize('node_name', NODES)
def test_dump_then_load_sets_every_writable_parameter_and_refuses_the_read_only(
        rig, node_name, tmp_path):
    ros, _, services, _ = rig
    service = services[node_name]
    names = sorted(service.names())
    assert set(names) == set(_specs(node_name)) | RCLPY_OWN        # what -h and the docs list
    before = service.get(names)
    dump = tmp_path / 'dump.yaml'          # as ros2 param dump writes it, and ros2 param load
    dump.write_text(yaml.dump({service.name: {'ros__parameters': before}},
                              default_flow_style=False))
    results = service.result(service.client.load_parameter_file(str(dump))).results
    assert len(results) == len(names)
    for name, result in zip(names, results):
        if name in _read_only(node_name):
            assert not result.successful and 'read-only' in result.reason, (name, result)
        else:
            assert result.successful, (name, result.reason)
    after = service.get(names)
    assert all(_same(after[n], before[n]) for n in names), (before, after)


@pytest.mark.parametrize('node_name', NODES)
def test_read_only_parameters_are_refused_with_the_reason(rig, node_name):
    _, _, services, _ = rig
    service = services[node_name]
    for name in sorted(_read_only(node_name) - READ_ONLY_OWN):
        value = service.get([name])[name]
        other = [0.2, 0.2] if name == 'initial_positions' else (
            ['extra'] if name == 'extra_joints' else (
                value + 1 if isinstance(value, int) else f'{value}_other'))
        result = service.set_one(name, other)
        assert not result.successful and 'read-only' in result.reason, (name, result)
        assert service.get([name])[name] == value


@pytest.mark.parametrize('node_name', NODES)
def test_bad_values_are_refused_with_a_reason_and_change_nothing(rig, node_name):
    _, _, services, _ = rig
    service = services[node_name]
    for name, spec in _specs(node_name).items():
        if spec.read_only:
            continue
        before = service.get([name])[name]
        bad = [(_wrong_type(spec.default if spec.default is not None else []),
                'Wrong parameter type')]
        if _outside(spec) is not None:
            bad.append((_outside(spec), 'out of range'))
        if not (node_name in FOLLOWERS and name in parameter_specs.FOLLOWED_NAMES):
            bad += SEMANTIC.get(name, [])
        for value, reason in bad:
            result = service.set_one(name, value)
            assert not result.successful and result.reason and reason in result.reason, (
                name, value, result)
            assert _same(service.get([name])[name], before), name


def test_the_model_is_set_on_solver_node_and_the_others_follow(rig):
    """``ros2 param set /paramtest/solver_node object_width 0.032``: no model mismatch."""
    ros, client, services, processes = rig
    diagnostics = []
    client.create_subscription(DiagnosticArray, contract.DIAGNOSTICS, diagnostics.append, 100)
    solver = services[contract.SOLVER_NODE]
    assert solver.set_one('object_width', 0.032).successful
    assert _wait_followed(ros, services, 'object_width', 0.032)
    # a follower refuses a change of its own, naming the solver; its value stays the solver's
    for follower in FOLLOWERS:
        result = services[follower].set_one('object_width', 0.04)
        assert not result.successful, follower
        assert f'follows {NS}/solver_node' in result.reason, result.reason
        assert services[follower].get(['object_width'])['object_width'] == 0.032
        assert services[follower].set_one('object_width', 0.032).successful     # no change
    # stability_node's solver status: the same model, at its next judgement and ever since
    # (one published before it heard solver_status has no verdict yet: waited past)
    name = f'{NS.lstrip("/")}/stability_node: solver'

    def judged():
        return [s for a in diagnostics for s in a.status if s.name == name
                and any(kv.key == 'model matches solver' for kv in s.values)]
    assert ros.spin_until(lambda: judged(), timeout=30.0), diagnostics[-1:]
    statuses = [s for a in diagnostics for s in a.status if s.name == name]
    assert all('different model' not in s.message for s in statuses)
    values = {kv.key: kv.value for kv in judged()[-1].values}
    assert values.get('model matches solver') == 'true', judged()[-1]
    assert solver.set_one('object_width', 0.03).successful
    assert _wait_followed(ros, services, 'object_width', 0.03)
    for node_name in (contract.SOLVER_NODE, contract.STABILITY_NODE,
                      contract.MANIPULATION_NODE):
        text = processes[node_name].text()
        suffix = '' if node_name == contract.SOLVER_NODE else f' (following {NS}/solver_node)'
        assert f'object_width: 0.03 -> 0.032{suffix}' in text, (node_name, text[-2000:])
        assert f'object_width: 0.032 -> 0.03{suffix}' in text, node_name


@pytest.mark.parametrize('node_name', NODES)
def test_every_writable_parameter_takes_a_new_value_and_logs_it(rig, node_name):
    ros, _, services, processes = rig
    service = services[node_name]
    for name, spec in _specs(node_name).items():
        if spec.read_only or (node_name in FOLLOWERS
                              and name in parameter_specs.FOLLOWED_NAMES):
            continue            # followed parameters: set on the solver (test above, and here)
        before = service.get([name])[name]
        result = service.set_one(name, CHANGED[name])
        assert result.successful, (name, result.reason)
        assert service.get([name])[name] == CHANGED[name]
        if node_name == contract.SOLVER_NODE and name in parameter_specs.FOLLOWED_NAMES:
            assert _wait_followed(ros, services, name, CHANGED[name]), name
        assert service.set_one(name, before).successful
        if node_name == contract.SOLVER_NODE and name in parameter_specs.FOLLOWED_NAMES:
            assert _wait_followed(ros, services, name, before), name
        shown = parameter_specs.changes_text({name: before}, {name: CHANGED[name]})[0]
        deadline = time.monotonic() + 30.0     # the node's log reaches its file
        while shown not in processes[node_name].text() and time.monotonic() < deadline:
            ros.spin_until(lambda: False, timeout=0.05)
        assert shown in processes[node_name].text(), (node_name, shown)


def _latest(ros, messages, predicate, timeout=30.0):
    count = len(messages)
    assert ros.spin_until(lambda: any(predicate(m) for m in messages[count:]), timeout)
    return next(m for m in reversed(messages[count:]) if predicate(m))


def test_a_double_array_set_at_run_time_is_what_the_nodes_compute_with(rig):
    """object_offset moves object_pose; gravity and external_force set the load of I_f."""
    ros, client, services, _ = rig
    poses, diagnostics = [], []
    client.create_subscription(PoseStamped, f'{NS}/{contract.OBJECT_POSE}', poses.append, 100)
    client.create_subscription(DiagnosticArray, contract.DIAGNOSTICS, diagnostics.append, 100)
    solver, stability = services[contract.SOLVER_NODE], services[contract.STABILITY_NODE]
    before = _latest(ros, poses, lambda m: True).pose.position
    assert solver.set_one('object_offset', [0.001, 0.0]).successful
    after = _latest(ros, poses, lambda m: abs(m.pose.position.x - before.x) > 5e-4).pose.position
    # a symmetric grasp: theta_obj = 0, so the offset along the left face's normal is along x
    assert (after.x - before.x, after.y - before.y) == pytest.approx((0.001, 0.0), abs=1e-9)
    assert solver.set_one('object_offset', [0.0, 0.0]).successful

    def load(array):
        for status in array.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name.endswith('generable wrench') and 'load force [N]' in values:
                return float(values['load force [N]'])
        return None
    assert load(_latest(ros, diagnostics, lambda a: load(a) is not None)) == pytest.approx(
        0.05 * 9.81, rel=1e-9)                       # m |g| with the shipped values
    for name in ('gravity', 'external_force'):
        assert stability.set_one(name, CHANGED[name]).successful
    expected = 0.05 * 19.62 + 5.0                    # m |g| + |F_ext|: |(3, 4, 0)| = 5 N
    latest = _latest(ros, diagnostics, lambda a: load(a) is not None
                     and abs(load(a) - expected) < 1e-6)
    assert load(latest) == pytest.approx(expected, rel=1e-9)
    for name in ('gravity', 'external_force'):
        assert stability.set_one(name, _specs(contract.STABILITY_NODE)[name].default).successful


@pytest.mark.parametrize('node_name, old, new', [
    (contract.STABILITY_NODE, 'publish_rate', 'diagnostics_rate'),
    (contract.MANIPULATION_NODE, 'publish_rate', 'diagnostics_rate'),
    (contract.GRIPPER_SIM, 'publish_rate', 'joint_state_rate'),
])
def test_a_renamed_parameter_is_refused_at_start_up_with_a_hint(node_name, old, new):
    run = subprocess.run([str(BIN / node_name), '--ros-args', '-p', f'{old}:=2.0'],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 1, run.stderr
    assert run.stderr.count('\n') == 1 and run.stderr.startswith(f'{node_name}: error: ')
    assert f'parameter {old} of {node_name} is now called {new}' in run.stderr


def _median_interval(ros, stamps, since, count=8, timeout=30.0):
    """Return the median interval [s] of the first count + 1 stamps after ``since``, or None."""
    def after():
        return [t for t in stamps if t > since][:count + 1]
    if not ros.spin_until(lambda: len(after()) >= count + 1, timeout):
        return None
    times = after()
    return sorted(b - a for a, b in zip(times, times[1:]))[count // 2]


@pytest.mark.parametrize('node_name, name, values, period', [
    (contract.GRIPPER_SIM, 'joint_state_rate', (10.0, 50.0), lambda v: 1.0 / v),
    (contract.SOLVER_NODE, 'status_period', (0.1, 1.0), lambda v: v),
    (contract.STABILITY_NODE, 'diagnostics_rate', (10.0, 1.0), lambda v: 1.0 / v),
    (contract.MANIPULATION_NODE, 'diagnostics_rate', (10.0, 1.0), lambda v: 1.0 / v),
])
def test_a_period_set_at_run_time_changes_the_published_rate(rig, node_name, name, values,
                                                             period):
    """
    The timer's period is set in place (``timer_period_ns``) and counts from the change.

    Intervals are timed by the messages' header stamps (the publisher's clock, the system time of
    this host), not by their arrival, and only between stamps after the change was answered: a
    test process held up under load receives a backlog at once, stamped before the change.
    """
    ros, client, services, _ = rig
    service = services[node_name]
    stamps = []

    def arrived(msg):
        stamps.append(stamp_to_ns(msg.header.stamp) * 1e-9)

    def diagnostics(array):
        if any(s.name.startswith(f'{NS[1:]}/{node_name}: ') for s in array.status):
            arrived(array)
    topic, msg_type, callback = {
        contract.GRIPPER_SIM: (f'{NS}/{contract.JOINT_STATES}', JointState, arrived),
        contract.SOLVER_NODE: (f'{NS}/{contract.SOLVER_STATUS}', DiagnosticArray, arrived),
    }.get(node_name, (contract.DIAGNOSTICS, DiagnosticArray, diagnostics))
    subscription = client.create_subscription(msg_type, topic, callback, 100)
    before = service.get([name])[name]
    try:
        for value in values:
            assert service.set_one(name, value).successful
            changed = time.time()       # the change is made: later stamps are at the new rate
            count = 8 if period(value) < 0.5 else 3
            interval = _median_interval(ros, stamps, changed, count)
            assert interval is not None, (node_name, name, value)
            assert interval == pytest.approx(period(value), rel=0.5), (node_name, name, value)
    finally:
        assert service.set_one(name, before).successful
        client.destroy_subscription(subscription)
