# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The ``-h`` text of each node's executable: its topics, its parameters and a ``-p`` example.

Built from the topic contract (``contract.NODE_TOPICS``) and the parameter specs
(``parameter_specs.NODE_PARAMETERS``), so it lists what the node declares and uses.
"""
from __future__ import annotations

import math
import textwrap

from softfinger_ros import contract
from softfinger_ros.logic import parameter_specs


EXAMPLES = {contract.SOLVER_NODE: ('object_width', '0.032'),
            contract.STABILITY_NODE: ('diagnostics_rate', '2.0'),
            contract.MANIPULATION_NODE: ('max_joint_velocity', '0.3'),
            contract.GRIPPER_SIM: ('joint_state_rate', '1000.0')}
"""The ``-p NAME:=VALUE`` example of each node: a parameter it declares (tested)."""


WIDTH = 99


def _as_written(value) -> str:
    """Return a default as a params file or ``-p`` writes it (``.inf``, plain strings)."""
    if isinstance(value, float) and math.isinf(value):
        return '.inf' if value > 0 else '-.inf'
    if isinstance(value, list):
        return '[' + ', '.join(_as_written(v) for v in value) + ']'
    return 'none' if value is None else str(value)


def _parameter_line(spec: parameter_specs.ParamSpec) -> str:
    notes = [f'default {_as_written(spec.default)}']
    if spec.range is not None:
        low, high, *_ = spec.range
        notes.append(f'{low:g} to {high:g}')
    if spec.read_only:
        notes.append('read-only')
    if spec.constraints:
        notes.append('follows solver_node')
    return textwrap.fill(f"{spec.name} ({', '.join(notes)}): {spec.description}", WIDTH,
                         initial_indent='  ', subsequent_indent='      ')


def epilog(node_name: str) -> str:
    """Return the text after the options: topics, parameters, a ROS-arguments example."""
    topics = contract.NODE_TOPICS[node_name]
    lines = ['topics and actions (relative names follow the namespace, __ns:=/gripper):']
    for direction, label in (('subscribes', 'in '), ('publishes', 'out'), ('serves', 'action')):
        lines += [f'  {label} {topic} [{type_name}]'
                  for topic, type_name in topics.get(direction, ())]
    lines += ['', 'parameters (docs/nodes.md; ros2 param describe for ranges and units):']
    lines += [_parameter_line(spec) for spec in parameter_specs.NODE_PARAMETERS[node_name]]
    name, value = EXAMPLES[node_name]
    lines += ['', 'ROS arguments follow --ros-args, e.g.',
              f'  {node_name} --ros-args --params-file config/softfinger.yaml '
              f'-p {name}:={value} -r __ns:=/gripper']
    return '\n'.join(lines)
