# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``-h`` of each executable lists the node's real topics and parameters and a ``-p`` that applies.

The topics are checked against the endpoints a running node creates, the parameters against what
it declares, and the example is applied to a node.
"""
from pathlib import Path
import re
import subprocess
import sys

import pytest
from rclpy.action import get_action_server_names_and_types_by_node
from softfinger_ros import contract
from softfinger_ros.logic import parameter_specs
from softfinger_ros.nodes.gripper_sim import GripperSim
from softfinger_ros.nodes.manipulation_node import ManipulationNode
from softfinger_ros.nodes.solver_node import SolverNode
from softfinger_ros.nodes.stability_node import StabilityNode
import yaml


BIN = Path(sys.executable).parent
CLASSES = {contract.SOLVER_NODE: SolverNode, contract.STABILITY_NODE: StabilityNode,
           contract.MANIPULATION_NODE: ManipulationNode, contract.GRIPPER_SIM: GripperSim}
INFRASTRUCTURE = {'/rosout', '/parameter_events'}


def _type_name(msg_class):
    return f"{msg_class.__module__.split('.')[0]}/msg/{msg_class.__name__}"


def _resolved(topic):
    return topic if topic.startswith('/') else '/' + topic


@pytest.fixture(scope='module')
def helps():
    return {node: subprocess.run([str(BIN / node), '-h'], capture_output=True, text=True,
                                 timeout=60) for node in CLASSES}


@pytest.mark.parametrize('node_name', list(CLASSES))
def test_the_contract_names_every_endpoint_of_the_running_node(ros, node_name):
    node = ros.add(CLASSES[node_name](context=ros.context))
    published = {(p.topic_name, _type_name(p.msg_type)) for p in node.publishers
                 if p.topic_name not in INFRASTRUCTURE}
    subscribed = {(s.topic_name, _type_name(s.msg_type)) for s in node.subscriptions}
    topics = contract.NODE_TOPICS[node_name]
    assert published == {(_resolved(t), k) for t, k in topics['publishes']}
    assert subscribed == {(_resolved(t), k) for t, k in topics['subscribes']}
    served = {(_resolved(t), k) for t, k in topics.get('serves', ())}
    assert ros.spin_until(lambda: {
        (name, kind) for name, kinds in get_action_server_names_and_types_by_node(
            node, node.get_name(), node.get_namespace()) for kind in kinds} == served, 60.0)
    own = {'use_sim_time', 'start_type_description_service'}       # every rclpy node's
    declared = set(node.get_parameters_by_prefix('')) - own
    assert declared == {s.name for s in parameter_specs.NODE_PARAMETERS[node_name]}


@pytest.mark.parametrize('node_name', list(CLASSES))
def test_help_lists_the_topics_and_parameters(helps, node_name):
    run = helps[node_name]
    assert run.returncode == 0 and run.stderr == '' and run.stdout.startswith(
        f'usage: {node_name} ')
    lines = run.stdout.splitlines()
    topics = contract.NODE_TOPICS[node_name]
    for label, direction in (('in ', 'subscribes'), ('out', 'publishes'), ('action', 'serves')):
        for topic, type_name in topics.get(direction, ()):
            assert f'  {label} {topic} [{type_name}]' in lines, (node_name, topic)
    for spec in parameter_specs.NODE_PARAMETERS[node_name]:
        assert any(line.startswith(f'  {spec.name} (default ') for line in lines), spec.name


@pytest.mark.parametrize('node_name', list(CLASSES))
def test_the_help_example_sets_a_parameter_of_that_node(helps, ros_factory, node_name):
    example = re.search(rf'^  {node_name} --ros-args .*-p (\w+):=(\S+)', helps[node_name].stdout,
                        re.MULTILINE)
    assert example, helps[node_name].stdout[-500:]
    name, text = example.groups()
    ros = ros_factory(['--ros-args', '-p', f'{name}:={text}'])
    node = ros.add(CLASSES[node_name](context=ros.context))
    spec = next(s for s in parameter_specs.NODE_PARAMETERS[node_name] if s.name == name)
    value = yaml.safe_load(text)
    assert node.get_parameter(name).value == value != spec.default
