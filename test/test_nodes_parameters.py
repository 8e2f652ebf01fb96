# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Parameters: the shipped YAML loads into both nodes.

Invalid values are rejected with a reason, valid changes take effect atomically.
"""
import math
from pathlib import Path

import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from softfinger_ros.core import paper_parameters
from softfinger_ros.core.fingertip import HemisphericalFingertip
from softfinger_ros.core.gripper import QuasiStaticSolver, TwoFingerGripper
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.logic import parameter_specs
from softfinger_ros.logic.message_conversion import stamp_to_ns
from softfinger_ros.nodes.solver_node import SolverNode
from softfinger_ros.nodes.stability_node import StabilityNode
from test_nodes_solver import joint_state, Recorder


YAML = Path(__file__).resolve().parents[1] / 'config' / 'softfinger.yaml'
R = math.radians


def test_shipped_yaml_loads_the_papers_values_into_both_nodes(ros_factory):
    ros = ros_factory(['--ros-args', '--params-file', str(YAML)])
    solver = ros.add(SolverNode(context=ros.context))
    stability = ros.add(StabilityNode(context=ros.context))
    for node in (solver, stability):
        got = {n: node.get_parameter(n).value for n in
               ('young_modulus', 'fingertip_radius', 'finger_length', 'finger_spacing',
                'object_width', 'right_joint', 'left_joint', 'right_sign', 'left_sign')}
        assert got == {'young_modulus': paper_parameters.PAPER_YOUNG_MODULUS,
                       'fingertip_radius': paper_parameters.PAPER_FINGERTIP_RADIUS,
                       'finger_length': paper_parameters.PAPER_FINGER_LENGTH,
                       'finger_spacing': pytest.approx(paper_parameters.DEFAULT_FINGER_SPACING),
                       'object_width': paper_parameters.DEFAULT_OBJECT_WIDTH,
                       'right_joint': 'right_finger_joint', 'left_joint': 'left_finger_joint',
                       'right_sign': 1, 'left_sign': 1}
    assert solver.pipeline.gripper.fingertip == paper_gripper().fingertip
    assert solver.pipeline.gripper.object_offset == paper_gripper().object_offset
    assert solver.get_parameter('frame_id').value == 'gripper_base'
    assert stability.get_parameter('diagnostics_rate').value == 1.0
    assert stability.get_parameter('stale_timeout').value == 3.0


def edited_yaml(tmp_path, *replacements):
    """Return the shipped YAML with each (old, new) text replaced; every old text must be there."""
    text = YAML.read_text()
    for old, new in replacements:
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / 'edited.yaml'
    path.write_text(text)
    return ['--ros-args', '--params-file', str(path)]


def test_node_sections_of_the_shipped_yaml_apply_in_a_namespace(ros_factory, tmp_path):
    ros = ros_factory(edited_yaml(tmp_path, ('frame_id: gripper_base', 'frame_id: left_hand_base'),
                                  ('diagnostics_rate: 1.0', 'diagnostics_rate: 4.0')))
    solver = ros.add(SolverNode(context=ros.context, namespace='/gripper'))
    stability = ros.add(StabilityNode(context=ros.context, namespace='/gripper'))
    assert solver.get_fully_qualified_name() == '/gripper/solver_node'
    assert solver.pipeline.frame_id == 'left_hand_base'
    assert stability.get_parameter('diagnostics_rate').value == 4.0


def test_a_yaml_file_with_other_values_takes_effect(ros_factory, tmp_path):
    ros = ros_factory(edited_yaml(tmp_path, ('young_modulus: 304000.0', 'young_modulus: 500000.0'),
                                  ('frame_id: gripper_base', 'frame_id: left_hand_base')))
    solver = ros.add(SolverNode(context=ros.context))
    assert solver.pipeline.gripper.fingertip.young_modulus == 500000.0
    assert solver.pipeline.frame_id == 'left_hand_base'


def test_descriptors_have_units_and_ranges(ros):
    solver = ros.add(SolverNode(context=ros.context))
    for spec in parameter_specs.SOLVER_PARAMETERS:
        d = solver.describe_parameter(spec.name)
        assert d.description
        if d.type == ParameterType.PARAMETER_DOUBLE:
            assert '[' in d.description and ']' in d.description, spec.name
    e = solver.describe_parameter('young_modulus')
    assert e.floating_point_range[0].from_value > 0
    assert solver.describe_parameter('right_sign').integer_range[0].step == 2
    assert solver.describe_parameter('input_queue_depth').read_only


@pytest.mark.parametrize('param, reason', [
    (Parameter('young_modulus', value=-5.0), ''),                  # range of the descriptor
    (Parameter('fingertip_radius', value=0.0), ''),
    (Parameter('right_sign', value=0), ''),
    (Parameter('object_offset', value=[0.0, 0.0, 1.0]), '2 elements'),
    (Parameter('left_joint', value='right_finger_joint'), 'both'),
    (Parameter('right_joint', value=''), 'empty'),
    (Parameter('frame_id', value=''), 'frame_id'),
    (Parameter('finger_length', value='long'), ''),                  # wrong type
])
def test_invalid_value_is_rejected_with_a_reason(ros, param, reason):
    solver = ros.add(SolverNode(context=ros.context))
    before = solver.get_parameter(param.name).value
    gripper_before = solver.pipeline.gripper
    result = solver.set_parameters([param])[0]
    assert not result.successful
    assert result.reason and reason in result.reason
    after = solver.get_parameter(param.name).value
    assert after == before or list(after) == list(before)
    assert solver.pipeline.gripper is gripper_before


def test_stability_node_rejects_invalid_values_too(ros):
    stability = ros.add(StabilityNode(context=ros.context))
    result = stability.set_parameters([Parameter('object_offset', value=[1.0])])[0]
    assert not result.successful and '2 elements' in result.reason
    assert not stability.set_parameters([Parameter('diagnostics_rate', value=0.0)])[0].successful


def test_valid_change_takes_effect_and_restarts_tracking(ros):
    solver = ros.add(SolverNode(context=ros.context))
    driver = ros.node('driver')
    pub = driver.create_publisher(JointState, 'joint_states', 10)
    rec = Recorder(driver)
    ros.wait_matched(pub, *rec.subs, solver.pose_pub, solver.disp_pub, *solver.subscriptions)
    angles = (R(9.0), R(7.0))
    pub.publish(joint_state(1, *angles))
    assert ros.spin_until(lambda: len(rec.poses) == 1)
    assert solver.pipeline.solver.tracked_theta_obj is not None

    # two parameters changed together, applied atomically
    result = solver.set_parameters_atomically([Parameter('object_width', value=0.028),
                                               Parameter('young_modulus', value=0.6e6),
                                               Parameter('object_offset', value=[-0.014, 0.001])])
    assert result.successful, result.reason
    assert solver.pipeline.solver.tracked_theta_obj is None      # tracking restarts cleanly
    gripper = TwoFingerGripper(HemisphericalFingertip(paper_parameters.PAPER_FINGERTIP_RADIUS,
                                                      0.6e6),
                               paper_parameters.PAPER_FINGER_LENGTH,
                               paper_parameters.DEFAULT_FINGER_SPACING, 0.028,
                               object_offset=(0.0, 0.001))
    expected = QuasiStaticSolver(gripper).solve(*angles)
    old = QuasiStaticSolver(paper_gripper()).solve(*angles)
    pub.publish(joint_state(2, *angles))
    assert ros.spin_until(lambda: len(rec.poses) == 2 and len(rec.disps) == 2)
    pose, disp = rec.poses[1], rec.disps[1]
    assert stamp_to_ns(pose.header.stamp) == 2
    assert (pose.pose.position.x, pose.pose.position.y) == pytest.approx((expected.x, expected.y),
                                                                         rel=1e-12)
    assert list(disp.effort) == pytest.approx([expected.force_r, expected.force_l], rel=1e-12)
    assert disp.effort[0] != pytest.approx(old.force_r, rel=1e-3)   # the change did something
    assert solver.pipeline.counters['inputs received'] == 2          # counters survive


def test_an_empty_frame_id_in_the_startup_parameters_fails_loudly(ros):
    with pytest.raises(ValueError, match='frame_id'):
        SolverNode(context=ros.context, parameter_overrides=[Parameter('frame_id', value='')])


def test_a_change_outside_the_model_keeps_the_tracked_minimum(ros):
    solver = ros.add(SolverNode(context=ros.context))
    driver = ros.node('driver')
    pub = driver.create_publisher(JointState, 'joint_states', 10)
    rec = Recorder(driver)
    ros.wait_matched(pub, *rec.subs, solver.pose_pub, *solver.subscriptions)
    pub.publish(joint_state(1, R(9.0), R(7.0)))
    assert ros.spin_until(lambda: len(rec.poses) == 1)
    solver_before = solver.pipeline.solver
    tracked = solver_before.tracked_theta_obj
    assert tracked is not None
    result = solver.set_parameters_atomically([Parameter('status_period', value=0.5),
                                               Parameter('hardware_id', value='other_gripper'),
                                               Parameter('frame_id', value='other_base')])
    assert result.successful, result.reason
    assert solver.pipeline.solver is solver_before and solver_before.tracked_theta_obj == tracked
    pub.publish(joint_state(2, R(9.5), R(7.0)))
    assert ros.spin_until(lambda: len(rec.poses) == 2)
    assert rec.poses[1].header.frame_id == 'other_base'


def _get_parameters(ros, client, names):
    """Return {name: value} of ``names`` through a node's get_parameters service."""
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python

    future = client.call_async(GetParameters.Request(names=list(names)))
    assert ros.spin_until(future.done, 30.0)
    return {n: parameter_value_to_python(v) for n, v in zip(names, future.result().values)}


