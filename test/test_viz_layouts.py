# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
config/softfinger.rviz and config/softfinger.foxglove.json parse and name what the nodes publish.

They name the topics, types and fields the nodes really publish (read from the nodes' own
publishers, not from a list kept here), in the root namespace as shipped and in /gripper as the
one-line change of docs/nodes.md makes them.
"""
import importlib
import json
import os
from pathlib import Path
import re
import subprocess

import pytest
from softfinger_ros.logic import parameter_specs
from test_docs_commands import ROOT, runnable_blocks
import yaml


CONFIG = Path(__file__).resolve().parents[1] / 'config'
RVIZ_TYPES = {'rviz_default_plugins/MarkerArray': 'visualization_msgs/msg/MarkerArray',
              'rviz_default_plugins/Pose': 'geometry_msgs/msg/PoseStamped'}
FOXGLOVE_PANELS = {'3D', 'Plot', 'DiagnosticSummary', 'DiagnosticStatusPanel'}
FOXGLOVE_3D_TYPES = {'visualization_msgs/msg/MarkerArray', 'geometry_msgs/msg/PoseStamped'}


def type_name(msg_class) -> str:
    package = msg_class.__module__.split('.')[0]
    return f'{package}/msg/{msg_class.__name__}'


NAMESPACE = '/gripper'      # the docs' example


def _namespaced_configs(tmp_path):
    """Run the bash block of docs/nodes.md that makes the /gripper layouts; return their dir."""
    [block] = [b for b in runnable_blocks(ROOT / 'docs' / 'nodes.md')
               if b.lang == 'bash' and 'config/softfinger.rviz' in b.code and 'sed' in b.code]
    assert f'ns={NAMESPACE}' in block.code
    subprocess.run(['bash', '-euo', 'pipefail', '-c', block.code], cwd=ROOT, check=True,
                   env={**os.environ, 'TMPDIR': str(tmp_path)}, timeout=60)
    return tmp_path


@pytest.fixture(params=['', NAMESPACE], ids=['root', 'namespaced'])
def layouts(request, ros, tmp_path):
    """(rviz text, foxglove text, namespace, topic -> class of what the nodes there publish)."""
    from softfinger_ros.nodes.solver_node import SolverNode
    from softfinger_ros.nodes.stability_node import StabilityNode
    namespace = request.param
    nodes = [ros.add(SolverNode(context=ros.context, namespace=namespace or '/')),
             ros.add(StabilityNode(context=ros.context, namespace=namespace or '/'))]
    published = {pub.topic_name: pub.msg_type for node in nodes for pub in node.publishers
                 if not pub.topic_name.startswith(('/rosout', '/parameter_events'))}
    if namespace:
        directory = _namespaced_configs(tmp_path)
        rviz = (directory / 'softfinger_gripper.rviz').read_text()
        foxglove = (directory / 'softfinger_gripper.foxglove.json').read_text()
    else:
        rviz = (CONFIG / 'softfinger.rviz').read_text()
        foxglove = (CONFIG / 'softfinger.foxglove.json').read_text()
    return rviz, foxglove, namespace, published


@pytest.fixture
def published(layouts):
    return layouts[3]


def field_type(msg_class, name: str):
    """Return the class of field ``name`` of ``msg_class`` (an element's class for a sequence)."""
    fields = msg_class.get_fields_and_field_types()
    assert name in fields, f'{type_name(msg_class)} has no field {name!r} (has {list(fields)})'
    text = fields[name]
    base = re.sub(r'^sequence<(.*?)(, \d+)?>$', r'\1', text).split('[')[0]
    if '/' not in base:
        return None                     # a primitive
    package, _, name = base.rpartition('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def check_path(path: str, published) -> str:
    """
    Follow a Foxglove message path (``/topic.field[0].@fn``) through the real message type.

    Returns the topic. ``@rpy`` needs a Quaternion; other ``@`` functions apply to numbers.
    """
    topic, _, rest = path.partition('.')
    assert topic in published, f'{path}: {topic} is not published (published: {sorted(published)})'
    current = published[topic]
    for part in rest.split('.'):
        if part.startswith('@'):
            if part == '@rpy':
                assert current is not None and type_name(current) == 'geometry_msgs/msg/Quaternion'
                current = 'rpy'
            continue
        if current == 'rpy':
            assert part in ('roll', 'pitch', 'yaw')
            current = None
            continue
        name, index = re.fullmatch(r'(\w+)(\[\d+\])?', part).groups()
        assert current is not None, f'{path}: {name} of a primitive'
        element = field_type(current, name)
        if index:
            text = current.get_fields_and_field_types()[name]
            assert text.startswith('sequence<') or '[' in text, f'{path}: {name} is no array'
        current = element
    assert current is None, f'{path} ends at a message, not a number'
    return topic


def test_rviz_config_shows_the_markers_and_the_pose_in_the_nodes_frame(layouts):
    text, _, ns, published = layouts
    config = yaml.safe_load(text)
    manager = config['Visualization Manager']
    frame_id = next(s.default for s in parameter_specs.SOLVER_PARAMETERS if s.name == 'frame_id')
    assert manager['Global Options']['Fixed Frame'] == frame_id == 'gripper_base'
    shown = {}
    for display in manager['Displays']:
        if display['Class'] in RVIZ_TYPES:
            topic = display['Topic']['Value']
            assert topic in published, topic
            assert type_name(published[topic]) == RVIZ_TYPES[display['Class']], topic
            shown[display['Class']] = topic
    assert shown == {'rviz_default_plugins/MarkerArray': f'{ns}/grasp_markers',
                     'rviz_default_plugins/Pose': f'{ns}/object_pose'}
    markers = next(d for d in manager['Displays']
                   if d['Class'] == 'rviz_default_plugins/MarkerArray')
    from softfinger_ros.core.grasp_markers import (FINGERS, FINGERTIPS, NORMAL_FORCES, OBJECT,
                                                   SUMMARY)
    assert set(markers['Namespaces']) == {FINGERS, FINGERTIPS, NORMAL_FORCES, OBJECT, SUMMARY}
    # a latched (transient local) subscription gets the last markers at once
    assert markers['Topic']['Durability Policy'] == 'Transient Local'


def _panel_ids(tree):
    if isinstance(tree, str):
        return [tree]
    return _panel_ids(tree['first']) + _panel_ids(tree['second'])


def test_foxglove_layout_plots_the_grasp_from_real_topics_and_fields(layouts):
    _, text, ns, published = layouts
    layout = json.loads(text)
    panels = layout['configById']
    assert sorted(_panel_ids(layout['layout'])) == sorted(panels)      # every panel is placed
    kinds = {panel_id.split('!')[0] for panel_id in panels}
    assert kinds <= FOXGLOVE_PANELS and {'3D', 'Plot', 'DiagnosticSummary'} <= kinds
    three_d = [p for k, p in panels.items() if k.startswith('3D!')]
    topics_3d = {t for p in three_d for t, v in p['topics'].items() if v.get('visible')}
    assert f'{ns}/grasp_markers' in topics_3d
    for topic in topics_3d:
        assert type_name(published[topic]) in FOXGLOVE_3D_TYPES, topic
    assert all(p['followTf'] == 'gripper_base' for p in three_d)
    plotted = {}
    for panel_id, panel in panels.items():
        if panel_id.startswith('Plot!'):
            for path in panel['paths']:
                plotted[path['label']] = path['value']
                topic = check_path(path['value'], published)
                if path['timestampMethod'] == 'headerStamp':
                    assert 'header' in published[topic].get_fields_and_field_types(), path
    assert set(plotted) == {'θ_obj', 'd_r', 'd_l', 'U'}
    assert plotted['θ_obj'].startswith(f'{ns}/object_pose.pose.orientation.@rpy.yaw')
    assert plotted['d_r'] == f'{ns}/fingertip_displacements.position[0]'  # FINGERTIP_NAMES order
    assert plotted['d_l'] == f'{ns}/fingertip_displacements.position[1]'
    assert plotted['U'] == f'{ns}/potential_energy.data'
    diagnostics = [p['topicToRender'] for k, p in panels.items() if k.startswith('Diagnostic')]
    assert diagnostics and all(type_name(published[t]) == 'diagnostic_msgs/msg/DiagnosticArray'
                               for t in diagnostics)


def test_path_checker_rejects_what_foxglove_would_not_find(published):
    for bad in ('/object_pose.pose.orientation.@rpy.yaw_', '/object_pose.pose.position',
                '/fingertip_displacements.positions[0]', '/nowhere.data'):
        with pytest.raises(AssertionError):
            check_path(bad, published)