@pytest.mark.parametrize('follower', ['stability_node', 'manipulation_node'])
def test_a_follower_adopts_a_gripper_model_latched_before_it_started(ros, follower):
    """Through DDS: a latched GripperModel published first is the follower's model at once."""
    from rcl_interfaces.srv import GetParameters, SetParameters
    from softfinger_msgs.msg import GripperModel
    from softfinger_ros import contract
    from softfinger_ros.nodes.rclpy_qos import rclpy_qos
    from test_bag_live import BIN, Proc

    values = {spec.name: spec.default for spec in parameter_specs.FOLLOWED_PARAMETERS}
    values.update(young_modulus=512000.0, object_width=0.0331, object_offset=[0.001, -0.002],
                  right_joint='gripper_r', right_sign=-1, right_offset=0.125, max_angle=1.25)
    model = parameter_specs.gripper_model_message(values, '/latched/solver_node')
    source = ros.node('model_source')
    pub = source.create_publisher(GripperModel, '/latched/gripper_model',
                                  rclpy_qos(contract.GRIPPER_MODEL_QOS))
    pub.publish(model)                      # before the follower exists: only latching brings it
    node = Proc(BIN / follower, '--ros-args', '-r', '__ns:=/latched')
    try:
        client = source.create_client(GetParameters, f'/latched/{follower}/get_parameters')
        assert ros.spin_until(client.service_is_ready, 60.0)
        names = list(values)
        assert ros.spin_until(
            lambda: _get_parameters(ros, client, ['young_modulus'])['young_modulus'] == 512000.0,
            60.0)
        got = _get_parameters(ros, client, names)
        assert got == values
        # the model is now the solver's: a change of one of its values is refused, naming it
        setter = source.create_client(SetParameters, f'/latched/{follower}/set_parameters')
        assert ros.spin_until(setter.service_is_ready, 30.0)
        future = setter.call_async(SetParameters.Request(parameters=[
            Parameter('object_width', value=0.04).to_parameter_msg()]))
        assert ros.spin_until(future.done, 30.0)
        [result] = future.result().results
        assert not result.successful and 'follows /latched/solver_node' in result.reason
        # a new model reaches it too
        values['object_width'] = 0.0299
        pub.publish(parameter_specs.gripper_model_message(values, '/latched/solver_node'))
        assert ros.spin_until(lambda: _get_parameters(
            ros, client, ['object_width'])['object_width'] == 0.0299, 60.0)
    finally:
        assert node.stop() == 0
